/*
 * bench_continuum_heap.c: time per steady heap solve on a 200 x 50 grid (issue 6 target: < 1 s
 * on one core). Fig-1-like geometry with a synthetic reversal A = 0.5, B = -1 (not fitted values).
 * Usage: gp_bench_continuum_heap [repeats]
 */
#include "continuum_core.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    int reps = 20;
    if (argc > 1) {
        char *end;
        long v = strtol(argv[1], &end, 10);
        if (end == argv[1] || *end || v < 1 || v > 1000000) {
            fprintf(stderr, "usage: gp_bench_continuum_heap [repeats 1..1000000], not '%s'\n",
                    argv[1]);
            return 64;
        }
        reps = (int)v;
    }
    struct gp_continuum_heap_params p;
    gp_continuum_heap_params_default(&p);
    p.A = 0.5;
    p.B = -1.0;
    p.c_feed = 0.3;
    p.nx = 200;
    p.nz = 50;
    struct gp_continuum_heap_result r;
    double best = 1e30, total = 0;
    for (int m = 0; m < reps; m++) {
        double t0 = now();
        int st = gp_continuum_heap_solve(&p, &r);
        double t1 = now();
        if (st) {
            fprintf(stderr, "heap solve failed: %s\n", gp_continuum_strerror(st));
            return 1;
        }
        if (m + 1 < reps) gp_continuum_heap_result_release(&r);
        total += t1 - t0;
        if (t1 - t0 < best) best = t1 - t0;
    }
    double mean = total / reps;
    printf("continuum-heap: grid 200x50, %d solves\n", reps);
    printf("time per solve: mean %.6f s, best %.6f s\n", mean, best);
    printf("ratio to 1 s target: %.4f (%s)\n", mean / 1.0, mean < 1.0 ? "PASS" : "FAIL");
    printf("sigma_hat %.6f, mass error %.2e, max newton iterations %d\n", r.sigma.sigma_hat,
           r.mass_error, r.newton_iters);
    gp_continuum_heap_result_release(&r);
    return mean < 1.0 ? 0 : 2;
}
