/*
 * gp_dem_bench.c: benchmark driver for bench/dem-vs-liggghts. Runs the LIGGGHTS tumbler protocol
 * of ../shared/bench/liggghts (in.fill, in.spin, in.measure) with the gp_dem engine:
 *
 *   gp_dem_bench fill --R 0.075 --nl 2630 --ns 10000 --out packing.txt
 *       fill + settle like in.fill (4 batches 7000 steps apart, 36000 steps, static wall)
 *   gp_dem_bench run --packing FILE --R 0.0375 [--replicate K] [--spinup 24000] [--steps 20000]
 *       [--thevery 2000] [--threads 1,2] [--spin-threads 1] [--rpm 10] [--verlet] [--skin 0.001]
 *       spin-up at 10 rpm, checkpoint, then one timed run per thread count from the checkpoint;
 *       prints one result line per timed run on stdout, progress on stderr.
 *       --checkpoint FILE keeps the spin-up checkpoint; --spin-only stops after writing it;
 *       --from FILE skips loading and spin-up and times runs from that checkpoint.
 *   gp_dem_bench stalls [--seconds 5]
 *       spins on the clock and reports the time the CPU was taken away (cmd_stalls).
 *
 * The drum: analytic cylinder of radius R about z through x=y=0, mu 0.4, box +-(R+0.002) in x,y,
 * periodic z of length 0.015*K (K copies of the packing along z), gravity -y, dt 2.5e-5, skin
 * (--skin, default 1 mm as in the decks), t_c 5e-4, e 0.2, mu 0.4, k_t = 2/7 k_n, no tangential
 * dashpot; the engine's default symplectic Euler (the paper's scheme), or velocity Verlet as
 * LIGGGHTS' nve/sphere with --verlet.
 */
#include "gp_dem.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#define LEN 0.015

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double cpu_now(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

static const char *arg(int argc, char **argv, const char *name, const char *def)
{
    for (int k = 2; k + 1 < argc; k++)
        if (strcmp(argv[k], name) == 0) return argv[k + 1];
    return def;
}

/* The number given as option `name` (or def); a value that is not a number stops the bench. */
static double num_arg(int argc, char **argv, const char *name, const char *def)
{
    const char *v = arg(argc, argv, name, def);
    char *end;
    double x = strtod(v, &end);
    if (end == v || *end) {
        fprintf(stderr, "gp_dem_bench: %s wants a number, not '%s'\n", name, v);
        exit(2);
    }
    return x;
}

static int flag(int argc, char **argv, const char *name)
{
    for (int k = 2; k < argc; k++)
        if (strcmp(argv[k], name) == 0) return 1;
    return 0;
}

static double g_skin = 0.001;

static struct gp_dem *make_drum(double R, int K, int euler, int threads)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.gravity[0] = 0;
    p.gravity[1] = -9.81;
    p.gravity[2] = 0;
    p.skin = g_skin;
    p.integrator = euler ? GP_DEM_SYMPLECTIC_EULER : GP_DEM_VELOCITY_VERLET;
    p.nthreads = threads;
    for (int k = 0; k < 2; k++) {
        p.box_lo[k] = -(R + 0.002);
        p.box_hi[k] = R + 0.002;
    }
    p.box_lo[2] = 0;
    p.box_hi[2] = LEN * K;
    p.periodic[2] = 1;
    int rc;
    struct gp_dem *sim = gp_dem_create(&p, &rc);
    if (!sim) {
        fprintf(stderr, "gp_dem_create: %s\n", gp_dem_strerror(rc));
        exit(1);
    }
    gp_dem_species_add(sim, 0.003, 4000); /* type 1 */
    gp_dem_species_add(sim, 0.002, 1000); /* type 2 */
    double c[2] = {0, 0};
    gp_dem_cylinder_add(sim, 2, c, R, 0.4, 0.0);
    return sim;
}

static double bed_angle(const struct gp_dem *sim)
{
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    return atan2(st.com[0], -st.com[1]) * 180.0 / M_PI;
}

struct sample {
    double z_sum, th_sum;
    int n;
};

