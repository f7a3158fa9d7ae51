/*
 * gp_store.h: the granpipe provenance store, written as a specification.
 *
 * A store is one workspace directory (default `.granpipe/`, or GRANPIPE_STORE):
 *
 *     store.db          SQLite database (WAL; synchronous=FULL while writing)
 *     lock              flock()ed by the one writer; holds "pid host start-time" of the holder
 *     objects/xx/<hex>  content-addressed artifacts, named by SHA-256, mode 0444; store.db keeps
 *                       each one's fingerprint (size, mtime_ns, ctime_ns, inode) of its last hash
 *     logs/             task logs (<task key>.log), written by the coordinator
 *     tmp/              partial outputs; emptied by every WRITE open
 *     scratch/          per-task scratch space of workers
 *
 * The database is event-sourced. `events` is append-only (triggers refuse UPDATE and DELETE, also
 * from the sqlite3 shell). Every append updates the projection tables (p_*) in the same
 * transaction through one function that is also used by gp_store_rebuild(), so a rebuild gives
 * identical tables. Users query the views tasks, params, metrics, lineage, runs, artifacts, sweep,
 * run_tasks and the events table (docs/store.md lists every column).
 *
 * Errors: every fallible function returns an enum gp_status (granpipe/stage.h): GP_OK, GP_EINVAL
 * (bad argument or payload), GP_ENOMEM, GP_EIO (file system), GP_EFORMAT (object content does not
 * match), GP_ENOTFOUND (no such store, key or object), GP_ESTORE (database error, store locked,
 * schema too new, query refused). When `err` is not NULL, a one-line message for the user is
 * written to err->msg ("store: ..." or "query: ..."); it is left untouched on GP_OK.
 *
 * Threads: a struct gp_store is not thread-safe; use one handle from one thread at a time.
 * Different handles may be used from different threads and processes. Only one process may hold
 * a WRITE handle on a directory; any number of READ_ONLY handles may read while it writes.
 * After fork(), a child must not use the parent's handle (open its own, or none).
 */
#ifndef GP_STORE_H
#define GP_STORE_H

#include <granpipe/stage.h>

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

#define GP_STORE_SCHEMA_VERSION 5
#define GP_STORE_DEFAULT_DIR    ".granpipe"

/* SQL for a task's wall time over all its attempts, for a row t of the `tasks` view: its own
 * `wall_s` metric where the stage reports one (a stage that resumes from its scratch directory
 * counts every attempt there; granpipe/stage.h), else the view's wall_s, which is the last
 * attempt's. What estimates of task time use. */
#define GP_SQL_TASK_WALL                                                                           \
    "coalesce((SELECT m.value FROM p_metrics m WHERE m.task_key = t.key AND m.name = 'wall_s' "    \
    "AND m.value > 0), t.wall_s)"

struct gp_store;
struct json_t; /* jansson's json_t */

/* A message for the user; always NUL-terminated. */
struct gp_store_err {
    char msg[512];
};

/* ---------------------------------------------------------------------------------------------
 * Opening (store_open.c)
 * ------------------------------------------------------------------------------------------- */

/* Mode bits for gp_store_open(). */
#define GP_STORE_READ_ONLY  0x0u /* SQLITE_OPEN_READONLY; works while a writer runs */
#define GP_STORE_WRITE      0x1u /* create dirs and db, migrate, take the exclusive lock */
#define GP_STORE_WAIT       0x2u /* with WRITE: block until the lock is free instead of failing */
#define GP_STORE_INIT_EMPTY 0x4u /* with WRITE: replace a 0-byte store.db by a new empty store */
/* In the message of a WRITE open that failed because another process holds the lock. */
#define GP_STORE_BUSY_TEXT "is in use by another granpipe"

/* The directory to use when the user gave none: $GRANPIPE_STORE if set and not empty, else
 * ".granpipe". Returns a static or environment string; do not free. Thread-safe. */
const char *gp_store_default_dir(void);

