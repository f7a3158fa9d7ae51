/*
 * plugin_abi.c: checks a stage descriptor before anything of it is used: the ABI header (major,
 * minor, struct_size, the ABI value block, field by field), then its tables.
 */
#include "plugins_int.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

static int is_ident(const char *s)
{
    if (!s || !*s || !(isalpha((unsigned char)*s) || *s == '_')) return 0;
    for (; *s; s++)
        if (!(isalnum((unsigned char)*s) || *s == '_')) return 0;
    return 1;
}

static int is_stage_name(const char *s)
{
    if (!s || !*s || !(islower((unsigned char)*s) || isdigit((unsigned char)*s))) return 0;
    for (; *s; s++)
        if (!(islower((unsigned char)*s) || isdigit((unsigned char)*s) || *s == '_' || *s == '.'))
            return 0;
    return 1;
}

static enum gp_status check_abi(const struct gp_stage_desc *d, const char *what, char *err,
                                size_t n)
{
    if (d->abi_major != GP_STAGE_ABI_MAJOR || d->abi_minor > GP_STAGE_ABI_MINOR) {
        gp__fmt(err, n,
                "%s was built for stage ABI %u.%u; this granpipe provides %d.%d (rebuild the "
                "stage against include/granpipe/stage.h)",
                what, d->abi_major, d->abi_minor, GP_STAGE_ABI_MAJOR, GP_STAGE_ABI_MINOR);
        return GP_EABI;
    }
    if (d->struct_size < sizeof(struct gp_stage_desc)) {
        gp__fmt(err, n,
                "%s has a descriptor struct_size of %u bytes; stage ABI %d.%d needs at least %zu "
                "(rebuild the stage against include/granpipe/stage.h)",
                what, d->struct_size, GP_STAGE_ABI_MAJOR, GP_STAGE_ABI_MINOR,
                sizeof(struct gp_stage_desc));
        return GP_EABI;
    }
    static const struct gp_abi_values host = GP_ABI_VALUES_INIT;
    if (memcmp(&d->abi, &host, sizeof host) != 0) {
        static const char *const names[] = {"sizeof_pointer",   "sizeof_size_t",
                                            "sizeof_double",    "sizeof_param_spec",
                                            "sizeof_port_spec", "sizeof_preset"};
        const uint32_t *a = (const uint32_t *)&d->abi, *b = (const uint32_t *)&host;
        for (size_t i = 0; i < sizeof host / sizeof(uint32_t); i++)
            if (a[i] != b[i]) {
                gp__fmt(err, n,
                        "%s was built with ABI value %s = %u; this granpipe has %u (rebuild the "
                        "stage against include/granpipe/stage.h with the same compiler settings)",
                        what, i < 6 ? names[i] : "?", a[i], b[i]);
                return GP_EABI;
            }
    }
    return GP_OK;
}

static int check_value(const struct gp_param_spec *p, const char *text, char *why, size_t n)
{
    char hint[64];
    json_t *v = gp__spec_text_json(p, text);
    if (!v) {
        gp__fmt(why, n, "'%s' is not valid YAML", text);
        return -1;
    }
    json_t *x = gp__param_normalise(p, v, why, n, hint, sizeof hint);
    json_decref(v);
    if (!x) return -1;
    json_decref(x);
    return 0;
}

#define GP_PORT_FORMATS "h5, json, csv, html, png, txt"

/* The artifact formats of stage.h: h5 and json are checked by the host, the others stored as
 * they are. */
static int known_format(const char *f)
{
    static const char *const known[] = {"h5", "json", "csv", "html", "png", "txt"};
    for (size_t i = 0; f && i < sizeof known / sizeof known[0]; i++)
        if (!strcmp(f, known[i])) return 1;
    return 0;
}

struct named {
    const char *name;
    size_t i;
};

static int named_cmp(const void *a, const void *b)
{
    const struct named *x = a, *y = b;
    int c = strcmp(x->name, y->name);
    return c ? c : (x->i > y->i) - (x->i < y->i);
}

