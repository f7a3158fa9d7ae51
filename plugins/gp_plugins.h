/*
 * gp_plugins.h: the plugin host. Finds stage libraries on the search path, loads them with
 * dlopen, checks their ABI before calling anything, validates their descriptor tables, keeps a
 * registry of stages by name, validates parameter values against a stage's table, resolves them
 * into canonical params (JSON), fills the stage's config struct, and prints descriptors.
 *
 * Errors: functions that can fail return enum gp_status (include/granpipe/stage.h) and write a
 * message (git style: lower case, no final full stop) to a caller buffer, or report through a
 * struct gp_plugins_sink. Nothing here prints on its own or exits.
 *
 * Thread-safety: a registry only grows after gp_plugins_open() (lazy loading, under a lock); its
 * query functions may be called from several threads at once. Everything else is reentrant (no
 * global state) except where noted.
 */
#ifndef GP_PLUGINS_H
#define GP_PLUGINS_H

#include <stdio.h>

#include <granpipe/stage.h>
#include <jansson.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Registry
 * ------------------------------------------------------------------------------------------- */
struct gp_plugins; /* opaque: the loaded libraries and their stages */

struct gp_plugins_options {
    /* Directories searched before everything else, in order (e.g. from a --stage-path option).
     * NULL-terminated; may be NULL. Ownership: caller keeps; copied. */
    const char *const *dirs;
    /* Nonzero: do not search GRANPIPE_STAGE_PATH, the build-tree and the install stage dirs. */
    int no_default_dirs;
    /* Nonzero: list the libraries but load them only when needed, so that a process running a
     * few stages maps only their libraries (cheaper start-up and forks). gp_plugins_find()
     * loads, in search order, the libraries named after the stage (the part of its name before
     * the first '.': `dem.heap` -> dem.so), and all others only when none of those has it; a
     * library so named thus wins over a differently named one earlier on the path, and once
     * returned, a stage stays the answer. Every other query (count, stage, suggest, list,
     * warnings) loads everything first. */
    int lazy;
};

/*
 * Open a registry: load every *.so (or, lazily, as needed) in every search directory, in search
 * order:
 *   opt->dirs, then GRANPIPE_STAGE_PATH (colon-separated; empty entries are ignored, they never
 *   mean '.'), then the build-tree stage dir, then the install stage dir.
 * A library that cannot be used (unsafe permissions, dlopen failure, no descriptor symbol, ABI
 * mismatch, invalid tables) is skipped with a warning; so is a stage whose name an earlier
 * library already provides (first in search order wins). opt may be NULL.
 * Returns the registry (never NULL except when out of memory). Ownership: caller owns, release
 * with gp_plugins_close(), which dlcloses the libraries: every descriptor, config and string
 * obtained from the registry is invalid afterwards.
 */
struct gp_plugins *gp_plugins_open(const struct gp_plugins_options *opt);
void gp_plugins_close(struct gp_plugins *reg); /* NULL is a no-op */

/* Warnings collected by gp_plugins_open (one line each, no newline). Borrowed until close. */
size_t gp_plugins_warning_count(const struct gp_plugins *reg);
const char *gp_plugins_warning(const struct gp_plugins *reg, size_t i);
/* Print every warning as "granpipe: warning: ...\n" to out. */
void gp_plugins_print_warnings(const struct gp_plugins *reg, FILE *out);

/* The directories searched, in order (the ones that were considered; they may not exist). */
size_t gp_plugins_dir_count(const struct gp_plugins *reg);
const char *gp_plugins_dir(const struct gp_plugins *reg, size_t i);

/* Stages in the registry, sorted by name. i < count. Borrowed until close. */
size_t gp_plugins_count(const struct gp_plugins *reg);
const struct gp_stage_desc *gp_plugins_stage(const struct gp_plugins *reg, size_t i);

/* The stage called `name`, or NULL. */
const struct gp_stage_desc *gp_plugins_find(const struct gp_plugins *reg, const char *name);

/* Why a library that might provide the unknown stage `name` was not loaded: the reason for the
 * library named after the stage (as lazy lookups name them: `dem.heap` -> dem.so) if it was
 * refused or failed to load, else for the first library or search directory refused by the trust
 * rules (a library that loaded but is broken, e.g. built for another ABI, is not named for
 * stages it is not named after); NULL when there is none.
 * Reasons read "/p/x.so is in a world-writable directory", "stage directory /p is world-writable",
 * "GRANPIPE_STAGE_PATH entry 'lib' is relative (use an absolute path)" or a load error. Borrowed
 * until gp_plugins_close(). Loads what lazy mode left out; thread-safe like gp_plugins_find(). */
