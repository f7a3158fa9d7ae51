/*
 * gp_sha256.h: SHA-256 digests (OpenSSL libcrypto EVP) as lower-case hex strings.
 *
 * All functions are thread-safe (no shared state) and allocate nothing the caller must free.
 */
#ifndef GP_SHA256_H
#define GP_SHA256_H

#include <stddef.h>
#include <stdint.h>

#define GP_SHA256_HEX_LEN 64

/* Digest of `len` bytes at `data` written to hex[0..64] (NUL-terminated). Returns 0, or -1 if
 * libcrypto failed (hex is then the empty string). */
int gp_sha256_hex(const void *data, size_t len, char hex[GP_SHA256_HEX_LEN + 1]);

/* Digest of the whole file at `path`, read in blocks, and its size in bytes in *size (if not
 * NULL). Returns 0, or -1 with errno set (open/read failure) or EIO for a libcrypto failure. */
int gp_sha256_file(const char *path, char hex[GP_SHA256_HEX_LEN + 1], uint64_t *size);

/* Digest of the file open at `fd` from its current offset to the end; as gp_sha256_file. */
int gp_sha256_fd(int fd, char hex[GP_SHA256_HEX_LEN + 1], uint64_t *size);

#endif /* GP_SHA256_H */
