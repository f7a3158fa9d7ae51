/*
 * plugins_int.h: internals shared by the files of the plugin host (gp__ names). Not installed.
 */
#ifndef GP_PLUGINS_INT_H
#define GP_PLUGINS_INT_H

#include "gp_plugins.h"

#include <stdarg.h>

/* snprintf into buf that never overflows and tolerates a NULL/0 buffer. */
void gp__fmt(char *buf, size_t size, const char *fmt, ...) GP_PRINTF(3, 4);

/* Type a YAML scalar by the core schema: plain scalars may be null/bool/int/real, quoted
 * ones are strings. Returns a new reference, NULL when out of memory. */
json_t *gp__scalar_to_json(const char *text, size_t len, int plain);

/* Bytes a parameter of `type` takes in the config struct (the C type of stage.h), 0 if unknown. */
size_t gp__field_size(uint32_t type);

/* A default or preset value of spec as written in the table (text types take the text as is). */
json_t *gp__spec_text_json(const struct gp_param_spec *spec, const char *text);

/* Split "a|b|c" choices: returns nonzero when word is one of them. */
int gp__choice_ok(const char *choices, const char *word);
/* The nearest choice to word into out (empty when none). */
void gp__choice_nearest(const char *choices, const char *word, char *out, size_t size);

/* The parameter spec called name, or NULL. */
const struct gp_param_spec *gp__param_find(const struct gp_stage_desc *desc, const char *name);

/* Check and normalise one value against spec (type and range). On success returns a new
 * reference to the normalised value; else NULL with a message (and maybe a hint) in msg/hint.
 * PATH values are returned as given (strings); resolution is the caller's job. */
json_t *gp__param_normalise(const struct gp_param_spec *spec, const json_t *v, char *msg,
                            size_t msg_size, char *hint, size_t hint_size);

/* Render a value for messages ("1.5", "'abc'", "[1, 2]"). */
void gp__value_text(const json_t *v, char *buf, size_t size);
/* Render the allowed range of spec ("(0, 1] 1", "at least 1") into buf. */
void gp__range_text(const struct gp_param_spec *spec, char *buf, size_t size);

/* Open the stage library at path for loading, once: resolve it (symlinks included) into real,
 * open the resolved directory and check it (owner: the effective user or root; not group- or
 * world-writable, sticky or not), open the file in that directory without following a link
 * (O_RDONLY | O_CLOEXEC | O_NOFOLLOW) and check the open file (regular, same owner and mode
 * rules). Returns the descriptor (the caller closes it; load it through /proc/self/fd/N so the
 * checked file is the loaded one), or -1 with the reason in why, which starts with the resolved
 * path: "/p/x.so is in a world-writable directory". Thread-safe. */
int gp__library_open_fd(const char *path, char *real, size_t real_size, char *why, size_t n);

#endif
