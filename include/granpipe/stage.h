/*
 * granpipe/stage.h: the stage plugin ABI, written as a specification.
 *
 * A stage is a step of a pipeline (generate a mixture, run a DEM tumbler, bin, fit, ...). Each
 * stage library (a shared object loaded with dlopen) exports exactly one symbol:
 *
 *     GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index);
 *
 * which returns a pointer to a static const descriptor for index 0, 1, ... n-1 and NULL after
 * the last, so one library MAY hold several stages. Every other symbol MUST be hidden
 * (-fvisibility=hidden; the test suite checks `nm -D`).
 *
 * The words MUST, MUST NOT, SHOULD and MAY are used as in RFC 2119.
 *
 * Versioning
 *   The descriptor starts with abi_major, abi_minor, struct_size and an ABI value block. Before
 *   calling any function of the descriptor, the host checks that abi_major equals its own
 *   GP_STAGE_ABI_MAJOR, that abi_minor is at most its own GP_STAGE_ABI_MINOR, that struct_size
 *   covers every field of this version, and that the ABI value block equals its own byte for byte.
 *   A mismatch is refused with a message that names the field. Fields are only ever appended; a
 *   minor version adds fields at the end (gated by struct_size), a major version changes layout.
 *
 * Parameters
 *   Stages declare their parameters in a table (struct gp_param_spec); they never parse YAML.
 *   The host validates every value against the table (type, range, enum choices, unknown keys
 *   with a nearest-name suggestion), applies defaults and presets, and fills a config struct of
 *   cfg_size bytes at the declared offsets before calling create(). Parameters with
 *   GP_PARAM_RESOURCE (threads, memory) are not part of the task key; all others are hashed.
 *
 * Ports
 *   Inputs and outputs are typed ports (struct gp_port_spec). The pipeline builder checks every
 *   edge (`needs: { species: mix.species }`) before anything runs. Each output port produces
 *   exactly one artifact file at the path the host gives (api->output_path); the host makes the
 *   file durable, content-hashes it and stores it. Inputs are read-only files (api->input_path).
 *
 * Lifecycle (one task = one call sequence, in a process of its own)
 *   1. check(cfg, msg, size)        optional; MAY be called at plan time without a task, MUST be
 *                                   pure (no I/O, no allocation through the host).
 *   2. create(api, task, cfg, &st)  allocate state; MAY read inputs. On failure it MUST return a
 *                                   status other than GP_OK and MUST have released what it made.
 *   3. run(st)                      do the work, write every non-optional output, record metrics.
 *   4. destroy(st)                  the host MUST call it exactly once if create() succeeded,
 *                                   whatever run() returned.
 *   Stages MUST NOT call exit(), abort() or change signal dispositions; they report errors with
 *   api->error(). A stage that crashes is isolated by the host (it runs in a child process), and
 *   the task is recorded as failed with the signal.
 *
 * Threads
 *   The host calls the callbacks from one thread. A stage MAY use threads (OpenMP) inside run(),
 *   sized by api->threads(); host API functions MUST then be called from the calling thread only,
 *   except where a function says it is thread-safe.
 */
#ifndef GRANPIPE_STAGE_H
#define GRANPIPE_STAGE_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define GP_STAGE_ABI_MAJOR 1
#define GP_STAGE_ABI_MINOR 0

#if defined(__GNUC__)
#define GP_EXPORT       __attribute__((visibility("default")))
#define GP_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define GP_EXPORT
#define GP_PRINTF(f, a)
#endif

/* ---------------------------------------------------------------------------------------------
 * Status codes. Every fallible function of the ABI returns one of these.
 * ------------------------------------------------------------------------------------------- */
#define GP_STATUS_MAP(XX)                                                                          \
    XX(OK, 0, "success")                                                                           \
    XX(EINVAL, 1, "invalid argument or parameter")                                                 \
    XX(ENOMEM, 2, "out of memory")                                                                 \
    XX(EIO, 3, "input/output error")                                                               \
    XX(EFORMAT, 4, "input file has the wrong format or content")                                   \
    XX(ENUMERIC, 5, "numerical method failed")                                                     \
    XX(ECANCELED, 6, "stopped on request")                                                         \
    XX(EABI, 7, "stage ABI mismatch")                                                              \
    XX(ENOTFOUND, 8, "not found")                                                                  \
    XX(ESTORE, 9, "provenance store error")                                                        \
    XX(EINTERNAL, 10, "internal error")

