/*
 * fuzz_canon_json: the canonical JSON encoder (key pre-images) against jansson's decoder, and
 * the pre-image differ of `granpipe show`. Properties: canonical text decodes to a value equal to
 * the input, encoding is idempotent (canon(decode(canon(x))) == canon(x)), and the canonical
 * text has no whitespace outside strings. The input may hold two documents separated by a NUL
 * byte for gp_store_preimage_diff.
 */
#include "fuzz_common.h"
#include "gp_pipeline.h"
#include "gp_store.h"

#include <math.h>
#include <string.h>

static void diff_cb(void *ctx, const char *path, const char *a, const char *b)
{
    (void)a;
    (void)b;
    FUZZ_CHECK(path != NULL, "diff without a path");
    (*(long *)ctx)++;
}

static void check_value(const json_t *v)
{
    char *c1 = gp_canon_json(v);
    FUZZ_CHECK(c1 != NULL, "encoder returned NULL");
    json_error_t e;
    json_t *back = json_loads(c1, JSON_DECODE_ANY | JSON_ALLOW_NUL, &e);
    FUZZ_CHECK(back != NULL, "canonical text does not decode: %s: %s", e.text, c1);
    FUZZ_CHECK(json_equal(back, v), "canonical text decodes to a different value: %s", c1);
    char *c2 = gp_canon_json(back);
    FUZZ_CHECK(c2 && strcmp(c1, c2) == 0, "not idempotent: %s vs %s", c1, c2 ? c2 : "NULL");
    int in_str = 0, esc = 0;
    for (const char *p = c1; *p; p++) {
        if (in_str) {
            if (esc)
                esc = 0;
            else if (*p == '\\')
                esc = 1;
            else if (*p == '"')
                in_str = 0;
        } else {
            FUZZ_CHECK(*p != ' ' && *p != '\n' && *p != '\t' && *p != '\r', "whitespace: %s", c1);
            if (*p == '"') in_str = 1;
        }
    }
    free(c2);
    free(c1);
    json_decref(back);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 64 * 1024) return 0;
    const uint8_t *nul = memchr(data, 0, size);
    size_t n1 = nul ? (size_t)(nul - data) : size;
    json_t *v = json_loadb((const char *)data, n1, JSON_DECODE_ANY, NULL);
    if (v) check_value(v);
    /* doubles: gp_canon_double must round-trip exactly */
    if (size >= 8) {
        double x;
        memcpy(&x, data, sizeof x);
        if (isfinite(x)) {
            char buf[64];
            gp_canon_double(x, buf, sizeof buf);
            double y = strtod(buf, NULL);
            FUZZ_CHECK(memcmp(&x, &y, sizeof x) == 0 ||
                           (x == 0 && y == 0 && signbit(x) == signbit(y)),
                       "%.17g encodes as %s", x, buf);
            FUZZ_CHECK(strpbrk(buf, ".e") != NULL, "no '.' or 'e' in %s", buf);
            json_t *r = json_real(x);
            if (r) check_value(r);
            json_decref(r);
        }
    }
    if (nul) {
        char *a = fuzz_strndup((const char *)data, n1);
        char *b = fuzz_strndup((const char *)nul + 1, size - n1 - 1);
        long calls = 0;
        long d = gp_store_preimage_diff(a, b, diff_cb, &calls);
        (void)d;
        long dummy = 0;
        long self = gp_store_preimage_diff(a, a, diff_cb, &dummy);
        FUZZ_CHECK(self <= 0, "a pre-image differs from itself in %ld places", self);
        free(a);
        free(b);
    }
    json_decref(v);
    return 0;
}
