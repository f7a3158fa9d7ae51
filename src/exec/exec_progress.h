/*
 * exec_progress.h: what a run shows while it works. On a terminal: a bar with tasks done,
 * cached and failed of the total, the running tasks with their own progress, and an ETA from
 * the running tasks' progress since they started or resumed and the mean wall time of each
 * pipeline node's tasks (from this run, else from the store's history). Not on
 * a terminal: plain timestamped lines, one per event, and a progress line for long tasks every
 * 30 s.
 *
 * Single-threaded: call from the coordinator loop only.
 */
#ifndef GP_EXEC_PROGRESS_H
#define GP_EXEC_PROGRESS_H

#include <stdio.h>

struct gp_progress;

enum gp_progress_outcome {
    GP_PROGRESS_RAN = 0,
    GP_PROGRESS_CACHED = 1,
    GP_PROGRESS_FAILED = 2,
    GP_PROGRESS_SKIPPED = 3,
};

/* A display on `out` for `total` tasks; tty selects the live bar. `n_slots` is the number of
 * task indices used below (0..n_slots-1). Returns NULL when out of memory. */
struct gp_progress *gp_progress_create(FILE *out, int tty, size_t total, size_t n_slots);
void gp_progress_destroy(struct gp_progress *p);

/* The `stage` arguments below name a group of tasks of like cost: the executors pass the
 * pipeline node. */
/* Prior estimate of one task's wall time for stage `stage` (seconds), e.g. from history. */
void gp_progress_set_estimate(struct gp_progress *p, const char *stage, double seconds);
/* A weaker prior, used only when `stage` has no estimate of its own nor running tasks that
 * project one (e.g. the history of the same stage library under another pipeline node). */
void gp_progress_set_fallback(struct gp_progress *p, const char *stage, double seconds);
/* Count a pending task of `stage` towards the ETA. */
void gp_progress_add_pending(struct gp_progress *p, const char *stage);

void gp_progress_started(struct gp_progress *p, size_t slot, const char *stage, const char *label);
void gp_progress_fraction(struct gp_progress *p, size_t slot, double fraction, const char *note);
void gp_progress_finished(struct gp_progress *p, size_t slot, const char *stage, const char *label,
                          enum gp_progress_outcome outcome, double wall_s, const char *message);
/* Count `n` cached tasks at once (a resume that reuses everything prints one line, not n). */
void gp_progress_cached(struct gp_progress *p, size_t n);

/* Print a message line above the live display (warnings, notes). */
void gp_progress_note(struct gp_progress *p, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

/* Redraw if due (at most 10 times a second on a tty; every 30 s of plain progress lines). */
void gp_progress_tick(struct gp_progress *p);
/* Replace the ran/cached/failed/skipped counts (with those recorded in the store) before the
 * summary line. */
void gp_progress_set_counts(struct gp_progress *p, size_t ran, size_t cached, size_t failed,
                            size_t skipped);
/* Final summary line; clears the live block. */
void gp_progress_finish(struct gp_progress *p, double wall_s);

#endif /* GP_EXEC_PROGRESS_H */
