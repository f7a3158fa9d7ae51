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

static int check_abi(const struct gp_stage_desc *d, const char *what, char *err, size_t n)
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

int gp_plugins_check_desc(const struct gp_stage_desc *d, const char *library, char *err, size_t n)
{
    char what[1200], why[512];
    if (library)
        gp__fmt(what, sizeof what, "stage library '%s'", library);
    else
        gp__fmt(what, sizeof what, "stage descriptor");
    if (!d) {
        gp__fmt(err, n, "%s returned a NULL descriptor", what);
        return GP_EINVAL;
    }
    int st = check_abi(d, what, err, n);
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
    for (const struct gp_param_spec *p = d->params; p && p->name; p++) {
        if (!is_ident(p->name)) {
            gp__fmt(err, n, "%s: bad parameter name '%s'", what, p->name);
            return GP_EINVAL;
        }
        for (const struct gp_param_spec *q = d->params; q < p; q++)
            if (!strcmp(q->name, p->name)) {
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
        for (const struct gp_port_spec *q = d->ports; q < p; q++)
            if (!strcmp(q->name, p->name)) {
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