/*
 * Open the store in `dir` (NULL: gp_store_default_dir()). On GP_OK *out is a new handle the
 * caller closes with gp_store_close().
 *
 * READ_ONLY: fails with GP_ENOTFOUND ("no store at DIR") if DIR/store.db does not exist, and with
 * GP_ESTORE if its schema is newer than this library's or older (a WRITE open upgrades it).
 * Every statement run through the handle is subject to the read-only authorizer of
 * gp_store_query_rows().
 *
 * WRITE: creates DIR, objects/, logs/, tmp/, scratch/ and store.db as needed, then takes an
 * exclusive flock() on DIR/lock. If another process holds it, returns GP_ESTORE with a message
 * that contains GP_STORE_BUSY_TEXT, names the holder's pid, host and start time and tells the
 * user to wait (GP_STORE_WAIT, `--wait`) or use another --store. With GP_STORE_WAIT the call
 * blocks until the lock is free.
 * The lock is released by gp_store_close() or by the death of the process (never stale). Then
 * it applies pending schema migrations (PRAGMA user_version) in one transaction, and empties
 * DIR/tmp/ (partial outputs of a crashed run). On NFS, Lustre or GPFS (statfs) the journal is
 * DELETE instead of WAL; gp_store_is_wal() tells.
 *
 * Refused (GP_ESTORE, the message names the path and says what to do), in both modes: a symbolic
 * link in place of store.db, store.db-wal, -shm, -journal, lock, objects/, logs/, tmp/ or
 * scratch/ ("store: PATH is a symbolic link; a store never follows links out of itself (remove
 * it)"), or another file type there; the default ".granpipe" (no dir, no GRANPIPE_STORE) being
 * a link (a named directory may be one); a 0-byte store.db (SQLite would silently start a new
 * history in it), unless WRITE | GP_STORE_INIT_EMPTY, which creates a new store in its place.
 * WRITE only: a store directory whose owner is not the effective uid (root included).
 */
enum gp_status gp_store_open(const char *dir, unsigned mode, struct gp_store **out,
                             struct gp_store_err *err);

/* Close the handle (rolls back an open transaction, releases the lock). NULL is allowed. */
void gp_store_close(struct gp_store *s);

/* Accessors. Strings are owned by the handle and valid until gp_store_close(). */
const char *gp_store_dir(const struct gp_store *s);    /* absolute path of the directory */
int gp_store_is_writable(const struct gp_store *s);    /* 1 for a WRITE handle */
int gp_store_is_wal(const struct gp_store *s);         /* 1 if journal_mode is WAL */
int gp_store_schema_version(const struct gp_store *s); /* PRAGMA user_version */

/* Paths inside the store, written to buf (size bytes). Return GP_OK, or GP_EINVAL if the
 * result does not fit or the name contains '/'. tmp: DIR/tmp/<name> (same file system as
 * objects/, so gp_store_object_put() can rename it); log: DIR/logs/<name>.log. */
enum gp_status gp_store_tmp_path(const struct gp_store *s, const char *name, char *buf,
                                 size_t size);
enum gp_status gp_store_log_path(const struct gp_store *s, const char *name, char *buf,
                                 size_t size);

/*
 * Paths inside the store that never follow a symbolic link (store_fs.c). `path` is relative to
 * the store's directory ("scratch/<key>") or absolute under gp_store_dir(); ".." and empty
 * components are refused (GP_EINVAL). Every component is opened from the store's directory
 * descriptor with O_NOFOLLOW, so nothing outside the store is ever created, written or removed
 * through them. A symbolic link where a directory or file is expected is refused (GP_ESTORE)
 * with "store: PATH is a symbolic link; a store never follows links out of itself (remove it)";
 * anything else of the wrong type is refused the same way ("... is not a directory"). Messages
 * go to err. Not thread-safe (as the handle).
 *
 * gp_store_mkdir: create the directory and any missing parent (mode 0755), or accept an existing
 * real directory; its absolute path goes to abs (size bytes; abs may be NULL). WRITE handles only.
 * This is how directories handed to stage processes (tmp/<key>-N, scratch/<key>) are made.
 *
 * gp_store_open_file: openat() with flags | O_NOFOLLOW | O_CLOEXEC (and mode with O_CREAT) of an
 * existing parent directory; refuses anything but a regular file (a FIFO does not block). Returns
 * a descriptor the caller closes, or -1.
 *
 * gp_store_remove: remove a file, a link (the link, never its target) or a whole directory tree
 * whose subdirectories are entered only through O_NOFOLLOW opens, so a link a stage planted in
 * its scratch directory loses no file outside. A missing path is GP_OK. WRITE handles only.
 */