enum gp_status {
#define GP_STATUS_ENUM_(name, value, text) GP_##name = value,
    GP_STATUS_MAP(GP_STATUS_ENUM_)
#undef GP_STATUS_ENUM_
};

/* ---------------------------------------------------------------------------------------------
 * Parameters
 * ------------------------------------------------------------------------------------------- */

/* Types and the C type the host writes at gp_param_spec.offset in the config struct. */
enum gp_param_type {
    GP_PARAM_DOUBLE = 1, /* double */
    GP_PARAM_INT = 2,    /* int64_t */
    GP_PARAM_BOOL = 3,   /* int: 0 or 1 */
    GP_PARAM_STRING = 4, /* const char *, NUL-terminated, host-owned, valid until destroy() */
    GP_PARAM_ENUM = 5,   /* const char *, one of `choices`, host-owned, valid until destroy() */
    GP_PARAM_PATH = 6,   /* const char *, an absolute path resolved by the host */
    GP_PARAM_LIST = 7,   /* struct gp_double_list, host-owned, valid until destroy() */
};

/* A list of numbers, as written in YAML: [0.1, 0.3, 0.5]. */
struct gp_double_list {
    const double *v;
    size_t n;
};

/* Parameter flags. */
#define GP_PARAM_RESOURCE    (1u << 0) /* not in the task key (threads, memory, output cadence) */
#define GP_PARAM_MIN_EXCL    (1u << 1) /* min is exclusive: value > min */
#define GP_PARAM_MAX_EXCL    (1u << 2) /* max is exclusive: value < max */
#define GP_PARAM_PATH_ESCAPE (1u << 3) /* PATH may point outside the workspace */

/*
 * One declared parameter. Tables end with an entry whose name is NULL.
 *   name          identifier as written in YAML (letters, digits, '_').
 *   default_value default written as YAML text ("0.4", "true", "[1, 2]", "mixed"); NULL means the
 *                 parameter is required.
 *   min, max      inclusive bounds for DOUBLE and INT values and every LIST element, unless the
 *                 EXCL flags say otherwise. Use -HUGE_VAL / HUGE_VAL for no bound.
 *   unit          SI unit symbol as in H5MD ("m", "kg m-3", "s-1", "1" for dimensionless, "" none).
 *   choices       ENUM only: the allowed values separated by '|' ("mixed|segregated").
 *   offset        offsetof(struct <stage cfg>, field).
 *   description   one line, lower case, no final full stop.
 */
struct gp_param_spec {
    const char *name;
    uint32_t type; /* enum gp_param_type */
    uint32_t flags;
    const char *default_value;
    double min;
    double max;
    const char *unit;
    const char *choices;
    size_t offset;
    const char *description;
};

/*
 * A named set of parameter values (`preset: quick`). The host applies a preset's values first,
 * then the pipeline's own values; the task key holds the resulting values, not the preset name,
 * so a preset and the same values written out share their cached results.
 *   values  NULL-terminated array of "name=value" strings (value as YAML text).
 */
struct gp_preset {
    const char *name;
    const char *description;
    const char *const *values;
};

/* ---------------------------------------------------------------------------------------------
 * Ports
 * ------------------------------------------------------------------------------------------- */
enum gp_port_dir { GP_PORT_IN = 1, GP_PORT_OUT = 2 };

#define GP_PORT_OPTIONAL (1u << 0) /* input: may be left unconnected; output: may be absent */
#define GP_PORT_MANY     (1u << 1) /* input: accepts several artifacts (fan-in with `over:`) */

/*
 * One declared port. Tables end with an entry whose name is NULL.
 *   type    what flows: "species", "particles", "trajectory", "deposit", "fields", "table",
 *           "scalars", ... An edge is valid only between an output and an input of equal type.
 *   format  the artifact's file format and extension: "h5" (HDF5: the host checks the signature),
 *           "json" (the host checks it parses), or "csv", "html", "png", "txt" (stored as is).
 */
struct gp_port_spec {
    const char *name;
    uint32_t dir; /* enum gp_port_dir */
    uint32_t flags;
    const char *type;
    const char *format;
    const char *description;
};

