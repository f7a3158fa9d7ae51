/*
 * params_preimage.c: the hashed part of canonical params, as it goes into the task key.
 */
#include "gp_sha256.h"
#include "plugins_int.h"

#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static json_t *path_identity(const char *abs, const char *workspace)
{
    if (!abs[0]) return json_string("");
    const char *rel = abs;
    size_t n = workspace ? strlen(workspace) : 0;
    while (n > 1 && workspace[n - 1] == '/') n--;
    if (n && !strncmp(abs, workspace, n) && (abs[n] == '/' || abs[n] == 0))
        rel = abs[n] ? abs + n + 1 : ".";
    struct stat st;
    char hex[GP_SHA256_HEX_LEN + 1];
    if (stat(abs, &st) == 0 && S_ISREG(st.st_mode) && gp_sha256_file(abs, hex, NULL) == 0) {
        size_t len = strlen(rel) + GP_SHA256_HEX_LEN + 16;
        char *s = malloc(len);
        if (!s) return NULL;
        snprintf(s, len, "%s#sha256:%s", rel, hex);
        json_t *j = json_string(s);
        free(s);
        return j;
    }
    return json_string(rel);
}

json_t *gp_plugins_params_preimage(const struct gp_stage_desc *desc, const json_t *params,
                                   const char *workspace)
{
    json_t *out = json_object();
    for (const struct gp_param_spec *p = desc->params; out && p && p->name; p++) {
        if (p->flags & GP_PARAM_RESOURCE) continue;
        json_t *v = json_object_get(json_object_get(params, p->name), "value");
        if (!v) continue;
        json_t *x = p->type == GP_PARAM_PATH && json_is_string(v)
                        ? path_identity(json_string_value(v), workspace)
                        : json_incref(v);
        if (!x || json_object_set_new(out, p->name, x)) {
            json_decref(out);
            return NULL;
        }
    }
    return out;
}