enum gp_status gp_store_mkdir(struct gp_store *s, const char *path, char *abs, size_t size,
                              struct gp_store_err *err);
int gp_store_open_file(struct gp_store *s, const char *path, int flags, unsigned mode,
                       struct gp_store_err *err);
enum gp_status gp_store_remove(struct gp_store *s, const char *path, struct gp_store_err *err);

/* ---------------------------------------------------------------------------------------------
 * Events and transactions (store_events.c; projections in store_project.c)
 * ------------------------------------------------------------------------------------------- */

/*
 * Group commit. gp_store_begin() starts a BEGIN IMMEDIATE transaction (waits up to the busy
 * timeout); appends then join it until gp_store_commit() (durable on return: synchronous=FULL)
 * or gp_store_rollback(). Transactions do not nest (GP_EINVAL). If an append fails inside a
 * transaction for a database reason, the whole transaction is rolled back at once and
 * gp_store_commit() returns GP_ESTORE; payload errors (GP_EINVAL) leave the transaction intact.
 * WRITE handles only (GP_EINVAL otherwise).
 */
enum gp_status gp_store_begin(struct gp_store *s, struct gp_store_err *err);
enum gp_status gp_store_commit(struct gp_store *s, struct gp_store_err *err);
/* 1 when the last gp_store_commit() failed in an fsync, after its data was written: SQLite cannot
 * tell then whether the transaction counts, and the next connection to open the database may
 * find it committed after all. 0 after a commit that succeeded or failed before writing. */
int gp_store_commit_unsure(const struct gp_store *s);
enum gp_status gp_store_rollback(struct gp_store *s, struct gp_store_err *err);

/*
 * Append one event and apply it to the projections, atomically. Outside a transaction the
 * append is its own durable transaction. run_id and task_key may be NULL; kind must be
 * [a-z0-9_]+; payload_json must be a JSON object (docs/store.md lists the kinds and payloads;
 * unknown kinds are stored and ignored by the projections). The payload text is stored verbatim.
 * *seq_out (if not NULL) receives the event's seq. Errors: GP_EINVAL (read-only handle, bad kind,
 * payload not a JSON object), GP_ESTORE / GP_EIO (database).
 */
enum gp_status gp_store_append(struct gp_store *s, const char *run_id, const char *kind,
                               const char *task_key, const char *payload_json, int64_t *seq_out,
                               struct gp_store_err *err);

/* As gp_store_append() with a jansson object (borrowed, not modified), stored as compact JSON. */
enum gp_status gp_store_append_json(struct gp_store *s, const char *run_id, const char *kind,
                                    const char *task_key, struct json_t *payload, int64_t *seq_out,
                                    struct gp_store_err *err);

/* As gp_store_append() with the event's time given (unix seconds, 0 <= time <= 1e12) instead
 * of now: for events copied from another store (granpipe archive import), which keep the time
 * they happened. Errors as gp_store_append(), and GP_EINVAL for a bad time. */
enum gp_status gp_store_append_at(struct gp_store *s, double time, const char *run_id,
                                  const char *kind, const char *task_key, const char *payload_json,
                                  int64_t *seq_out, struct gp_store_err *err);

/*
 * Group sync (for a coordinator that ingests many small artifacts): with `on`, the fsyncs of
 * gp_store_object_put() are deferred, and the next gp_store_commit() first flushes the store's
 * file system once (syncfs) and only then commits. The guarantee is unchanged: when commit
 * returns, every object its events name is durable. Objects put outside a transaction are not
 * durable until some later commit. WRITE handles; default off.
 */
void gp_store_set_group_sync(struct gp_store *s, int on);

/* Drop the contents of every projection table and replay all events in seq order, in one
 * transaction. WRITE handles only. *n_events (if not NULL) receives the number replayed. */
enum gp_status gp_store_rebuild(struct gp_store *s, int64_t *n_events, struct gp_store_err *err);

/* SHA-256 (hex) of a canonical dump of every projection table (rows sorted, values typed), to
 * check that gp_store_rebuild() gave identical tables. */
