/*
 * key.c: the task key: SHA-256 of the canonical JSON text of the pre-image
 *   {"cache_version": n, "inputs": {port: [upstream keys]}, "params": {hashed params},
 *    "schema": 1, "stage": name}
 * as lower-case hex, through one libcrypto digest context reused for every point of a node (a
 * one-shot EVP_Digest fetches the algorithm and allocates a context each time).
 */
#include "gp_sha256.h"
#include "pipeline_int.h"

#include <openssl/evp.h>
#include <stdlib.h>
#include <string.h>

struct gp__hasher {
    EVP_MD *md;
    EVP_MD_CTX *ctx;
};

struct gp__hasher *gp__hasher_new(void)
{
    struct gp__hasher *h = calloc(1, sizeof *h);
    if (!h) return NULL;
    h->md = EVP_MD_fetch(NULL, "SHA256", NULL);
    h->ctx = EVP_MD_CTX_new();
    if (!h->md || !h->ctx) {
        gp__hasher_free(h);
        return NULL;
    }
    return h;
}

void gp__hasher_free(struct gp__hasher *h)
{
    if (!h) return;
    EVP_MD_CTX_free(h->ctx);
    EVP_MD_free(h->md);
    free(h);
}

int gp__hasher_hex(struct gp__hasher *h, const char *text, size_t len, char key[65])
{
    static const char digits[] = "0123456789abcdef";
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned n = 0;
    if (!h) return gp_sha256_hex(text, len, key);
    if (!EVP_DigestInit_ex2(h->ctx, h->md, NULL) || !EVP_DigestUpdate(h->ctx, text, len) ||
        !EVP_DigestFinal_ex(h->ctx, md, &n) || n != 32) {
        key[0] = 0;
        return -1;
    }
    for (unsigned i = 0; i < n; i++) {
        key[2 * i] = digits[md[i] >> 4];
        key[2 * i + 1] = digits[md[i] & 15];
    }
    key[64] = 0;
    return 0;
}