/* Flags per entry of names[0..k) (none NULL): 1 when an earlier entry has the same name. Sorting
 * keeps this O(k log k) for tables of any size. NULL when out of memory; free() it. */
static unsigned char *later_duplicates(const char *const *names, size_t k)
{
    struct named *v = malloc((k ? k : 1) * sizeof *v);
    unsigned char *dup = calloc(k ? k : 1, 1);
    if (!v || !dup) {
        free(v);
        free(dup);
        return NULL;
    }
    for (size_t i = 0; i < k; i++) v[i] = (struct named){names[i], i};
    qsort(v, k, sizeof *v, named_cmp);
    for (size_t i = 1; i < k; i++)
        if (!strcmp(v[i].name, v[i - 1].name)) dup[v[i].i] = 1;
    free(v);
    return dup;
}

/* later_duplicates of the names of a table of k entries of size sz whose first member is the
 * name; k stops at the first entry with a NULL name. */
static unsigned char *table_duplicates(const void *table, size_t sz, size_t *k)
{
    const char *base = table;
    size_t m = 0;
    while (base && *(const char *const *)(const void *)(base + m * sz)) m++;
    const char **names = malloc((m ? m : 1) * sizeof *names);
    if (!names) return NULL;
    for (size_t i = 0; i < m; i++) names[i] = *(const char *const *)(const void *)(base + i * sz);
    unsigned char *dup = later_duplicates(names, m);
    free((void *)names);
    *k = m;
    return dup;
}

static enum gp_status check_tables(const struct gp_stage_desc *d, const char *what, char *err,
                                   size_t n, const unsigned char *pdup, const unsigned char *qdup);

enum gp_status gp_plugins_check_desc(const struct gp_stage_desc *d, const char *library, char *err,
                                     size_t n)
{
    char what[1200];
    if (library)
        gp__fmt(what, sizeof what, "stage library '%s'", library);
    else
        gp__fmt(what, sizeof what, "stage descriptor");
    if (!d) {
        gp__fmt(err, n, "%s returned a NULL descriptor", what);
        return GP_EINVAL;
    }
    enum gp_status st = check_abi(d, what, err, n);
    if (st != GP_OK) return st;
    if (!is_stage_name(d->name)) {
        gp__fmt(err, n, "%s: bad stage name '%s' (lower case letters, digits, '_' and '.')", what,
                d->name ? d->name : "(null)");
        return GP_EINVAL;
    }
    if (library)
        gp__fmt(what, sizeof what, "stage '%s' in '%s'", d->name, library);
    else
        gp__fmt(what, sizeof what, "stage '%s'", d->name);
    if (!d->version || !d->create || !d->run || !d->destroy) {
        gp__fmt(err, n, "%s: %s is missing", what,
                !d->version  ? "version"
                : !d->create ? "create()"
                : !d->run    ? "run()"
                             : "destroy()");
        return GP_EINVAL;
    }
    size_t np = 0, nq = 0;
    unsigned char *pdup = table_duplicates(d->params, sizeof *d->params, &np);
    unsigned char *qdup = table_duplicates(d->ports, sizeof *d->ports, &nq);
    if (!pdup || !qdup) {
        free(pdup);
        free(qdup);
        gp__fmt(err, n, "%s: out of memory", what);
        return GP_ENOMEM;
    }
    st = check_tables(d, what, err, n, pdup, qdup);
    free(pdup);
    free(qdup);
    return st;
}