/* ---------------------------------------------------------------------------------------------
 * The host API table. Passed to create(); valid until destroy() returns. Functions are only ever
 * appended; a stage that needs a function of a later minor version checks api->struct_size.
 * Unless stated otherwise, functions MUST be called from the thread that called create()/run().
 * ------------------------------------------------------------------------------------------- */
struct gp_task; /* opaque: the running task, owned by the host */

enum gp_log_level { GP_LOG_ERROR = 0, GP_LOG_WARN = 1, GP_LOG_INFO = 2, GP_LOG_DEBUG = 3 };

struct gp_host_api {
    uint32_t struct_size;
    uint32_t abi_minor;

    /* Memory. alloc/calloc return NULL when out of memory (or when the host injects a failure in
     * tests); stages MUST handle that. free(NULL) is a no-op. Memory obtained here MUST be
     * released with free() of the same table. Thread-safe. */
    void *(*alloc)(struct gp_task *task, size_t size);
    void *(*calloc)(struct gp_task *task, size_t count, size_t size);
    void (*free)(struct gp_task *task, void *ptr);

    /* Append a line to the task's log (logs/<task>.log). Thread-safe. */
    void (*log)(struct gp_task *task, int level, const char *fmt, ...) GP_PRINTF(3, 4);

    /* Record the task's error message (host-owned copy; the last call wins) and return status,
     * so that `return api->error(task, GP_EINVAL, "...")` reads naturally. Messages follow git's
     * rules: lower case, no final full stop, say what failed first, quote the object. */
    int (*error)(struct gp_task *task, int status, const char *fmt, ...) GP_PRINTF(3, 4);

    /* Report progress: fraction in [0, 1] of the task's work, and an optional short note
     * ("t = 1.20 s of 42 s"; NULL for none). Cheap; the host rate-limits what it forwards. */
    void (*progress)(struct gp_task *task, double fraction, const char *note);

    /* Record a named scalar metric (a queryable column: A, B, c_eq, sigma_hat, wall_s). Names
     * follow the parameter rules; unit as in gp_param_spec. Recording a name twice replaces it.
     * A stage that resumes from its scratch directory reports `wall_s` [s], its work's wall time
     * over all attempts: the host's estimates of task time (`plan`, the run's ETA) use it, since
     * the host sees only the last attempt's.
     * Returns GP_OK, GP_EINVAL for a bad name or non-finite value, GP_ENOMEM. */
    int (*metric)(struct gp_task *task, const char *name, double value, const char *unit);

    /* The path where the stage MUST write the artifact of output port `port` (a file that does
     * not exist yet, in a host temporary directory). NULL if there is no such output port. The
     * string is host-owned and valid until destroy(). */
    const char *(*output_path)(struct gp_task *task, const char *port);

    /* Number of artifacts connected to input port `port` (0 for an unconnected optional port,
     * 1 for a plain edge, n for fan-in), and the read-only path of the i-th (0-based), in the
     * order of the sweep. NULL when out of range. Host-owned, valid until destroy(). */
    size_t (*input_count)(struct gp_task *task, const char *port);
    const char *(*input_path)(struct gp_task *task, const char *port, size_t index);

    /* The value of sweep variable `name` for the i-th artifact of input `port`, for fan-in
     * stages that need to know which point an input came from. Returns GP_OK and sets *value,
     * or GP_ENOTFOUND when the variable is not a numeric sweep variable of that input. */
    int (*input_sweep_value)(struct gp_task *task, const char *port, size_t index, const char *name,
                             double *value);

    /* A directory private to this task key that survives an interrupted attempt (checkpoints go
     * here); removed by the host after the task succeeds. Host-owned string. */
    const char *(*scratch_dir)(struct gp_task *task);

    /* A 64-bit seed derived from the task key: the same inputs and parameters give the same
     * seed. Stages that use randomness MUST derive it from here (or from a declared seed
     * parameter) so results are reproducible. */
    uint64_t (*seed)(struct gp_task *task);

    /* A uniform double in [0, 1) from the host's generator for this task (mt19937 seeded with
     * seed()). Not thread-safe. */
    double (*uniform)(struct gp_task *task);

    /* Number of threads the stage may use (the stage's `resources: {threads: N}`), at least 1. */
    int (*threads)(struct gp_task *task);