enum gp_status gp_store_projection_digest(struct gp_store *s, char hex[65],
                                          struct gp_store_err *err);

/* ---------------------------------------------------------------------------------------------
 * Cache lookups (store_lookup.c)
 * ------------------------------------------------------------------------------------------- */

enum gp_store_task_status {
    GP_STORE_TASK_UNKNOWN = 0, /* key never seen */
    GP_STORE_TASK_PLANNED,
    GP_STORE_TASK_RUNNING, /* task_started without a terminal event */
    GP_STORE_TASK_SUCCEEDED,
    GP_STORE_TASK_FAILED,
    GP_STORE_TASK_INTERRUPTED,
    GP_STORE_TASK_SKIPPED,
};

/* "planned", "running", ... ("unknown" for anything else). Static string. */
const char *gp_store_task_status_name(enum gp_store_task_status st);

/* What an object file looked like when its content last hashed to its name (object_fingerprints).
 * Reuse trusts the file without reading it only while all four still match (one stat). */
struct gp_store_fingerprint {
    int known; /* 0: none recorded (re-hash before trusting) */
    uint64_t size;
    int64_t mtime_ns;
    int64_t ctime_ns; /* chmod, touch -d, a write, a rename: all move it */
    uint64_t inode;   /* cp -p or a restore makes a new file */
};

struct gp_store_artifact {
    char port[64];
    char sha256[65];
    uint64_t size;
    char format[16];
    int collected; /* 1 if gc (or verify --repair) removed the object: not a cache hit */
    struct gp_store_fingerprint fp; /* of the object, as loaded with the record */
};

/* One task as the cache sees it. artifacts is owned by the record (gp_store_task_rec_free). */
struct gp_store_task_rec {
    enum gp_store_task_status status;
    int attempts;
    double wall_s; /* of the last terminal event, 0 if none */
    int reusable;  /* succeeded and no artifact collected: a cache hit candidate (check the
                      objects with gp_store_artifact_check before reuse) */
    size_t n_artifacts;
    struct gp_store_artifact *artifacts; /* ordered by port */
};

/* Whether `label` is recorded as naming task `key` (the `labels` view): *known gets 1 or 0.
 * One indexed probe. Errors: GP_ESTORE (database). Same thread-safety as the handle. */
enum gp_status gp_store_label_known(struct gp_store *s, const char *key, const char *label,
                                    int *known, struct gp_store_err *err);

/* Look up one key. GP_OK with rec->status GP_STORE_TASK_UNKNOWN if the key is not known.
 * Two indexed queries: fine for single lookups; use gp_store_cache_load() for a whole plan. */
enum gp_status gp_store_task_lookup(struct gp_store *s, const char *key,
                                    struct gp_store_task_rec *rec, struct gp_store_err *err);
void gp_store_task_rec_free(struct gp_store_task_rec *rec);

/* In-memory snapshot of every reusable task (succeeded, nothing collected) with its artifacts:
 * a sorted array searched by binary search. Loaded with one query. Immutable after load, so
 * gp_store_cache_find() is thread-safe; the snapshot does not see later appends. */
struct gp_store_cache_entry {
    const char *key;
    size_t n_artifacts;
    const struct gp_store_artifact *artifacts; /* ordered by port */
};
struct gp_store_cache;

enum gp_status gp_store_cache_load(struct gp_store *s, struct gp_store_cache **out,
                                   struct gp_store_err *err);
/* The entry for key, or NULL if the key is not a reusable task. Pointers valid until free. */
const struct gp_store_cache_entry *gp_store_cache_find(const struct gp_store_cache *c,
                                                       const char *key);
size_t gp_store_cache_size(const struct gp_store_cache *c);
/* gp_store_artifact_check() for an artifact of a snapshot's entry, with each objects/xx
 * directory opened once per snapshot (without following a link, as the single check does) and
 * kept open until gp_store_cache_free: a whole plan's cache pass then costs one stat per object.
 * Same results and errors as gp_store_artifact_check. Not thread-safe for one snapshot (it
 * opens directories as it goes; gp_store_cache_find stays thread-safe). */