const char *gp_plugins_refusal(const struct gp_plugins *reg, const char *name);

/* The nearest stage name to an unknown `name` (edit distance), or NULL when nothing is close. */
const char *gp_plugins_suggest(const struct gp_plugins *reg, const char *name);

/* The absolute path of the library that provides desc (a descriptor of this registry), or
 * NULL. Borrowed until close. */
const char *gp_plugins_library(const struct gp_plugins *reg, const struct gp_stage_desc *desc);

/*
 * Check one library file without keeping it: permissions, dlopen, descriptor symbol, ABI and
 * tables of every stage. Returns GP_OK, or GP_EABI / GP_ENOTFOUND / GP_EIO / GP_EINVAL with
 * the message in err (the same text gp_plugins_open warns with). Used by tests and `granpipe
 * stages --check`. Thread-safe.
 */
enum gp_status gp_plugins_check_library(const char *path, char *err, size_t err_size);

/*
 * Check one descriptor: ABI header first (only those fields are read when it fails), then
 * the name, the parameter table (names, types, defaults parse and lie in range, enum defaults
 * among choices, offsets inside cfg_size), presets (known names, values valid), ports (names,
 * direction, type, format "h5" or "json") and callbacks. `library` is used in messages (may be
 * NULL). Returns GP_OK or GP_EABI/GP_EINVAL with the first problem in err. Thread-safe.
 */
enum gp_status gp_plugins_check_desc(const struct gp_stage_desc *desc, const char *library,
                                     char *err, size_t err_size);

/* `granpipe describe STAGE`: desc as a YAML document (library may be NULL). */
void gp_plugins_describe(const struct gp_stage_desc *desc, const char *library, FILE *out);
/* `granpipe stages`: one line per stage: name, version, summary, library. */
void gp_plugins_list(const struct gp_plugins *reg, FILE *out);

/* ---------------------------------------------------------------------------------------------
 * Parameters
 * ------------------------------------------------------------------------------------------- */

/* Where a problem was found. line/col are 1-based; 0 means unknown. file is an index the caller
 * gives meaning to (the pipeline front end: 0 the pipeline file, 1 the --set overrides). */
struct gp_plugins_loc {
    int file, line, col;
};

/* Where parameter problems go. report() receives a message and an optional hint (NULL). The
 * strings are borrowed for the duration of the call. */
struct gp_plugins_sink {
    void (*report)(void *ctx, struct gp_plugins_loc loc, const char *msg, const char *hint);
    void *ctx;
};

/*
 * One parameter value as written by the user. The value is a jansson value typed the way YAML
 * 1.2's core schema types a plain scalar (integer, real, true/false, null, string; quoted
 * scalars are strings), arrays for sequences. Ownership: caller keeps.
 */
struct gp_plugins_value {
    const char *name;
    json_t *value;
    struct gp_plugins_loc key_loc;   /* the key, for unknown-name errors */
    struct gp_plugins_loc value_loc; /* the value, for type and range errors */
};

/* Path resolution context. */
struct gp_plugins_paths {
    const char *base_dir;  /* relative paths resolve against it (the pipeline file's dir) */
    const char *workspace; /* paths must stay inside it unless GP_PARAM_PATH_ESCAPE */
};

/*
 * Validate and resolve a stage's parameters: start from the defaults, apply the preset (if
 * preset is not NULL; unknown preset names are reported at preset_loc), then the values. Checks
 * unknown names (with a suggestion), types (an integer is fine for a DOUBLE, 1.5 is not an INT,
 * BOOL is true/false, LIST is a sequence of numbers or one number), ranges (with the EXCL flags;
 * the message states the allowed range and unit), enum choices (listed, with a suggestion),
 * required parameters missing (reported at stage_loc), and paths (resolved against
 * paths->base_dir, refused outside paths->workspace without GP_PARAM_PATH_ESCAPE).
 * On success *params_out is the canonical params object
 *     { name: {"type": "double", "value": 2.0, "hashed": true}, ... }
 * with every parameter of the table, values normalised by declared type (DOUBLE as a real even
 * if written 2, INT as an integer, PATH as an absolute path). Ownership: caller owns
 * *params_out (json_decref).
 * Returns GP_OK, or GP_EINVAL after reporting every problem to sink (*params_out NULL).
 */
enum gp_status gp_plugins_params_resolve(const struct gp_stage_desc *desc, const char *preset,
                                         struct gp_plugins_loc preset_loc,
                                         const struct gp_plugins_value *values, size_t n_values,
                                         const struct gp_plugins_paths *paths,
                                         struct gp_plugins_loc stage_loc,
                                         const struct gp_plugins_sink *sink, json_t **params_out);