/* The parameter, preset and port tables (pdup, qdup: later_duplicates of params and ports). */
static enum gp_status check_tables(const struct gp_stage_desc *d, const char *what, char *err,
                                   size_t n, const unsigned char *pdup, const unsigned char *qdup)
{
    char why[512];
    for (const struct gp_param_spec *p = d->params; p && p->name; p++) {
        if (!is_ident(p->name)) {
            gp__fmt(err, n, "%s: bad parameter name '%s'", what, p->name);
            return GP_EINVAL;
        }
        if (pdup[p - d->params]) {
            gp__fmt(err, n, "%s: parameter '%s' is declared twice", what, p->name);
            return GP_EINVAL;
        }
        if (!gp__field_size(p->type)) {
            gp__fmt(err, n, "%s: parameter '%s' has an unknown type %u", what, p->name, p->type);
            return GP_EINVAL;
        }
        if (p->offset + gp__field_size(p->type) > d->cfg_size) {
            gp__fmt(err, n, "%s: parameter '%s' at offset %zu lies outside cfg_size %zu", what,
                    p->name, p->offset, d->cfg_size);
            return GP_EINVAL;
        }
        if (p->type == GP_PARAM_ENUM && (!p->choices || !*p->choices)) {
            gp__fmt(err, n, "%s: enum parameter '%s' has no choices", what, p->name);
            return GP_EINVAL;
        }
        if ((p->type == GP_PARAM_DOUBLE || p->type == GP_PARAM_INT || p->type == GP_PARAM_LIST) &&
            !(p->min <= p->max)) {
            gp__fmt(err, n, "%s: parameter '%s' has min > max", what, p->name);
            return GP_EINVAL;
        }
        if (p->default_value && check_value(p, p->default_value, why, sizeof why)) {
            gp__fmt(err, n, "%s: bad default '%s' of parameter '%s': %s", what, p->default_value,
                    p->name, why);
            return GP_EINVAL;
        }
    }
    for (const struct gp_preset *ps = d->presets; ps && ps->name; ps++) {
        if (!is_ident(ps->name)) {
            gp__fmt(err, n, "%s: bad preset name '%s'", what, ps->name);
            return GP_EINVAL;
        }
        for (const char *const *kv = ps->values; kv && *kv; kv++) {
            const char *eq = strchr(*kv, '=');
            char name[128];
            const struct gp_param_spec *p = NULL;
            if (eq && (size_t)(eq - *kv) < sizeof name) {
                memcpy(name, *kv, (size_t)(eq - *kv));
                name[eq - *kv] = 0;
                p = gp__param_find(d, name);
            }
            if (!p || check_value(p, eq + 1, why, sizeof why)) {
                gp__fmt(err, n, "%s: preset '%s' has a bad entry '%s'%s%s", what, ps->name, *kv,
                        p ? ": " : " (not name=value of a parameter)", p ? why : "");
                return GP_EINVAL;
            }
        }
    }
    if (!d->ports) {
        gp__fmt(err, n, "%s: no port table (use an empty table terminated by a NULL name)", what);
        return GP_EINVAL;
    }
    for (const struct gp_port_spec *p = d->ports; p->name; p++) {
        if (!is_ident(p->name)) {
            gp__fmt(err, n, "%s: bad port name '%s'", what, p->name);
            return GP_EINVAL;
        }
        if (qdup[p - d->ports]) {
            gp__fmt(err, n, "%s: port '%s' is declared twice", what, p->name);
            return GP_EINVAL;
        }
        if (p->dir != GP_PORT_IN && p->dir != GP_PORT_OUT) {
            gp__fmt(err, n, "%s: port '%s' has a bad direction %u", what, p->name, p->dir);
            return GP_EINVAL;
        }
        if (!p->type || !is_ident(p->type)) {
            gp__fmt(err, n, "%s: port '%s' has a bad type '%s'", what, p->name,
                    p->type ? p->type : "(null)");
            return GP_EINVAL;
        }
        if (!known_format(p->format)) {
            gp__fmt(err, n, "%s: port '%s' has format '%s'; expected one of %s", what, p->name,
                    p->format ? p->format : "(null)", GP_PORT_FORMATS);
            return GP_EINVAL;
        }
        if (p->dir == GP_PORT_OUT && (p->flags & GP_PORT_MANY)) {
            gp__fmt(err, n, "%s: output port '%s' cannot be MANY", what, p->name);
            return GP_EINVAL;
        }
    }
    return GP_OK;
}
