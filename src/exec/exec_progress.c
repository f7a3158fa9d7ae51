/* exec_progress.c: the live progress bar, ETA and plain event lines of `granpipe run`. */
#include "exec_progress.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define GP_PROGRESS_MAX_STAGES   64
#define GP_PROGRESS_SHOW_RUNNING 8
#define GP_PROGRESS_PLAIN_EACH   200 /* plain mode: a line per task up to this many tasks */

struct stage_stats {
    char name[64];
    double prior_s;    /* estimate from history, < 0 if none */
    double fallback_s; /* a weaker one (history of the same stage elsewhere), < 0 if none */
    double sum_s;      /* wall time of tasks finished in this run */
    size_t n_done;
    size_t n_pending; /* not started yet */
};

struct slot {
    int running;
    char stage[64];
    char label[160];
    char note[96];
    double fraction;
    double started;
    double last_plain;
    /* the rate is measured from the first fraction the task reported: a task resumed from a
     * checkpoint starts at the fraction it had reached, not at 0 */
    double fraction0, at0;
    int reported;
};

struct gp_progress {
    FILE *out;
    int tty;
    size_t total, ran, cached, failed, skipped;
    struct slot *slots;
    size_t n_slots;
    struct stage_stats stages[GP_PROGRESS_MAX_STAGES];
    size_t n_stages;
    int drawn_lines;
    double last_draw;
    double t0;
};

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static struct stage_stats *stats_of(struct gp_progress *p, const char *stage)
{
    for (size_t i = 0; i < p->n_stages; i++)
        if (strcmp(p->stages[i].name, stage) == 0) return &p->stages[i];
    if (p->n_stages == GP_PROGRESS_MAX_STAGES) return &p->stages[GP_PROGRESS_MAX_STAGES - 1];
    struct stage_stats *s = &p->stages[p->n_stages++];
    snprintf(s->name, sizeof s->name, "%s", stage);
    s->prior_s = s->fallback_s = -1.0;
    return s;
}

static double estimate(const struct stage_stats *s)
{
    if (s->n_done) return s->sum_s / (double)s->n_done;
    return s->prior_s;
}

struct gp_progress *gp_progress_create(FILE *out, int tty, size_t total, size_t n_slots)
{
    struct gp_progress *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->slots = calloc(n_slots ? n_slots : 1, sizeof *p->slots);
    if (!p->slots) {
        free(p);
        return NULL;
    }
    p->out = out;
    p->tty = tty;
    p->total = total;
    p->n_slots = n_slots;
    p->t0 = p->last_draw = mono();
    return p;
}

void gp_progress_destroy(struct gp_progress *p)
{
    if (!p) return;
    free(p->slots);
    free(p);
}

void gp_progress_set_estimate(struct gp_progress *p, const char *stage, double seconds)
{
    stats_of(p, stage)->prior_s = seconds;
}

void gp_progress_set_fallback(struct gp_progress *p, const char *stage, double seconds)
{
    stats_of(p, stage)->fallback_s = seconds;
}

void gp_progress_add_pending(struct gp_progress *p, const char *stage)
{
    stats_of(p, stage)->n_pending++;
}