enum gp_status gp_store_cache_artifact_check(struct gp_store_cache *c, struct gp_store *s,
                                             const struct gp_store_artifact *a, int deep,
                                             struct gp_store_err *err);
void gp_store_cache_free(struct gp_store_cache *c);

/* Tasks whose last attempt started and never ended (status running): to reconcile at the next
 * start (append task_interrupted, or adopt the job). Array owned by the caller. */
struct gp_store_unfinished {
    char *key;
    char *run_id; /* run of the last event for the task, may be NULL */
    char *host;   /* from task_started, may be NULL */
    int64_t pid;  /* from task_started, 0 if unknown */
    int attempts;
};
enum gp_status gp_store_unfinished(struct gp_store *s, struct gp_store_unfinished **out, size_t *n,
                                   struct gp_store_err *err);
void gp_store_unfinished_free(struct gp_store_unfinished *u, size_t n);

/* ---------------------------------------------------------------------------------------------
 * Pre-images, for `granpipe show` (store_preimage.c)
 * ------------------------------------------------------------------------------------------- */

/* The stored canonical pre-image of key (malloc'd JSON text, caller frees) and its stage name
 * (malloc'd, may be NULL). GP_ENOTFOUND if the key was never planned. */
enum gp_status gp_store_preimage(struct gp_store *s, const char *key, char **preimage, char **stage,
                                 struct gp_store_err *err);

/* The reusable task of `stage` whose pre-image differs from `preimage_json` in the fewest leaf
 * fields (ties: the most recent), skipping exclude_key (may be NULL). On GP_OK *key and
 * *closest_preimage are malloc'd (caller frees) and *n_diff is the number of differing fields.
 * GP_ENOTFOUND if the stage has no reusable task. */
enum gp_status gp_store_closest(struct gp_store *s, const char *stage, const char *preimage_json,
                                const char *exclude_key, char **key, char **closest_preimage,
                                size_t *n_diff, struct gp_store_err *err);

/* Call fn for every leaf path where two JSON documents differ, in sorted path order ("a.b[2]";
 * a value is the compact JSON text or NULL where the path is absent). Returns the number of
 * differences, or -1 if either text is not JSON. Pure; thread-safe. */
typedef void (*gp_store_diff_fn)(void *ctx, const char *path, const char *a, const char *b);
long gp_store_preimage_diff(const char *a_json, const char *b_json, gp_store_diff_fn fn, void *ctx);

/* ---------------------------------------------------------------------------------------------
 * Content-addressed objects (store_objects.c)
 * ------------------------------------------------------------------------------------------- */

/*
 * Move a finished artifact into the store: fsync tmp_path, check its format ("h5": HDF5
 * signature; "json": parses; anything else: no check), SHA-256 it, chmod 0444 and rename it to
 * objects/xx/<hex>, then fsync the directory, and record the object's fingerprint. If an object
 * of that name already exists it is re-hashed (whatever its fingerprint says): if it has that
 * content the temporary file is removed instead (dedup) and its fingerprint refreshed; if not
 * (damaged, even with the same size) it is replaced. tmp_path must be on the store's file system
 * (use gp_store_tmp_path()). On GP_OK out_hex (65 bytes) and *out_size (may be NULL) describe the
 * object and tmp_path is gone. Errors: GP_EIO (file system; tmp_path left in place), GP_EFORMAT
 * (content is not `format`), GP_ESTORE (recording the fingerprint; the object is in place).
 * Works with any handle (a READ_ONLY one records no fingerprint); inside gp_store_begin() the
 * fingerprint joins the transaction. The caller records the artifact with a task_succeeded event
 * only after this returns.
 */
enum gp_status gp_store_object_put(struct gp_store *s, const char *tmp_path, const char *format,
                                   char out_hex[65], uint64_t *out_size, struct gp_store_err *err);

/* DIR/objects/xx/<hex> into buf. GP_EINVAL if hex is not 64 lower-case hex digits or buf is
 * too small. The object need not exist. */
enum gp_status gp_store_object_path(const struct gp_store *s, const char *hex, char *buf,
                                    size_t size);

