/*
 * hset.c: the index hash set behind the front end's linear-time duplicate checks (mapping keys,
 * sweep values, zip rows, YAML anchors, diagnostics): open addressing over (hash, index) pairs,
 * the caller's array holds the items and the caller's callback compares them.
 */
#include "pipeline_int.h"

#include <stdlib.h>
#include <string.h>

uint64_t gp__hash_bytes(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    if (!h) h = 1469598103934665603ull; /* FNV-1a offset basis */
    for (size_t i = 0; i < n; i++) {
        h ^= b[i];
        h *= 1099511628211ull;
    }
    return h ? h : 1;
}

void gp__hset_free(struct gp__hset *h)
{
    free(h->slot);
    memset(h, 0, sizeof *h);
}

size_t gp__hset_find(const struct gp__hset *h, uint64_t hash, int (*eq)(void *ctx, size_t idx),
                     void *ctx)
{
    if (!h->cap) return (size_t)-1;
    for (size_t i = (size_t)hash & (h->cap - 1);; i = (i + 1) & (h->cap - 1)) {
        const struct gp__hset_slot *s = &h->slot[i];
        if (!s->idx1) return (size_t)-1;
        if (s->hash == hash && eq(ctx, s->idx1 - 1)) return s->idx1 - 1;
    }
}

static void place(struct gp__hset_slot *slot, size_t cap, uint64_t hash, size_t idx1)
{
    size_t i = (size_t)hash & (cap - 1);
    while (slot[i].idx1) i = (i + 1) & (cap - 1);
    slot[i].hash = hash;
    slot[i].idx1 = idx1;
}

int gp__hset_put(struct gp__hset *h, uint64_t hash, size_t idx)
{
    if (2 * (h->n + 1) > h->cap) {
        size_t cap = h->cap ? 2 * h->cap : 16;
        struct gp__hset_slot *s = calloc(cap, sizeof *s);
        if (!s) return 0;
        for (size_t i = 0; i < h->cap; i++)
            if (h->slot[i].idx1) place(s, cap, h->slot[i].hash, h->slot[i].idx1);
        free(h->slot);
        h->slot = s;
        h->cap = cap;
    }
    place(h->slot, h->cap, hash, idx + 1);
    h->n++;
    return 1;
}