/*
 * The key pre-image part of canonical params: { name: value } of the hashed (non-RESOURCE)
 * parameters. PATH values are the path relative to `workspace` when inside it (absolute
 * otherwise), followed by "#sha256:<hex>" of the file content when it is a regular file, so the
 * key does not depend on where the workspace lives but does on the file's content.
 * Ownership: caller owns the result. NULL when out of memory.
 */
json_t *gp_plugins_params_preimage(const struct gp_stage_desc *desc, const json_t *params,
                                   const char *workspace);

/*
 * One parameter's value as gp_plugins_params_resolve normalises it (type, range, choices), for
 * the planner's per-point values. Not for PATH parameters (NULL: their resolution needs the
 * paths). Returns a new reference, or NULL when the value is refused (resolve reports why).
 * Thread-safe.
 */
json_t *gp_plugins_param_normalise(const struct gp_param_spec *spec, const json_t *value);

/* A filled config struct and the memory its strings and lists point into. */
struct gp_plugins_cfg;

/*
 * Fill desc's config struct from canonical params (as made by gp_plugins_params_resolve, or
 * parsed from the stored params JSON). Checks that every parameter is present with the right
 * type. Does not call desc->check. Returns GP_OK and *out, or GP_EINVAL/GP_ENOMEM with err.
 * Ownership: caller owns *out (gp_plugins_cfg_destroy).
 */
enum gp_status gp_plugins_cfg_fill(const struct gp_stage_desc *desc, const json_t *params,
                                   struct gp_plugins_cfg **out, char *err, size_t err_size);

/*
 * What `granpipe worker` uses: gp_plugins_cfg_fill from the canonical params JSON text stored
 * with the task, then desc->check if present. Returns GP_OK, or GP_EINVAL (bad JSON, missing
 * or mistyped parameter, check() failed) / GP_ENOMEM with err.
 */
enum gp_status gp_plugins_cfg_from_json(const struct gp_stage_desc *desc, const char *params_json,
                                        struct gp_plugins_cfg **out, char *err, size_t err_size);

/* The config bytes (desc->cfg_size bytes; never NULL, even for cfg_size 0). Borrowed until
 * destroy. */
const void *gp_plugins_cfg_data(const struct gp_plugins_cfg *cfg);
size_t gp_plugins_cfg_size(const struct gp_plugins_cfg *cfg);
void gp_plugins_cfg_destroy(struct gp_plugins_cfg *cfg); /* NULL is a no-op */

/*
 * Set one scalar parameter of a filled config to a normalised value (as gp_plugins_cfg_fill
 * writes it): DOUBLE, INT, BOOL, and STRING/ENUM (the config then borrows value's string, which
 * must outlive the config's use). Returns GP_OK, or GP_EINVAL for another type, a value of the
 * wrong kind, or a field outside cfg_size. Not thread-safe for one cfg.
 */
enum gp_status gp_plugins_cfg_set(struct gp_plugins_cfg *cfg, const struct gp_param_spec *spec,
                                  const json_t *value);

/* Run desc->check on a filled config: GP_OK (also when there is no check), or its status with
 * its message in msg. */
enum gp_status gp_plugins_cfg_check(const struct gp_stage_desc *desc,
                                    const struct gp_plugins_cfg *cfg, char *msg, size_t msg_size);

/* Parse YAML text of a default or preset value ("0.4", "true", "[1, 2]", "mixed") into a value
 * typed as in gp_plugins_value. NULL on a syntax error. Ownership: caller owns the result. */
json_t *gp_plugins_parse_scalar_text(const char *text);
/* Type one YAML scalar by the core schema (plain: null, true/false, integer, real, else string;
 * quoted: string). Returns a new reference, NULL when out of memory. */
json_t *gp_plugins_scalar_json(const char *text, size_t len, int plain);

/* ---------------------------------------------------------------------------------------------
 * Small helpers shared with the pipeline front end
 * ------------------------------------------------------------------------------------------- */

/* Levenshtein distance of a and b (bytes). */
size_t gp_plugins_edit_distance(const char *a, const char *b);
/* The candidate nearest to word if it is close enough to be a plausible typo, else NULL.
 * Returns one of cands (borrowed). */
const char *gp_plugins_nearest(const char *word, const char *const *cands, size_t n);

/* Name of a parameter type ("double", ...), or "?" */
const char *gp_plugins_type_name(uint32_t type);

#ifdef __cplusplus
}
#endif

#endif /* GP_PLUGINS_H */