/*
 * Is the object usable for a cache hit? One stat: GP_ENOTFOUND if it is missing, GP_EFORMAT if
 * its size is not `size`. Then, without `deep`, GP_OK if its recorded fingerprint still holds
 * (size, mtime_ns, ctime_ns and inode unchanged since its content last hashed to hex). Otherwise
 * (deep, no fingerprint, or one that differs) the content is re-hashed: GP_EFORMAT if it does not
 * hash to hex (the fingerprint is dropped), else GP_OK and the fingerprint is refreshed (on a WRITE
 * handle; inside gp_store_begin() it joins the transaction). GP_EIO if it cannot be read,
 * GP_ESTORE if the fingerprint cannot be read or written. A change that leaves the fingerprint
 * as it was (bit rot under the file system) is found only with `deep` (granpipe verify).
 */
enum gp_status gp_store_object_check(struct gp_store *s, const char *hex, uint64_t size, int deep,
                                     struct gp_store_err *err);

/* As gp_store_object_check(a->sha256, a->size, deep), starting from the fingerprint loaded with
 * the record (a->fp), so that a whole plan's checks need no query while the fingerprints hold. */
enum gp_status gp_store_artifact_check(struct gp_store *s, const struct gp_store_artifact *a,
                                       int deep, struct gp_store_err *err);

/* ---------------------------------------------------------------------------------------------
 * Verification (store_verify.c)
 * ------------------------------------------------------------------------------------------- */

enum gp_store_problem_kind {
    GP_STORE_PROBLEM_INTEGRITY = 1, /* PRAGMA integrity_check reported a row */
    GP_STORE_PROBLEM_MISSING,       /* a live artifact's object does not exist */
    GP_STORE_PROBLEM_SIZE,          /* ... has the wrong size */
    GP_STORE_PROBLEM_HASH,          /* ... does not hash to its name */
    GP_STORE_PROBLEM_UNREADABLE,    /* ... cannot be read */
    GP_STORE_PROBLEM_ORPHAN,        /* an object no artifact refers to (harmless; not counted) */
    GP_STORE_PROBLEM_DUPLICATE,     /* a key that succeeded twice in one run: one key is one
                                       task, so one of the results was computed twice */
};
struct gp_store_problem {
    enum gp_store_problem_kind kind;
    const char *task_key; /* a task that uses the object (NULL for INTEGRITY, ORPHAN) */
    const char *sha256;   /* NULL for INTEGRITY */
    const char *message;  /* one line for the user */
    int repaired;         /* REPAIR: the object was removed and its tasks marked to run again */
};
typedef void (*gp_store_problem_fn)(void *ctx, const struct gp_store_problem *p);

/* sizes; re-hash only objects whose fingerprint differs or is missing */
#define GP_STORE_VERIFY_QUICK 0x1u
/* WRITE handles: remove each MISSING, SIZE or HASH object and append an artifact_collected event
 * (reason "damaged") for it, so the tasks that made it are no longer cache hits and run again
 * when a pipeline needs them; fingerprints of objects that hash right are refreshed */
#define GP_STORE_VERIFY_REPAIR 0x2u

/* Check the database (PRAGMA integrity_check) and every object of every reusable task (exists,
 * size, SHA-256 unless QUICK); report each problem through fn (may be NULL) and its count in
 * *n_problems (orphans are reported but not counted); with REPAIR, repaired problems are reported
 * with `repaired` set (still counted). Works with READ_ONLY handles (REPAIR: GP_EINVAL). Returns
 * GP_OK even when problems are found; an error only if the check itself could not run. */
enum gp_status gp_store_verify(struct gp_store *s, unsigned flags, gp_store_problem_fn fn,
                               void *ctx, size_t *n_problems, struct gp_store_err *err);

/* ---------------------------------------------------------------------------------------------
 * Garbage collection (store_gc.c)
 * ------------------------------------------------------------------------------------------- */