static int sample_cb(struct gp_dem *sim, void *user)
{
    struct sample *s = user;
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    s->z_sum += 2.0 * (double)st.pair_contacts / (double)gp_dem_count(sim);
    s->th_sum += atan2(st.com[0], -st.com[1]) * 180.0 / M_PI;
    s->n++;
    return 0;
}

static int cmd_fill(int argc, char **argv)
{
    double R = num_arg(argc, argv, "--R", "0.075");
    long nl = atol(arg(argc, argv, "--nl", "2630")), ns = atol(arg(argc, argv, "--ns", "10000"));
    const char *out = arg(argc, argv, "--out", "packing.txt");
    int threads = (int)num_arg(argc, argv, "--threads", "2");
    struct gp_dem *sim = make_drum(R, 1, 1, threads);
    gp_dem_reserve(sim, (size_t)(nl + ns));
    /* insertion region of in.fill: cylinder R-1.7mm, y > 0.1 R, 1.6 mm < z < 13.4 mm */
    struct gp_dem_region reg = {
        GP_DEM_REGION_CYLINDER, {-R, 0.1 * R, 0.0016}, {R, R, 0.0134}, 2, {0, 0}, R - 0.0017};
    double v0[3] = {0, -0.3, 0};
    const int nbatch = 4;
    long per = (nl + ns) / nbatch;
    double t0 = now();
    for (int b = 0; b < nbatch; b++) {
        long want_l = nl / nbatch + (b < nl % nbatch), want_s = ns / nbatch + (b < ns % nbatch);
        struct gp_dem_mix mix = {2, {0, 1}, {(double)want_l, (double)want_s}, 1};
        size_t placed = 0;
        int rc = gp_dem_fill(sim, &reg, &mix, (size_t)(want_l + want_s), 0, v0, &placed);
        fprintf(stderr, "[gp_dem_bench] fill batch %d: placed %zu (%s)\n", b, placed,
                rc ? gp_dem_errmsg(sim) : "ok");
        gp_dem_run(sim, 7000, NULL, 0, NULL);
    }
    (void)per;
    gp_dem_run(sim, 36000 - 7000 * nbatch, NULL, 0, NULL);
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    fprintf(stderr, "[gp_dem_bench] fill done in %.1f s: N=%zu KE=%.3g J\n", now() - t0,
            gp_dem_count(sim), st.kinetic);
    FILE *fp = fopen(out, "w");
    if (!fp) return 1;
    fprintf(fp, "# gp_dem settled packing: drum R=%g m, periodic z length %g m\n", R, LEN);
    fprintf(fp, "# columns: type diameter[m] density[kg/m^3] x[m] y[m] z[m]\n");
    const double *x = gp_dem_positions(sim);
    const uint8_t *sp = gp_dem_species_ids(sim);
    for (size_t i = 0; i < gp_dem_count(sim); i++)
        fprintf(fp, "%d %.6g %.0f %.17g %.17g %.17g\n", sp[i] + 1,
                gp_dem_species_diameter(sim, sp[i]), gp_dem_species_density(sim, sp[i]), x[3 * i],
                x[3 * i + 1], x[3 * i + 2]);
    fclose(fp);
    gp_dem_destroy(sim);
    return 0;
}

/* " thread_pair_s=a,b,... thread_wait_s=... thread_integrate_s=...\n": the per-thread timers of
 * the timed steps (the handle was read from the checkpoint just before them). */
static void print_thread_times(const struct gp_dem *sim)
{
    struct gp_dem_thread_time tt[64];
    int T = 0;
    while (T < 64 && gp_dem_thread_time_get(sim, T, &tt[T]) == GP_DEM_OK) T++;
    printf(" thread_pair_s=");
    for (int t = 0; t < T; t++) printf("%s%.3f", t ? "," : "", tt[t].pair);
    printf(" thread_wait_s=");
    for (int t = 0; t < T; t++) printf("%s%.3f", t ? "," : "", tt[t].wait);
    printf(" thread_integrate_s=");
    for (int t = 0; t < T; t++) printf("%s%.3f", t ? "," : "", tt[t].integrate);
    printf("\n");
}

