/*
 * scalar.c: YAML scalar typing (YAML 1.2 core schema) into jansson values, parsing of default
 * and preset value text, and small formatting helpers.
 */
#include "plugins_int.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

void gp__fmt(char *buf, size_t size, const char *fmt, ...)
{
    if (!buf || !size) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, size, fmt, ap);
    va_end(ap);
}

size_t gp__field_size(uint32_t type)
{
    switch (type) {
    case GP_PARAM_DOUBLE:
        return sizeof(double);
    case GP_PARAM_INT:
        return sizeof(int64_t);
    case GP_PARAM_BOOL:
        return sizeof(int);
    case GP_PARAM_STRING:
    case GP_PARAM_ENUM:
    case GP_PARAM_PATH:
        return sizeof(const char *);
    case GP_PARAM_LIST:
        return sizeof(struct gp_double_list);
    }
    return 0;
}

const char *gp_plugins_type_name(uint32_t type)
{
    switch (type) {
    case GP_PARAM_DOUBLE:
        return "double";
    case GP_PARAM_INT:
        return "int";
    case GP_PARAM_BOOL:
        return "bool";
    case GP_PARAM_STRING:
        return "string";
    case GP_PARAM_ENUM:
        return "enum";
    case GP_PARAM_PATH:
        return "path";
    case GP_PARAM_LIST:
        return "list";
    default:
        return "?";
    }
}

static int is_digits(const char *s, const char *end, const char *set)
{
    if (s == end) return 0;
    for (; s < end; s++)
        if (!strchr(set, *s)) return 0;
    return 1;
}

/* [-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)? */
static int is_float_syntax(const char *s, const char *end)
{
    if (s < end && (*s == '-' || *s == '+')) s++;
    const char *m = s;
    int digits = 0;
    while (s < end && *s >= '0' && *s <= '9') s++, digits++;
    if (s < end && *s == '.') {
        s++;
        while (s < end && *s >= '0' && *s <= '9') s++, digits++;
    }
    if (!digits || (s - m == 1 && *m == '.')) return 0;
    if (s < end && (*s == 'e' || *s == 'E')) {
        s++;
        if (s < end && (*s == '-' || *s == '+')) s++;
        if (!(s < end && *s >= '0' && *s <= '9')) return 0;
        while (s < end && *s >= '0' && *s <= '9') s++;
    }
    return s == end;
}

json_t *gp__scalar_to_json(const char *text, size_t len, int plain)
{
    if (!plain) return json_stringn(text, len);
    char buf[128];
    if (len < sizeof buf) {
        memcpy(buf, text, len);
        buf[len] = 0;
        const char *e = buf + len;
        if (!len || !strcmp(buf, "~") || !strcmp(buf, "null") || !strcmp(buf, "Null") ||
            !strcmp(buf, "NULL"))
            return json_null();
        if (!strcmp(buf, "true") || !strcmp(buf, "True") || !strcmp(buf, "TRUE"))
            return json_true();
        if (!strcmp(buf, "false") || !strcmp(buf, "False") || !strcmp(buf, "FALSE"))
            return json_false();
        const char *s = buf + (buf[0] == '-' || buf[0] == '+');
        int base = 0;
        if (is_digits(s, e, "0123456789"))
            base = 10;
        else if (!strncmp(buf, "0x", 2) && is_digits(buf + 2, e, "0123456789abcdefABCDEF"))
            base = 16;
        else if (!strncmp(buf, "0o", 2) && is_digits(buf + 2, e, "01234567"))
            base = 8;
        if (base) {
            errno = 0;
            const char *from = base == 10 ? buf : buf + 2;
            long long v = strtoll(from, NULL, base);
            if (errno != ERANGE) return json_integer(v);
            double d = strtod(buf, NULL);
            return json_real(d);
        }
        if (is_float_syntax(buf, e)) {
            double d = strtod(buf, NULL);
            if (isfinite(d)) return json_real(d);
        }
    }
    return json_stringn(text, len);
}