static void plain_line(struct gp_progress *p, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
static void plain_line(struct gp_progress *p, const char *fmt, ...)
{
    char stamp[32];
    time_t now = time(NULL);
    struct tm tm;
    localtime_r(&now, &tm);
    strftime(stamp, sizeof stamp, "%Y-%m-%d %H:%M:%S", &tm);
    fprintf(p->out, "%s ", stamp);
    va_list ap;
    va_start(ap, fmt);
    vfprintf(p->out, fmt, ap);
    va_end(ap);
    fputc('\n', p->out);
    fflush(p->out);
}

static void clear_block(struct gp_progress *p)
{
    if (!p->tty || !p->drawn_lines) return;
    fprintf(p->out, "\r\033[%dA\033[J", p->drawn_lines);
    p->drawn_lines = 0;
}

static void format_duration(double s, char *buf, size_t size)
{
    if (s < 0) {
        snprintf(buf, size, "?");
    } else if (s < 60) {
        snprintf(buf, size, "%.0fs", s);
    } else if (s < 3600) {
        snprintf(buf, size, "%dm%02ds", (int)(s / 60), (int)s % 60);
    } else {
        snprintf(buf, size, "%dh%02dm", (int)(s / 3600), ((int)s % 3600) / 60);
    }
}

/* Remaining work divided over the running slots (at least one). A running task's remainder is
 * extrapolated from its progress since its first report once that is measurable, else taken
 * from its group's estimate. A pending task takes its group's estimate: the mean of the group's
 * tasks finished in this run, else the prior from history, else the whole-task time its running
 * tasks project, else the fallback. Unknown when work is left that has none of these. */
static double eta_seconds(struct gp_progress *p)
{
    double now = mono(), work = 0.0, proj[GP_PROGRESS_MAX_STAGES] = {0};
    size_t running = 0, nproj[GP_PROGRESS_MAX_STAGES] = {0};
    for (size_t i = 0; i < p->n_slots; i++) {
        struct slot *s = &p->slots[i];
        if (!s->running) continue;
        running++;
        struct stage_stats *st = stats_of(p, s->stage);
        double e = estimate(st);
        if (e < 0) e = st->fallback_s;
        double gained = s->fraction - s->fraction0, elapsed = now - s->at0;
        if (gained > 0.005) {
            work += elapsed * (1.0 - s->fraction) / gained;
            proj[st - p->stages] += elapsed / gained;
            nproj[st - p->stages]++;
        } else if (e >= 0) {
            work += e * (1.0 - s->fraction0) > elapsed ? e * (1.0 - s->fraction0) - elapsed : 0.0;
        } else {
            return -1.0;
        }
    }
    for (size_t i = 0; i < p->n_stages; i++) {
        if (!p->stages[i].n_pending) continue;
        double e = estimate(&p->stages[i]);
        if (e < 0 && nproj[i]) e = proj[i] / (double)nproj[i];
        if (e < 0) e = p->stages[i].fallback_s;
        if (e < 0) return -1.0;
        work += e * (double)p->stages[i].n_pending;
    }
    return work / (double)(running ? running : 1);
}

static void draw(struct gp_progress *p)
{
    clear_block(p);
    size_t done = p->ran + p->cached + p->failed + p->skipped, running = 0;
    for (size_t i = 0; i < p->n_slots; i++) running += p->slots[i].running != 0;
    double frac = p->total ? (double)done / (double)p->total : 1.0;
    char eta[32];
    format_duration(eta_seconds(p), eta, sizeof eta);
    int width = 30, fill = (int)(frac * width + 0.5);
    fprintf(p->out, "[");
    for (int i = 0; i < width; i++) fputc(i < fill ? '#' : '-', p->out);
    fprintf(p->out, "] %zu/%zu  ran %zu  cached %zu  failed %zu", done, p->total, p->ran, p->cached,
            p->failed);
    if (p->skipped) fprintf(p->out, "  skipped %zu", p->skipped);
    fprintf(p->out, "  running %zu  ETA %s\n", running, eta);
    p->drawn_lines = 1;
    int shown = 0;
    for (size_t i = 0; i < p->n_slots && shown < GP_PROGRESS_SHOW_RUNNING; i++) {
        struct slot *s = &p->slots[i];
        if (!s->running) continue;
        char el[32];
        format_duration(mono() - s->started, el, sizeof el);
        if (s->fraction > 0)
            fprintf(p->out, "  %-44.44s %5.1f%%  %6s  %s\n", s->label, 100.0 * s->fraction, el,
                    s->note);
        else
            fprintf(p->out, "  %-44.44s    ...  %6s  %s\n", s->label, el, s->note);
        p->drawn_lines++;
        shown++;
    }
    fflush(p->out);
    p->last_draw = mono();
}

void gp_progress_started(struct gp_progress *p, size_t slot, const char *stage, const char *label)
{
    if (slot >= p->n_slots) return;
    struct slot *s = &p->slots[slot];
    s->running = 1;
    snprintf(s->stage, sizeof s->stage, "%s", stage);
    snprintf(s->label, sizeof s->label, "%s", label);
    s->note[0] = '\0';
    s->fraction = s->fraction0 = 0.0;
    s->reported = 0;
    s->started = s->last_plain = s->at0 = mono();
    struct stage_stats *st = stats_of(p, stage);
    if (st->n_pending) st->n_pending--;
    if (!p->tty && p->total <= GP_PROGRESS_PLAIN_EACH) plain_line(p, "start   %s", label);
}

void gp_progress_fraction(struct gp_progress *p, size_t slot, double fraction, const char *note)
{
    if (slot >= p->n_slots) return;
    struct slot *s = &p->slots[slot];
    if (!s->reported && fraction > 0.01) { /* resumed: measure the rate from here */
        s->fraction0 = fraction;
        s->at0 = mono();
    }
    s->reported = 1;
    s->fraction = fraction;
    snprintf(s->note, sizeof s->note, "%s", note ? note : "");
    if (!p->tty && mono() - s->last_plain >= 30.0) {
        s->last_plain = mono();
        plain_line(p, "running %s %.1f%% %s", s->label, 100.0 * fraction, s->note);
    }
}

void gp_progress_finished(struct gp_progress *p, size_t slot, const char *stage, const char *label,
                          enum gp_progress_outcome outcome, double wall_s, const char *message)
{
    struct stage_stats *st = stats_of(p, stage);
    if (slot < p->n_slots) p->slots[slot].running = 0;
    char el[32];
    format_duration(wall_s, el, sizeof el);
    switch (outcome) {
    case GP_PROGRESS_RAN:
        p->ran++;
        st->sum_s += wall_s;
        st->n_done++;
        if (!p->tty && (p->total <= GP_PROGRESS_PLAIN_EACH || wall_s >= 1.0))
            plain_line(p, "done    %s (%s)", label, el);
        return;
    case GP_PROGRESS_CACHED:
        p->cached++;
        return;
    case GP_PROGRESS_FAILED:
        p->failed++;
        clear_block(p);
        if (p->tty)
            fprintf(p->out, "FAILED  %s (%s): %s\n", label, el, message ? message : "");
        else
            plain_line(p, "FAILED  %s (%s): %s", label, el, message ? message : "");
        return;
    case GP_PROGRESS_SKIPPED:
        p->skipped++;
        if (st->n_pending) st->n_pending--;
        clear_block(p);
        if (p->tty)
            fprintf(p->out, "skipped %s: %s\n", label, message ? message : "");
        else
            plain_line(p, "skipped %s: %s", label, message ? message : "");
        return;
    }
}

void gp_progress_cached(struct gp_progress *p, size_t n)
{
    p->cached += n;
    if (n && !p->tty)
        plain_line(p, "cached  %zu task%s reused from the store", n, n == 1 ? "" : "s");
}

void gp_progress_note(struct gp_progress *p, const char *fmt, ...)
{
    clear_block(p);
    va_list ap;
    va_start(ap, fmt);
    vfprintf(p->out, fmt, ap);
    va_end(ap);
    fputc('\n', p->out);
    fflush(p->out);
}

void gp_progress_tick(struct gp_progress *p)
{
    double now = mono();
    if (p->tty) {
        if (now - p->last_draw >= 0.1) draw(p);
        return;
    }
    if (now - p->last_draw < 10.0) return;
    p->last_draw = now;
    size_t done = p->ran + p->cached + p->failed + p->skipped, running = 0;
    for (size_t i = 0; i < p->n_slots; i++) running += p->slots[i].running != 0;
    char eta[32];
    format_duration(eta_seconds(p), eta, sizeof eta);
    plain_line(p, "progress %zu/%zu (ran %zu, cached %zu, failed %zu), %zu running, ETA %s", done,
               p->total, p->ran, p->cached, p->failed, running, eta);
}

void gp_progress_set_counts(struct gp_progress *p, size_t ran, size_t cached, size_t failed,
                            size_t skipped)
{
    p->ran = ran, p->cached = cached, p->failed = failed, p->skipped = skipped;
}

void gp_progress_finish(struct gp_progress *p, double wall_s)
{
    clear_block(p);
    char el[32];
    format_duration(wall_s, el, sizeof el);
    fprintf(p->out, "%zu tasks: %zu ran, %zu cached, %zu failed, %zu skipped in %s\n", p->total,
            p->ran, p->cached, p->failed, p->skipped, el);
    fflush(p->out);
}
