/*
 * dem_loop.c: the run loop both DEM stages share. Advances the engine to a target step in
 * blocks of `every` steps; after each block it tracks periodic images, calls the stage's hook,
 * appends a trajectory frame to the scratch frame log when one is due, reports progress
 * (fraction and simulated time), honours stop requests (checkpoint, then GP_ECANCELED) and
 * writes a checkpoint every ckpt_wall seconds of wall time (checkpointing.c); at the end it logs
 * the engine's speed and, with several threads, where each thread's time went.
 */
#include "dem_stage_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static double dem_clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

double dem_wall_now(void)
{
    return dem_clock_s(CLOCK_MONOTONIC);
}

double dem_cpu_now(void)
{
    return dem_clock_s(CLOCK_PROCESS_CPUTIME_ID);
}

double dem_loop_cpu_used(const struct dem_loop *L)
{
    return L->st.cpu_used + (dem_cpu_now() - L->cpu_start);
}

static int any_periodic(const struct dem_loop *L)
{
    return L->periodic[0] || L->periodic[1] || L->periodic[2];
}

int dem_loop_images_grow(struct dem_loop *L, size_t n)
{
    if (n <= L->nimg) return 0;
    int32_t *im = realloc(L->img, 3 * n * sizeof *im);
    if (im) L->img = im;
    double *lw = realloc(L->last_wrapped, 3 * n * sizeof *lw);
    if (lw) L->last_wrapped = lw;
    if (!im || !lw) return -1;
    for (size_t i = 3 * L->nimg; i < 3 * n; i++) L->img[i] = 0, L->last_wrapped[i] = NAN;
    L->nimg = n;
    return 0;
}

static size_t loop_rows(const struct dem_loop *L)
{
    if (L->nrows_fixed) return L->nrows_fixed;
    return gp_dem_count(L->sim) + (L->archive ? L->archive->n : 0);
}

static int loop_gather(struct dem_loop *L)
{
    size_t n = loop_rows(L);
    if (any_periodic(L) && dem_loop_images_grow(L, n)) return -1;
    if (dem_rows_gather(&L->rows, L->sim, n, L->box_lo, L->box_len, L->periodic,
                        any_periodic(L) ? L->img : NULL, L->last_wrapped))
        return -1;
    const struct dem_archive *a = L->archive;
    for (size_t k = 0; a && k < a->n; k++) {
        uint32_t id = a->id[k];
        if (id >= n) continue;
        for (int c = 0; c < 3; c++) {
            L->rows.pos[3 * (size_t)id + c] = (float)a->pos[3 * k + c];
            L->rows.vel[3 * (size_t)id + c] = 0;
        }
        L->rows.frozen[id] = 1;
    }
    return 0;
}

int dem_loop_frame(struct dem_loop *L)
{
    if (L->sparse) {
        uint64_t step = gp_dem_step_count(L->sim);
        double t = (double)(step - L->step0) * gp_dem_params_get(L->sim)->dt;
        if (dem_framelog_append_sparse(L->log, t, (int64_t)(step - L->step0), loop_rows(L), L->sim,
                                       L->archive, &L->fixed, &L->rows))
            return L->api->error(L->task, GP_EIO, "cannot append to the frame log '%s'",
                                 L->log_path);
        L->st.nframes++;
        return GP_OK;
    }
    if (loop_gather(L))
        return L->api->error(L->task, GP_ENOMEM, "out of memory for a trajectory frame");
    uint64_t step = gp_dem_step_count(L->sim);
    double t = (double)(step - L->step0) * gp_dem_params_get(L->sim)->dt;
    if (dem_framelog_append(L->log, t, (int64_t)(step - L->step0), &L->rows))
        return L->api->error(L->task, GP_EIO, "cannot append to the frame log '%s'", L->log_path);
    L->st.nframes++;
    return GP_OK;
}

