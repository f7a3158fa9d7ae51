/*
 * exec_coord.h: what every coordinator (local fork pool, Slurm) shares that does not depend on
 * how tasks are launched: run ids, the planned-event payload, log tails, moving a finished
 * attempt's outputs into the object store, and small file helpers.
 *
 * Everything here is called from the single coordinator thread; functions are reentrant unless
 * they say otherwise.
 */
#ifndef GP_EXEC_COORD_H
#define GP_EXEC_COORD_H

#include "gp_pipeline.h"
#include "gp_store.h"

#include <jansson.h>
#include <stddef.h>

/* Monotonic clock in seconds. */
double gp_coord_mono(void);

/* A new run id "20250101T120000Z-12345-abcd" into buf (at least 64 bytes). */
void gp_coord_run_id(char *buf, size_t size);

/* This machine's host name (or "localhost"), NUL-terminated. */
void gp_coord_host(char *buf, size_t size);

/* The command line as a JSON array (new reference). */
json_t *gp_coord_argv_json(int argc, char **argv);

/* The task_planned payload of t (new reference). */
json_t *gp_coord_planned_payload(const struct gp_plan *plan, const struct gp_plan_task *t);

/* The last `max_lines` lines of the file at path (at most 4 KiB); "" when it cannot be read.
 * Caller frees; NULL only when out of memory. */
char *gp_coord_log_tail(const char *path, size_t max_lines);

/* Remove a directory that holds only files (attempt and scratch directories). Errors ignored. */
void gp_coord_rm_tree_shallow(const char *dir);

/* "SIGSEGV", "SIGKILL", ... or "signal". Static string. */
const char *gp_coord_signal_name(int sig);

/* "dir/name.ext", malloc'd; NULL when out of memory. */
char *gp_coord_path_join(const char *dir, const char *name, const char *ext);

/*
 * Move every output of a finished attempt of a `desc` task from attempt_dir (files
 * "<port>.<format>") into the object store. On success returns 0, *arts is a malloc'd array of
 * *n_arts artifacts (caller frees) and *arts_json the task_succeeded "artifacts" array (new
 * reference). On failure returns -1 with a message in msg and the failure status name ("EFORMAT",
 * "EIO", "ENOMEM") in *status; nothing is allocated. Objects already put stay (dedup makes them
 * harmless).
 */
int gp_coord_collect_outputs(struct gp_store *store, const struct gp_stage_desc *desc,
                             const char *attempt_dir, struct gp_store_artifact **arts,
                             size_t *n_arts, json_t **arts_json, const char **status, char *msg,
                             size_t msg_size);

#endif /* GP_EXEC_COORD_H */