static json_t *node_to_json(yaml_document_t *doc, yaml_node_t *node, int depth)
{
    if (!node || depth > 64) return NULL;
    switch (node->type) {
    case YAML_SCALAR_NODE:
        return gp__scalar_to_json((const char *)node->data.scalar.value, node->data.scalar.length,
                                  node->data.scalar.style == YAML_PLAIN_SCALAR_STYLE);
    case YAML_SEQUENCE_NODE: {
        json_t *a = json_array();
        for (yaml_node_item_t *it = node->data.sequence.items.start;
             a && it < node->data.sequence.items.top; it++) {
            json_t *x = node_to_json(doc, yaml_document_get_node(doc, *it), depth + 1);
            if (!x || json_array_append_new(a, x)) {
                json_decref(a);
                return NULL;
            }
        }
        return a;
    }
    case YAML_MAPPING_NODE: {
        json_t *o = json_object();
        for (yaml_node_pair_t *p = node->data.mapping.pairs.start;
             o && p < node->data.mapping.pairs.top; p++) {
            yaml_node_t *k = yaml_document_get_node(doc, p->key);
            if (!k || k->type != YAML_SCALAR_NODE) {
                json_decref(o);
                return NULL;
            }
            json_t *x = node_to_json(doc, yaml_document_get_node(doc, p->value), depth + 1);
            if (!x || json_object_setn_new(o, (const char *)k->data.scalar.value,
                                           k->data.scalar.length, x)) {
                json_decref(o);
                return NULL;
            }
        }
        return o;
    }
    default:
        return NULL;
    }
}

json_t *gp_plugins_scalar_json(const char *text, size_t len, int plain)
{
    return gp__scalar_to_json(text, len, plain);
}

json_t *gp_plugins_parse_scalar_text(const char *text)
{
    if (!text) return NULL;
    /* Fast path: a plain scalar (no indicators, quotes, collections or comments) is typed
     * directly; defaults are parsed once per parameter per task, and a libyaml parser costs
     * tens of kilobytes of set-up each time. */
    size_t len = strlen(text);
    if (len && !strpbrk(text, "[]{},:#'\"&*!|>%@`\n\r\t") && text[0] != ' ' && text[0] != '-' &&
        text[0] != '?' && text[len - 1] != ' ')
        return gp__scalar_to_json(text, len, 1);
    if (len && text[0] == '-' && !strpbrk(text + 1, "[]{},:#'\"&*!|>%@` \n\r\t"))
        return gp__scalar_to_json(text, len, 1); /* a negative number like -1e-3 */
    yaml_parser_t parser;
    yaml_document_t doc;
    if (!yaml_parser_initialize(&parser)) return NULL;
    yaml_parser_set_input_string(&parser, (const unsigned char *)text, strlen(text));
    json_t *out = NULL;
    if (yaml_parser_load(&parser, &doc)) {
        yaml_node_t *root = yaml_document_get_root_node(&doc);
        out = root ? node_to_json(&doc, root, 0) : json_null();
        yaml_document_delete(&doc);
    }
    yaml_parser_delete(&parser);
    return out;
}

void gp__value_text(const json_t *v, char *buf, size_t size)
{
    if (!v) {
        gp__fmt(buf, size, "nothing");
        return;
    }
    switch (json_typeof(v)) {
    case JSON_INTEGER:
        gp__fmt(buf, size, "%" JSON_INTEGER_FORMAT, json_integer_value(v));
        break;
    case JSON_REAL:
        gp__fmt(buf, size, "%.17g", json_real_value(v));
        {
            /* prefer a short form when it reads back */
            char t[40];
            for (int p = 6; p <= 17; p++) {
                snprintf(t, sizeof t, "%.*g", p, json_real_value(v));
                if (strtod(t, NULL) == json_real_value(v)) {
                    gp__fmt(buf, size, "%s", t);
                    break;
                }
            }
        }
        break;
    case JSON_STRING:
        gp__fmt(buf, size, "'%s'", json_string_value(v));
        break;
    case JSON_TRUE:
        gp__fmt(buf, size, "true");
        break;
    case JSON_FALSE:
        gp__fmt(buf, size, "false");
        break;
    case JSON_NULL:
        gp__fmt(buf, size, "null");
        break;
    case JSON_ARRAY:
        gp__fmt(buf, size, "a list");
        break;
    case JSON_OBJECT:
        gp__fmt(buf, size, "a mapping");
        break;
    }
}

json_t *gp__spec_text_json(const struct gp_param_spec *spec, const char *text)
{
    /* for text types the default is the text itself, unless it is written quoted */
    if (spec && (spec->type == GP_PARAM_STRING || spec->type == GP_PARAM_ENUM ||
                 spec->type == GP_PARAM_PATH)) {
        if (text[0] != '"' && text[0] != '\'') return json_string(text);
    }
    return gp_plugins_parse_scalar_text(text);
}