struct gp_store_gc_opts {
    const char *const *keep_keys; /* tasks to keep, n_keep_keys of them (may be NULL) */
    size_t n_keep_keys;
    int keep_recent_runs;   /* keep every task of the N most recent runs (0: none) */
    double keep_newer_than; /* keep tasks with an event at or after this unix time, and every task
                               of the runs started then or later, cache hits too (0: none) */
    int dry_run;            /* report only */
    int keep_succeeded;     /* keep every task recorded as succeeded (then gc removes only
                               objects no succeeded task refers to: orphans) */
};
struct gp_store_gc_report {
    size_t n_objects; /* objects removed (or that would be) */
    uint64_t bytes;   /* their total size */
    size_t n_tasks;   /* tasks that stop being cache hits */
};
/* One object removed (or that would be). The strings are valid during the callback only. */
struct gp_store_gc_victim {
    const char *sha256;
    uint64_t size;
    const char *label; /* of the newest task that records the object; NULL for an orphan */
    const char *stage; /* its stage (NULL for an orphan) */
    const char *port;  /* its output port (NULL for an orphan) */
    size_t n_tasks;    /* tasks that record the object (a deduped object can have several) */
};
/* Called for each object removed (or that would be, in a dry run), in sha256 order. */
typedef void (*gp_store_gc_fn)(void *ctx, const struct gp_store_gc_victim *v);

/*
 * Remove every object that no kept task refers to (kept: keep_keys, tasks of the kept runs,
 * recent tasks, every succeeded task with keep_succeeded; only reusable tasks' objects count as
 * referenced), including orphan files that no artifact refers to at all. One artifact_collected
 * event per object is committed first (the artifacts projection marks them collected, so their
 * tasks are no longer cache hits), then the files are unlinked: a crash in between leaves orphans
 * that the next gc removes. The same options on the same WRITE handle give the same victims (a
 * dry run first, then the removal, is how the CLI asks before removing). WRITE only.
 */
enum gp_status gp_store_gc(struct gp_store *s, const struct gp_store_gc_opts *opts,
                           gp_store_gc_fn fn, void *ctx, struct gp_store_gc_report *report,
                           struct gp_store_err *err);

/* ---------------------------------------------------------------------------------------------
 * Copying results between stores (store_archive.c; used by `granpipe archive import`)
 * ------------------------------------------------------------------------------------------- */

/*
 * Is an event with exactly this time, run_id (NULL matches NULL), kind, task_key (NULL matches
 * NULL) and payload text already in the log? *exists gets 1 or 0. This is how an import
 * recognizes the events it (or an earlier import of the same archive) has already appended.
 * One indexed query (events by task_key, or by kind). Works with any handle. Errors: GP_ESTORE.
 */
enum gp_status gp_store_event_exists(struct gp_store *s, double time, const char *run_id,
                                     const char *kind, const char *task_key,
                                     const char *payload_json, int *exists,
                                     struct gp_store_err *err);

/* Reads up to cap bytes into buf: returns the count, 0 at the end, -1 on error. */
typedef long (*gp_store_read_fn)(void *ctx, void *buf, size_t cap);

/*
 * Add the object `hex` of `size` bytes from untrusted bytes read through fn: they are written
 * to tmp/ (never through a link), fsynced, and re-read and hashed; only if they are exactly
 * `size` bytes that hash to `hex` is the file hard-linked (linkat, which never replaces a file)
 * to objects/xx/<hex> with mode 0444 and its fingerprint recorded. An object already there is
 * never overwritten: if it holds that content *added is 0 (nothing to do); if not, GP_EFORMAT
 * ("... already exists with other content ... never overwritten") and the store is unchanged.
 * The temporary file is always removed. WRITE handles only (GP_EINVAL). Errors: GP_EINVAL (hex
 * not 64 lower-case hex digits), GP_EFORMAT (the bytes are not that object: short, long or
 * another hash; or the clash above), GP_EIO (file system or fn failed), GP_ESTORE.
 */
enum gp_status gp_store_object_import(struct gp_store *s, const char *hex, uint64_t size,
                                      gp_store_read_fn fn, void *ctx, int *added,
                                      struct gp_store_err *err);

/* ---------------------------------------------------------------------------------------------
 * Read-only queries (store_query.c)
 * ------------------------------------------------------------------------------------------- */

enum gp_store_format {
    GP_STORE_FORMAT_TABLE = 0, /* aligned columns for humans, numbers right-aligned */
    GP_STORE_FORMAT_CSV,       /* RFC 4180 quoting, header line, LF line ends */
    GP_STORE_FORMAT_JSON,      /* an array of objects, one per row, typed values */
};

