/*
 * describe.c: a stage descriptor printed as a YAML document (`granpipe describe STAGE`).
 */
#include "plugins_int.h"

#include <math.h>
#include <string.h>

/* A YAML double-quoted scalar. */
static void yq(FILE *out, const char *s)
{
    fputc('"', out);
    for (const unsigned char *p = (const unsigned char *)(s ? s : ""); *p; p++) {
        if (*p == '"' || *p == '\\')
            fprintf(out, "\\%c", *p);
        else if (*p == '\n')
            fputs("\\n", out);
        else if (*p == '\t')
            fputs("\\t", out);
        else if (*p < 0x20)
            fprintf(out, "\\x%02x", *p);
        else
            fputc(*p, out);
    }
    fputc('"', out);
}

static int is_text_type(uint32_t t)
{
    return t == GP_PARAM_STRING || t == GP_PARAM_ENUM || t == GP_PARAM_PATH;
}

static void value(FILE *out, const struct gp_param_spec *p, const char *text)
{
    if (!p || is_text_type(p->type))
        yq(out, text);
    else
        fputs(text, out);
}

static void number(FILE *out, double x)
{
    char buf[64];
    json_t *r = json_real(x);
    gp__value_text(r, buf, sizeof buf);
    json_decref(r);
    fputs(buf, out);
}

void gp_plugins_describe(const struct gp_stage_desc *d, const char *library, FILE *out)
{
    fprintf(out, "name: %s\n", d->name);
    fputs("version: ", out);
    yq(out, d->version);
    fprintf(out, "\ncache_version: %u\n", d->cache_version);
    fputs("build_id: ", out);
    yq(out, d->build_id);
    fprintf(out, "\nabi: \"%u.%u\"\n", d->abi_major, d->abi_minor);
    fputs("flags: [", out);
    const char *sep = "";
    if (d->flags & GP_STAGE_DETERMINISTIC) fputs("deterministic", out), sep = ", ";
    if (d->flags & GP_STAGE_USES_RNG) fprintf(out, "%suses_rng", sep);
    fputs("]\nsummary: ", out);
    yq(out, d->summary);
    fputc('\n', out);
    if (library) {
        fputs("library: ", out);
        yq(out, library);
        fputc('\n', out);
    }
    if (d->presets && d->presets->name) {
        fputs("presets:\n", out);
        for (const struct gp_preset *ps = d->presets; ps->name; ps++) {
            fprintf(out, "  %s:\n    description: ", ps->name);
            yq(out, ps->description);
            fputs("\n    values:", out);
            if (!ps->values || !ps->values[0]) fputs(" {}", out);
            fputc('\n', out);
            for (const char *const *kv = ps->values; kv && *kv; kv++) {
                const char *eq = strchr(*kv, '=');
                if (!eq) continue;
                char name[128];
                snprintf(name, sizeof name, "%.*s", (int)(eq - *kv), *kv);
                fprintf(out, "      %s: ", name);
                value(out, gp__param_find(d, name), eq + 1);
                fputc('\n', out);
            }
        }
    }
    fputs("parameters:", out);
    if (!d->params || !d->params->name) fputs(" {}", out);
    fputc('\n', out);
    for (const struct gp_param_spec *p = d->params; p && p->name; p++) {
        fprintf(out, "  %s:\n    type: %s\n", p->name, gp_plugins_type_name(p->type));
        if (p->default_value) {
            fputs("    default: ", out);
            value(out, p, p->default_value);
            fputc('\n', out);
        } else {
            fputs("    required: true\n", out);
        }
        if (p->type == GP_PARAM_DOUBLE || p->type == GP_PARAM_INT || p->type == GP_PARAM_LIST) {
            if (isfinite(p->min)) {
                fputs("    min: ", out);
                number(out, p->min);
                fputs(p->flags & GP_PARAM_MIN_EXCL ? "\n    min_exclusive: true\n" : "\n", out);
            }
            if (isfinite(p->max)) {
                fputs("    max: ", out);
                number(out, p->max);
                fputs(p->flags & GP_PARAM_MAX_EXCL ? "\n    max_exclusive: true\n" : "\n", out);
            }
        }
        if (p->unit && *p->unit) {
            fputs("    unit: ", out);
            yq(out, p->unit);
            fputc('\n', out);
        }
        if (p->type == GP_PARAM_ENUM && p->choices) {
            fputs("    choices: [", out);
            for (const char *s = p->choices; *s;) {
                const char *e = strchr(s, '|');
                size_t n = e ? (size_t)(e - s) : strlen(s);
                char c[128];
                snprintf(c, sizeof c, "%.*s", (int)n, s);
                if (s != p->choices) fputs(", ", out);
                yq(out, c);
                if (!e) break;
                s = e + 1;
            }
            fputs("]\n", out);
        }
        fprintf(out, "    hashed: %s\n", p->flags & GP_PARAM_RESOURCE ? "false" : "true");
        if (p->flags & GP_PARAM_RESOURCE) fputs("    resource: true\n", out);
        if (p->type == GP_PARAM_PATH && (p->flags & GP_PARAM_PATH_ESCAPE))
            fputs("    path_escape: true\n", out);
        fputs("    description: ", out);
        yq(out, p->description);
        fputc('\n', out);
    }
    fputs("ports:", out);
    if (!d->ports || !d->ports->name) fputs(" {}", out);
    fputc('\n', out);
    for (const struct gp_port_spec *p = d->ports; p && p->name; p++) {
        fprintf(out, "  %s:\n    dir: %s\n    type: %s\n    format: %s\n    flags: [", p->name,
                p->dir == GP_PORT_IN ? "in" : "out", p->type, p->format);
        sep = "";
        if (p->flags & GP_PORT_OPTIONAL) fputs("optional", out), sep = ", ";
        if (p->flags & GP_PORT_MANY) fprintf(out, "%smany", sep);
        fputs("]\n    description: ", out);
        yq(out, p->description);
        fputc('\n', out);
    }
}
