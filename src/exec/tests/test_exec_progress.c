/* test_exec_progress.c: the run's ETA from the tasks' own progress, for fresh and for resumed
 * tasks (a task resumed from a checkpoint first reports the fraction it had already reached). */
#include "exec_progress.h"
#include "gp_test.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

static void pause_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* The ETA of the last drawn bar in seconds (h, m, s parts), -1 if "?" or none. */
static double last_eta(const char *buf)
{
    const char *at = NULL;
    for (const char *q = strstr(buf, "ETA "); q; q = strstr(q + 1, "ETA ")) at = q;
    if (!at || at[4] == '?') return -1;
    double total = 0, v = 0;
    for (const char *q = at + 4; *q && *q != '\n'; q++) {
        if (*q >= '0' && *q <= '9')
            v = 10 * v + (*q - '0');
        else if (*q == 'h')
            total += 3600 * v, v = 0;
        else if (*q == 'm')
            total += 60 * v, v = 0;
        else if (*q == 's')
            total += v, v = 0;
    }
    return total;
}

/* One task of group "s" (whose tasks take `estimate` s; < 0: no estimate), with `more` tasks of
 * the group pending, reports `f0`, then `f1` after `wait`. */
static double eta_pending(double estimate, int more, double f0, double f1, double wait)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&buf, &len);
    struct gp_progress *p = gp_progress_create(out, 1, 1, 1);
    if (estimate >= 0) gp_progress_set_estimate(p, "s", estimate);
    for (int k = 0; k <= more; k++) gp_progress_add_pending(p, "s");
    gp_progress_started(p, 0, "s", "task");
    gp_progress_fraction(p, 0, f0, "");
    pause_s(wait);
    gp_progress_fraction(p, 0, f1, "");
    gp_progress_tick(p);
    fflush(out);
    double eta = last_eta(buf);
    gp_progress_destroy(p);
    fclose(out);
    free(buf);
    return eta;
}

static double eta_after(double estimate, double f0, double f1, double wait)
{
    return eta_pending(estimate, 0, f0, f1, wait);
}

GP_TEST(fresh_task_extrapolates_its_rate)
{
    /* 10 % in 0.3 s: 2.7 s left (a few tenths more for the time the calls take) */
    double eta = eta_after(1000, 0.0, 0.1, 0.3);
    GP_ASSERT_MSG(eta >= 2 && eta <= 5, "ETA %g s", eta);
}

GP_TEST(resumed_task_counts_only_its_progress_since_resuming)
{
    /* resumed at 50 %, 1 % more in 0.3 s: ~15 s left, not the 0.3 s that 51 % in 0.3 s gives */
    double eta = eta_after(1000, 0.5, 0.51, 0.3);
    GP_ASSERT_MSG(eta >= 12 && eta <= 30, "ETA %g s", eta);
}

GP_TEST(resumed_task_without_measured_progress_uses_the_estimate)
{
    /* no progress since the resume at 50 %: half of the stage's 1000 s estimate */
    double eta = eta_after(1000, 0.5, 0.5, 0.15);
    GP_ASSERT_MSG(eta >= 490 && eta <= 500, "ETA %g s", eta);
}

GP_TEST(pending_tasks_without_history_take_the_running_tasks_projection)
{
    /* 10 % in 0.3 s projects 3 s a task: 2.7 s left of the running one, 2 x 3 s pending */
    double eta = eta_pending(-1, 2, 0.0, 0.1, 0.3);
    GP_ASSERT_MSG(eta >= 8 && eta <= 12, "ETA %g s", eta);
    /* before any measured progress there is nothing to go by */
    GP_ASSERT_MSG(eta_pending(-1, 2, 0.0, 0.001, 0.05) < 0, "an ETA without any estimate");
}

GP_TEST(the_fallback_comes_last)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&buf, &len);
    struct gp_progress *p = gp_progress_create(out, 1, 2, 1);
    gp_progress_set_fallback(p, "s", 100);
    gp_progress_add_pending(p, "s");
    gp_progress_add_pending(p, "s");
    gp_progress_started(p, 0, "s", "task");
    gp_progress_fraction(p, 0, 0.0, "");
    pause_s(0.15);
    gp_progress_tick(p);
    fflush(out);
    double eta = last_eta(buf); /* the running task's 100 s and the pending one's */
    GP_ASSERT_MSG(eta >= 195 && eta <= 200, "ETA %g s from the fallback", eta);
    gp_progress_set_estimate(p, "s", 10); /* an estimate of the group's own wins */
    pause_s(0.15);
    gp_progress_tick(p);
    fflush(out);
    eta = last_eta(buf);
    GP_ASSERT_MSG(eta >= 19 && eta <= 20, "ETA %g s from the estimate", eta);
    gp_progress_destroy(p);
    fclose(out);
    free(buf);
}

GP_TEST_MAIN(fresh_task_extrapolates_its_rate, resumed_task_counts_only_its_progress_since_resuming,
             resumed_task_without_measured_progress_uses_the_estimate,
             pending_tasks_without_history_take_the_running_tasks_projection,
             the_fallback_comes_last)