static int cmd_run(int argc, char **argv)
{
    const char *path = arg(argc, argv, "--packing", NULL);
    double R = num_arg(argc, argv, "--R", "0.0375");
    int K = (int)num_arg(argc, argv, "--replicate", "1");
    long spinup = atol(arg(argc, argv, "--spinup", "24000"));
    long steps = atol(arg(argc, argv, "--steps", "20000"));
    long thevery = atol(arg(argc, argv, "--thevery", "2000"));
    int spin_threads = (int)num_arg(argc, argv, "--spin-threads", "1");
    double rpm = num_arg(argc, argv, "--rpm", "10");
    const char *tlist = arg(argc, argv, "--threads", "1,2");
    const char *ck = arg(argc, argv, "--checkpoint", NULL);
    int euler = !flag(argc, argv, "--verlet");
    const char *from = arg(argc, argv, "--from", NULL);
    int spin_only = flag(argc, argv, "--spin-only");
    char ckpath[4096];
    if (ck)
        snprintf(ckpath, sizeof ckpath, "%s", ck);
    else
        snprintf(ckpath, sizeof ckpath, "/tmp/gp_dem_bench_%d.ck", (int)getpid());
    double spin_angle = 0;
    size_t N = 0;
    if (from) {
        int rc;
        struct gp_dem *s0 = gp_dem_checkpoint_read(from, 1, &rc);
        if (!s0) {
            fprintf(stderr, "cannot read checkpoint '%s': %s\n", from, gp_dem_strerror(rc));
            return 1;
        }
        spin_angle = bed_angle(s0);
        N = gp_dem_count(s0);
        gp_dem_destroy(s0);
        snprintf(ckpath, sizeof ckpath, "%s", from);
        ck = from;
    } else {
        if (!path) {
            fprintf(stderr, "run needs --packing FILE or --from CHECKPOINT\n");
            return 2;
        }
        FILE *fp = fopen(path, "r");
        if (!fp) {
            fprintf(stderr, "cannot open '%s'\n", path);
            return 1;
        }
        struct gp_dem *sim = make_drum(R, K, euler, spin_threads);
        char line[512];
        size_t nrows = 0;
        double(*rows)[4] = NULL;
        int *types = NULL;
        size_t cap = 0;
        while (fgets(line, sizeof line, fp)) {
            if (line[0] == '#') continue;
            int t;
            double d, rho, x, y, z;
            if (sscanf(line, "%d %lf %lf %lf %lf %lf", &t, &d, &rho, &x, &y, &z) != 6) continue;
            if (nrows == cap) {
                cap = cap ? 2 * cap : 4096;
                rows = realloc(rows, cap * sizeof *rows);
                types = realloc(types, cap * sizeof *types);
            }
            rows[nrows][0] = x, rows[nrows][1] = y, rows[nrows][2] = z;
            types[nrows++] = t;
        }
        fclose(fp);
        gp_dem_reserve(sim, nrows * (size_t)K);
        for (int k = 0; k < K; k++)
            for (size_t i = 0; i < nrows; i++) {
                double x[3] = {rows[i][0], rows[i][1], rows[i][2] + LEN * k};
                gp_dem_particle_add(sim, types[i] == 1 ? 0 : 1, x, NULL, NULL);
            }
        free(rows);
        free(types);
        N = gp_dem_count(sim);
        const double omega = rpm * 2 * M_PI / 60;
        fprintf(stderr,
                "[gp_dem_bench] N=%zu R=%g K=%d: spin-up %ld steps at %g rpm (%d threads)\n", N, R,
                K, spinup, rpm, spin_threads);
        gp_dem_rotation_set(sim, omega);
        double t0 = now();
        gp_dem_run(sim, (uint64_t)spinup, NULL, 0, NULL);
        spin_angle = bed_angle(sim);
        fprintf(stderr, "[gp_dem_bench] spin-up done in %.1f s, bed angle %.2f deg\n", now() - t0,
                spin_angle);
        if (gp_dem_checkpoint_write(sim, ckpath)) {
            fprintf(stderr, "checkpoint: %s\n", gp_dem_errmsg(sim));
            return 1;
        }
        gp_dem_destroy(sim);
    }
    if (spin_only) return 0;

    char tl[64];
    snprintf(tl, sizeof tl, "%s", tlist);
    for (char *tok = strtok(tl, ","); tok; tok = strtok(NULL, ",")) {
        int T = (int)strtol(tok, NULL, 10), rc;
        struct gp_dem *s2 = gp_dem_checkpoint_read(ckpath, T, &rc);
        if (!s2) {
            fprintf(stderr, "checkpoint read: %s\n", gp_dem_strerror(rc));
            return 1;
        }
        struct sample smp = {0, 0, 0};
        uint64_t rb0;
        struct gp_dem_stats st;
        gp_dem_stats_get(s2, &st);
        rb0 = st.rebuilds;
        double rbt0 = st.wall_rebuild;
        double ta = now(), ca = cpu_now();
        rc = gp_dem_run(s2, (uint64_t)steps, sample_cb, (uint64_t)thevery, &smp);
        double tb = now(), cb = cpu_now();
        if (rc) fprintf(stderr, "run: %s\n", gp_dem_errmsg(s2));
        gp_dem_stats_get(s2, &st);
        struct rusage ru;
        getrusage(RUSAGE_SELF, &ru);
        double pss = (double)N * (double)steps / (tb - ta);
        printf("gpdem particle_steps_per_s=%.1f particles=%zu steps=%ld threads=%d "
               "contacts_per_particle=%.4f bed_angle_deg=%.2f spinup_bed_angle_deg=%.2f "
               "end_bed_angle_deg=%.2f engine_bytes_per_particle=%.0f peak_rss_kb=%ld "
               "rss_bytes_per_particle=%.0f rebuilds=%llu loop_s=%.3f cpu_s=%.3f rebuild_s=%.3f "
               "list_entries_per_particle=%.2f",
               pss, N, steps, T, smp.n ? smp.z_sum / smp.n : 0.0, smp.n ? smp.th_sum / smp.n : 0.0,
               spin_angle, bed_angle(s2), (double)st.bytes / (double)N, ru.ru_maxrss,
               1024.0 * (double)ru.ru_maxrss / (double)N, (unsigned long long)(st.rebuilds - rb0),
               tb - ta, cb - ca, st.wall_rebuild - rbt0, (double)st.neighbour_pairs / (double)N);
        /* the result line goes on: where each thread's time went */
        print_thread_times(s2);
        fflush(stdout);
        gp_dem_destroy(s2);
    }
    if (!ck) unlink(ckpath);
    return 0;
}