    /* Nonzero once the host asked the task to stop (Ctrl-C, timeout soon): a long stage SHOULD
     * poll it, write a checkpoint and return GP_ECANCELED. Thread-safe. */
    int (*should_stop)(struct gp_task *task);

    /* Identity strings for provenance written into artifacts: the task key (64 hex digits) and
     * the granpipe version. Host-owned, valid until destroy(). */
    const char *(*task_key)(struct gp_task *task);
    const char *(*host_version)(struct gp_task *task);
};

/* ---------------------------------------------------------------------------------------------
 * The stage descriptor
 * ------------------------------------------------------------------------------------------- */

/* Compile-time values that break a stage silently if they differ; compared with memcmp. Only
 * uint32_t members: no padding. */
struct gp_abi_values {
    uint32_t sizeof_pointer;
    uint32_t sizeof_size_t;
    uint32_t sizeof_double;
    uint32_t sizeof_param_spec;
    uint32_t sizeof_port_spec;
    uint32_t sizeof_preset;
};

#define GP_ABI_VALUES_INIT                                                                         \
    {                                                                                              \
        (uint32_t)sizeof(void *), (uint32_t)sizeof(size_t), (uint32_t)sizeof(double),              \
            (uint32_t)sizeof(struct gp_param_spec), (uint32_t)sizeof(struct gp_port_spec),         \
            (uint32_t)sizeof(struct gp_preset)                                                     \
    }

/* Descriptor flags (what the scheduler may assume). */
#define GP_STAGE_DETERMINISTIC (1u << 0) /* same key gives the same artifacts bit for bit */
#define GP_STAGE_USES_RNG      (1u << 1) /* randomness comes from api->seed()/uniform() */

struct gp_stage_desc {
    uint32_t abi_major;   /* GP_STAGE_ABI_MAJOR the stage was built with */
    uint32_t abi_minor;   /* GP_STAGE_ABI_MINOR the stage was built with */
    uint32_t struct_size; /* sizeof(struct gp_stage_desc) the stage was built with */
    struct gp_abi_values abi;

    const char *name;       /* "dem.tumbler": lower case, digits, '_' and '.' */
    const char *version;    /* the stage's own version, "1.2.0" */
    uint32_t cache_version; /* bump to invalidate cached results on purpose; part of the key */
    const char *build_id;   /* e.g. git describe at build time; provenance only, not in the key */
    uint32_t flags;         /* GP_STAGE_* */
    const char *summary;    /* one line: what the stage does */

    const struct gp_param_spec *params; /* terminated by a NULL name */
    size_t cfg_size;                    /* bytes of the config struct the host fills */
    const struct gp_preset *presets;    /* NULL, or terminated by a NULL name */
    const struct gp_port_spec *ports;   /* terminated by a NULL name */

    /* Optional cross-parameter validation: return GP_OK, or GP_EINVAL with a message of at most
     * msg_size bytes written to msg naming the parameter(s), the allowed range and a hint. */
    int (*check)(const void *cfg, char *msg, size_t msg_size);

    /* Required. cfg is host-owned and valid until destroy() returns. */
    int (*create)(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                  void **state);
    int (*run)(void *state);
    void (*destroy)(void *state);
};

/* The header every descriptor starts with. */
#define GP_STAGE_DESC_HEADER                                                                       \
    .abi_major = GP_STAGE_ABI_MAJOR, .abi_minor = GP_STAGE_ABI_MINOR,                              \
    .struct_size = (uint32_t)sizeof(struct gp_stage_desc), .abi = GP_ABI_VALUES_INIT

#ifndef GP_BUILD_ID
#define GP_BUILD_ID "unknown"
#endif

/* The one symbol a stage library exports. Declared here so that stages compiled with
 * -Wmissing-prototypes (gp_warnings) need no declaration of their own; the host never defines it
 * and looks it up with dlsym(GP_STAGE_DESCRIPTOR_SYMBOL). */
GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index);
typedef const struct gp_stage_desc *(*gp_stage_descriptor_fn)(uint32_t index);
#define GP_STAGE_DESCRIPTOR_SYMBOL "gp_stage_descriptor"

#ifdef __cplusplus
}
#endif

#endif /* GRANPIPE_STAGE_H */