static int loop_checkpoint(struct dem_loop *L)
{
    char err[1400];
    if (fflush(L->log) != 0)
        return L->api->error(L->task, GP_EIO, "cannot flush the frame log '%s'", L->log_path);
    double now = dem_wall_now();
    L->st.step = gp_dem_step_count(L->sim);
    L->st.log_bytes = (uint64_t)ftell(L->log);
    L->st.nrows_img = any_periodic(L) ? L->nimg : 0;
    double used = L->st.wall_used, cpu_used = L->st.cpu_used, cpu = dem_cpu_now();
    L->st.wall_used = used + (now - L->wall_start);
    L->st.cpu_used = cpu_used + (cpu - L->cpu_start);
    if (dem_ckpt_save(L->scratch, &L->st, L->sim, L->img, L->last_wrapped, L->fs, L->archive, err,
                      sizeof err)) {
        L->st.wall_used = used;
        L->st.cpu_used = cpu_used;
        return L->api->error(L->task, GP_EIO, "%s", err);
    }
    L->wall_start = now;
    L->cpu_start = cpu;
    L->wall_last_ckpt = dem_wall_now();
    L->api->log(L->task, GP_LOG_INFO, "checkpoint %llu at step %llu", (unsigned long long)L->st.gen,
                (unsigned long long)L->st.step);
    return GP_OK;
}

static int loop_cb(struct gp_dem *sim, void *user)
{
    struct dem_loop *L = user;
    uint64_t step = gp_dem_step_count(sim);
    int rc = GP_OK;
    if (any_periodic(L) && loop_gather(L))
        rc = L->api->error(L->task, GP_ENOMEM, "out of memory for the image state");
    if (rc == GP_OK && L->hook) rc = L->hook(L, L->user);
    if (rc == GP_OK && step >= L->step0 && (step - L->step0) % L->frame_every == 0)
        rc = dem_loop_frame(L);
    if (rc != GP_OK) return L->status = rc, 1;
    double dt = gp_dem_params_get(sim)->dt;
    double frac = (1.0 - DEM_WRITE_SHARE) * (double)step / (double)L->nsteps_total;
    char note[96];
    snprintf(note, sizeof note, "t = %.3g s of %.3g s", (double)step * dt,
             (double)L->nsteps_total * dt);
    L->api->progress(L->task, frac, note);
    if (L->api->should_stop(L->task)) {
        rc = loop_checkpoint(L);
        L->status = rc == GP_OK
                        ? L->api->error(L->task, GP_ECANCELED,
                                        "stopped on request at step %llu (checkpoint written)",
                                        (unsigned long long)step)
                        : rc;
        return 1;
    }
    if (step < L->nsteps_total && dem_wall_now() - L->wall_last_ckpt >= L->ckpt_wall) {
        rc = loop_checkpoint(L);
        if (rc != GP_OK) return L->status = rc, 1;
    }
    return 0;
}

/* The engine's timers at one moment: seconds in steps, and per thread (gp_dem_thread_time). */
struct loop_timers {
    double wall;
    uint64_t shrinks; /* times the team stepped on one thread (gp_dem_stats team_shrinks) */
    int nthreads;
    struct gp_dem_thread_time th[64];
};

static void loop_timers_get(const struct dem_loop *L, struct loop_timers *tm)
{
    struct gp_dem_stats st;
    gp_dem_stats_get(L->sim, &st);
    tm->wall = st.wall_step;
    tm->shrinks = st.team_shrinks;
    tm->nthreads = 0;
    while (tm->nthreads < 64 &&
           gp_dem_thread_time_get(L->sim, tm->nthreads, &tm->th[tm->nthreads]) == GP_DEM_OK)
        tm->nthreads++;
}

/* The engine's speed over the `steps` steps since `t0` and, with several threads, where each
 * thread's time went: the work is split by estimated cost scaled by each thread's measured speed
 * at every list rebuild, so a thread that still waits long for the others ran on a core whose
 * speed changed faster than that (shared with other work, or a VM's busy host). */
