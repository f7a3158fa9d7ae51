/*
 * key.c: the task key: SHA-256 (gp_sha256_hex) of the canonical JSON of the pre-image
 *   {"cache_version": n, "inputs": {port: [upstream keys]}, "params": {hashed params},
 *    "schema": 1, "stage": name}
 */
#include "gp_sha256.h"
#include "pipeline_int.h"

#include <stdlib.h>
#include <string.h>

char *gp__key(const json_t *preimage, char key[65])
{
    char *text = gp_canon_json(preimage);
    if (!text || gp_sha256_hex(text, strlen(text), key) != 0) {
        free(text);
        key[0] = 0;
        return NULL;
    }
    return text;
}
