/*
 * gp_canon_json.c: the canonical JSON encoder of task pre-images and stored payloads. Our own small
 * encoder over jansson values, because jansson's dumper prints reals with a fixed %.17g precision,
 * not the shortest text that reads back, and may not put a '.' in integral reals. Rules: object
 * keys sorted bytewise, no whitespace, integers as integers, reals in the shortest of
 * %.15g/%.16g/%.17g that strtod's back to the same bits, always with '.' or 'e'; strings with the
 * JSON escapes for '"', '\\' and control characters, other bytes (UTF-8) as they are. The
 * shortest forms of recently printed reals are remembered per thread (sweeps repeat them).
 */
#include "gp_canon_json.h"

#include <stdio.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

struct buf {
    char *p;
    size_t n, cap;
    int oom;
};

static void put(struct buf *b, const char *s, size_t n)
{
    if (b->oom) return;
    if (b->n + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 256;
        while (cap < b->n + n + 1) cap *= 2;
        char *p = realloc(b->p, cap);
        if (!p) {
            b->oom = 1;
            return;
        }
        b->p = p;
        b->cap = cap;
    }
    memcpy(b->p + b->n, s, n);
    b->n += n;
    b->p[b->n] = 0;
}

static void puts_(struct buf *b, const char *s)
{
    put(b, s, strlen(s));
}

/* The shortest-round-trip search costs up to three snprintf + strtod pairs; sweeps print the same
 * few values (defaults, grid points) over and over, so each thread remembers its recent ones in a
 * small direct-mapped table keyed by the bits of the double. */
#define CANON_MEMO 256
struct canon_memo {
    uint64_t bits;
    char text[32]; /* "" = empty slot */
};
static _Thread_local struct canon_memo canon_memo[CANON_MEMO];

static void copy_text(char *out, size_t size, const char *text)
{
    size_t n = strlen(text);
    if (!size) return;
    if (n >= size) n = size - 1;
    memcpy(out, text, n);
    out[n] = 0;
}

void gp_canon_double(double x, char *out, size_t size)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    struct canon_memo *m = &canon_memo[(bits * 0x9E3779B97F4A7C15ULL) >> 56];
    if (m->text[0] && m->bits == bits) {
        copy_text(out, size, m->text);
        return;
    }
    char t[40];
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(t, sizeof t, "%.*g", prec, x);
        double back = strtod(t, NULL);
        if (back == x && signbit(back) == signbit(x)) break;
    }
    if (!strpbrk(t, ".eEn")) /* "n": inf/nan never reach here; %.17g leaves room for ".0" */
        memcpy(t + strlen(t), ".0", 3);
    if (strlen(t) < sizeof m->text) {
        m->bits = bits;
        memcpy(m->text, t, strlen(t) + 1);
    }
    copy_text(out, size, t);
}

static void put_string(struct buf *b, const char *s, size_t n)
{
    put(b, "\"", 1);
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)s[i];
        char esc[8];
        switch (c) {
        case '"':
            puts_(b, "\\\"");
            break;
        case '\\':
            puts_(b, "\\\\");
            break;
        case '\b':
            puts_(b, "\\b");
            break;
        case '\f':
            puts_(b, "\\f");
            break;
        case '\n':
            puts_(b, "\\n");
            break;
        case '\r':
            puts_(b, "\\r");
            break;
        case '\t':
            puts_(b, "\\t");
            break;
        default:
            if (c < 0x20) {
                snprintf(esc, sizeof esc, "\\u%04x", c);
                puts_(b, esc);
            } else {
                put(b, (const char *)&s[i], 1);
            }
        }
    }
    put(b, "\"", 1);
}

static int cmp_key(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

static void encode(struct buf *b, const json_t *v, int depth)
{
    char t[64];
    if (depth > 256) {
        b->oom = 1;
        return;
    }
    switch (json_typeof(v)) {
    case JSON_OBJECT: {
        size_t n = json_object_size(v), i = 0;
        const char *small[16]; /* most objects are small: no allocation for their keys */
        const char **keys = n <= 16 ? small : malloc(n * sizeof *keys);
        if (!keys) {
            b->oom = 1;
            return;
        }
        const char *k;
        json_t *x;
        json_object_foreach((json_t *)v, k, x) keys[i++] = k;
        qsort(keys, n, sizeof *keys, cmp_key);
        put(b, "{", 1);
        for (i = 0; i < n; i++) {
            if (i) put(b, ",", 1);
            put_string(b, keys[i], strlen(keys[i]));
            put(b, ":", 1);
            encode(b, json_object_get(v, keys[i]), depth + 1);
        }
        put(b, "}", 1);
        if (keys != small) free(keys);
        break;
    }
    case JSON_ARRAY:
        put(b, "[", 1);
        for (size_t i = 0; i < json_array_size(v); i++) {
            if (i) put(b, ",", 1);
            encode(b, json_array_get(v, i), depth + 1);
        }
        put(b, "]", 1);
        break;
    case JSON_STRING:
        put_string(b, json_string_value(v), json_string_length(v));
        break;
    case JSON_INTEGER:
        snprintf(t, sizeof t, "%" JSON_INTEGER_FORMAT, json_integer_value(v));
        puts_(b, t);
        break;
    case JSON_REAL:
        gp_canon_double(json_real_value(v), t, sizeof t);
        puts_(b, t);
        break;
    case JSON_TRUE:
        puts_(b, "true");
        break;
    case JSON_FALSE:
        puts_(b, "false");
        break;
    case JSON_NULL:
        puts_(b, "null");
        break;
    }
}

char *gp_canon_json(const json_t *v)
{
    struct buf b = {0};
    if (!v) return NULL;
    encode(&b, v, 0);
    if (b.oom) {
        free(b.p);
        return NULL;
    }
    if (!b.p) return strdup("");
    return b.p;
}