/* Parse "table", "csv" or "json". GP_EINVAL otherwise. */
enum gp_status gp_store_format_parse(const char *name, enum gp_store_format *out);

enum gp_store_value_type {
    GP_STORE_NULL = 0,
    GP_STORE_INT,
    GP_STORE_REAL,
    GP_STORE_TEXT,
    GP_STORE_BLOB,
};
/* One result row. All arrays have n entries and are valid only during the callback. text[i] is
 * the value as text (NULL for NULL; reals in the shortest form that reads back exactly). */
struct gp_store_row {
    int n;
    const char *const *names;
    const char *const *text;
    const enum gp_store_value_type *type;
    const int64_t *ival; /* INT values (else 0) */
    const double *rval;  /* REAL and INT values (else 0) */
};
/* Return 0 to continue, nonzero to stop (gp_store_query_rows then returns GP_ECANCELED). */
typedef int (*gp_store_row_fn)(void *ctx, const struct gp_store_row *row);

/*
 * Run the SQL statements in `sql` (separated by ';') with a read-only authorizer: only SELECT,
 * reads, harmless functions and read pragmas (table_info, user_version, ...) are allowed. Any
 * write, CREATE/DROP/ALTER, ATTACH/DETACH, transaction control, VACUUM, ANALYZE, REINDEX, writing
 * pragmas and load_extension/readfile/writefile are refused before anything runs, with GP_ESTORE
 * and a message like "query: the store is read-only: INSERT is not allowed (use SELECT over the
 * views tasks, params, ...)". Each statement's columns and rows go to fn; `begin` (may be NULL)
 * is called before the rows of each statement with a row whose names are set and n is the column
 * count (text/type unset). Works with READ_ONLY and WRITE handles (in WRITE handles the
 * authorizer is installed for the call only). Do not call store functions from the callbacks.
 */
enum gp_status gp_store_query_rows(struct gp_store *s, const char *sql, gp_store_row_fn begin,
                                   gp_store_row_fn fn, void *ctx, struct gp_store_err *err);

/* Open dir READ_ONLY, run sql as gp_store_query_rows() and print the rows to out in `format`.
 * GP_ENOTFOUND with "query: no store at DIR ..." if there is none. */
enum gp_status gp_store_query(const char *dir, const char *sql, enum gp_store_format format,
                              FILE *out, struct gp_store_err *err);

/* Limits of a user query (gp_store_query_limited). */
struct gp_store_query_limits {
    double timeout_s;       /* stop the query after this long (<= 0: no limit) */
    int64_t temp_max_bytes; /* memory SQLite may add for temporary tables, sorts and caches while
                             * the query runs (<= 0: no limit); temporary storage is kept in
                             * memory either way, never spilled to files in the temp directory */
    int exceeded;           /* out: GP_STORE_LIMIT_TIME or GP_STORE_LIMIT_TEMP when one stopped
                             * the query, else 0 */
};
#define GP_STORE_LIMIT_TIME 1
#define GP_STORE_LIMIT_TEMP 2

/*
 * gp_store_query() with limits (lim may be NULL: none). Temporary storage is in memory
 * (PRAGMA temp_store = MEMORY) and, with temp_max_bytes, capped by sqlite3_hard_heap_limit64()
 * at the memory in use when the query starts plus temp_max_bytes; the limit is process-wide and
 * restored on return, so do not run other SQLite work in other threads meanwhile (meant for
 * one-shot processes like `granpipe query`). A query that runs out of time fails with
 * GP_ECANCELED and "query stopped after 30 s"; one that needs more memory with GP_ENOMEM and
 * "query needs more than 256 MB of temporary space"; lim->exceeded says which. Rows printed
 * before the limit was hit stay printed.
 */
enum gp_status gp_store_query_limited(const char *dir, const char *sql, enum gp_store_format format,
                                      FILE *out, struct gp_store_query_limits *lim,
                                      struct gp_store_err *err);

/* As gp_store_query() on an open handle. */
enum gp_status gp_store_query_print(struct gp_store *s, const char *sql,
                                    enum gp_store_format format, FILE *out,
                                    struct gp_store_err *err);

#ifdef __cplusplus
}
#endif

#endif /* GP_STORE_H */
