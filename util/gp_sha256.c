/* gp_sha256.c: SHA-256 of memory and files through libcrypto's EVP interface. */
#include "gp_sha256.h"

#include <errno.h>
#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

static void to_hex(const unsigned char *md, unsigned n, char *hex)
{
    static const char digits[] = "0123456789abcdef";
    for (unsigned i = 0; i < n; i++) {
        hex[2 * i] = digits[md[i] >> 4];
        hex[2 * i + 1] = digits[md[i] & 15];
    }
    hex[2 * n] = '\0';
}

int gp_sha256_hex(const void *data, size_t len, char hex[GP_SHA256_HEX_LEN + 1])
{
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned n = 0;
    hex[0] = '\0';
    if (!EVP_Digest(data, len, md, &n, EVP_sha256(), NULL)) return -1;
    to_hex(md, n, hex);
    return 0;
}

int gp_sha256_fd(int fd, char hex[GP_SHA256_HEX_LEN + 1], uint64_t *size)
{
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned n = 0;
    uint64_t total = 0;
    int rc = -1;
    hex[0] = '\0';
    EVP_MD_CTX *ctx = EVP_MD_CTX_new();
    if (!ctx || !EVP_DigestInit_ex(ctx, EVP_sha256(), NULL)) {
        errno = EIO;
        goto out;
    }
    for (;;) {
        unsigned char buf[1 << 16];
        ssize_t got = read(fd, buf, sizeof buf);
        if (got < 0) {
            if (errno == EINTR) continue;
            goto out;
        }
        if (got == 0) break;
        if (!EVP_DigestUpdate(ctx, buf, (size_t)got)) {
            errno = EIO;
            goto out;
        }
        total += (uint64_t)got;
    }
    if (!EVP_DigestFinal_ex(ctx, md, &n)) {
        errno = EIO;
        goto out;
    }
    to_hex(md, n, hex);
    if (size) *size = total;
    rc = 0;
out:
    EVP_MD_CTX_free(ctx);
    return rc;
}

int gp_sha256_file(const char *path, char hex[GP_SHA256_HEX_LEN + 1], uint64_t *size)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        hex[0] = '\0';
        return -1;
    }
    int rc = gp_sha256_fd(fd, hex, size);
    int saved = errno;
    close(fd);
    errno = saved;
    return rc;
}