/* gp_dem_bench stalls [--seconds 5]: spin on the clock for that long and report the gaps in it,
 * the time the CPU was taken from this process. Run on every CPU at once, it shows what the host
 * gives when all are busy (measured on the benchmark VM: one vCPU stopped for 100 ms at a time,
 * up to 15 times in 10 s, only while both were busy). */
static int cmd_stalls(int argc, char **argv)
{
    const double seconds = num_arg(argc, argv, "--seconds", "5");
    const double t0 = now();
    double last = t0, lost = 0, worst = 0;
    int over1ms = 0, over10ms = 0;
    for (double t = t0; t - t0 < seconds; t = now()) {
        const double gap = t - last;
        if (gap > 1e-3) {
            over1ms++;
            over10ms += gap > 1e-2;
            lost += gap;
            worst = gap > worst ? gap : worst;
        }
        last = t;
    }
    printf("stalls seconds=%.1f gaps_over_1ms=%d gaps_over_10ms=%d lost_s=%.3f longest_ms=%.0f\n",
           seconds, over1ms, over10ms, lost, 1e3 * worst);
    return 0;
}

int main(int argc, char **argv)
{
    g_skin = num_arg(argc, argv, "--skin", "0.001");
    if (argc >= 2 && strcmp(argv[1], "fill") == 0) return cmd_fill(argc, argv);
    if (argc >= 2 && strcmp(argv[1], "run") == 0) return cmd_run(argc, argv);
    if (argc >= 2 && strcmp(argv[1], "stalls") == 0) return cmd_stalls(argc, argv);
    fprintf(stderr, "usage: gp_dem_bench fill|run|stalls [options] (see the source header)\n");
    return 2;
}