static void loop_report_speed(struct dem_loop *L, uint64_t steps, const struct loop_timers *t0)
{
    struct loop_timers t1;
    loop_timers_get(L, &t1);
    const double wall = t1.wall - t0->wall;
    const int T = t1.nthreads;
    if (steps == 0 || wall <= 0) return;
    L->api->log(L->task, GP_LOG_INFO, "engine: %.3g particle-steps/s over %llu steps, %d thread%s",
                (double)gp_dem_count(L->sim) * (double)steps / wall, (unsigned long long)steps, T,
                T == 1 ? "" : "s");
    if (t1.shrinks > t0->shrinks)
        L->api->log(L->task, GP_LOG_INFO,
                    "engine: stepped on one thread for a while %llu times, its threads waiting "
                    "for each other beside other load (docs/dem-engine.md)",
                    (unsigned long long)(t1.shrinks - t0->shrinks));
    if (T < 2 || t0->nthreads != T) return;
    for (int t = 0; t < T; t++) {
        const double pair = t1.th[t].pair - t0->th[t].pair, wait = t1.th[t].wait - t0->th[t].wait,
                     integ = t1.th[t].integrate - t0->th[t].integrate, share = wait / wall;
        L->api->log(
            L->task, share > 0.1 ? GP_LOG_WARN : GP_LOG_INFO,
            "engine thread %d: pair forces %.1f s, waiting for the others %.1f s (%.0f %%), "
            "integrating %.1f s%s",
            t, pair, wait, 100 * share, integ,
            share > 0.1 ? ": its cores are unequal or shared; give the task cores of its own" : "");
    }
}

int dem_loop_run(struct dem_loop *L)
{
    if (L->sparse && any_periodic(L))
        return L->api->error(L->task, GP_EINTERNAL, "sparse frames need non-periodic axes");
    mkdir(L->scratch, 0777);
    snprintf(L->log_path, sizeof L->log_path, "%s/frames.log", L->scratch);
    L->log = fopen(L->log_path, L->st.gen ? "r+b" : "w+b");
    if (!L->log)
        return L->api->error(L->task, GP_EIO, "cannot open the frame log '%s'", L->log_path);
    if (L->st.gen) {
        if (ftruncate(fileno(L->log), (off_t)L->st.log_bytes) ||
            (L->sparse && dem_framelog_fixed_scan(L->log, L->st.nframes, &L->fixed)) ||
            fseek(L->log, (long)L->st.log_bytes, SEEK_SET))
            return L->api->error(L->task, GP_EIO, "cannot rewind the frame log '%s'", L->log_path);
    }
    L->wall_start = L->wall_last_ckpt = dem_wall_now();
    L->cpu_start = dem_cpu_now();
    uint64_t step = gp_dem_step_count(L->sim);
    if (step == L->step0 && L->st.nframes == 0) {
        if (L->hook) {
            int rc = L->hook(L, L->user);
            if (rc != GP_OK) return rc;
        }
        int rc = dem_loop_frame(L);
        if (rc != GP_OK) return rc;
    }
    L->status = GP_OK;
    if (step < L->nsteps_total) {
        struct loop_timers t0;
        loop_timers_get(L, &t0);
        int rc = gp_dem_run(L->sim, L->nsteps_total - step, loop_cb, L->every, L);
        if (L->status != GP_OK) return L->status;
        if (rc < 0)
            return L->api->error(L->task, GP_ENUMERIC, "engine failed at step %llu: %s",
                                 (unsigned long long)gp_dem_step_count(L->sim),
                                 gp_dem_errmsg(L->sim));
        loop_report_speed(L, gp_dem_step_count(L->sim) - step, &t0);
    }
    if (fflush(L->log) != 0)
        return L->api->error(L->task, GP_EIO, "cannot flush the frame log '%s'", L->log_path);
    L->st.wall_used += dem_wall_now() - L->wall_start;
    L->st.cpu_used += dem_cpu_now() - L->cpu_start;
    L->wall_start = dem_wall_now();
    L->cpu_start = dem_cpu_now();
    return GP_OK;
}

void dem_loop_release(struct dem_loop *L)
{
    if (L->log) fclose(L->log);
    L->log = NULL;
    free(L->img);
    free(L->last_wrapped);
    L->img = NULL;
    L->last_wrapped = NULL;
    dem_rows_free(&L->rows);
    free(L->fixed.flag);
    L->fixed.flag = NULL, L->fixed.cap = 0;
    if (L->sim) gp_dem_destroy(L->sim);
    L->sim = NULL;
}
