/*
 * gp_dem_order.c: the ordering bench driver (bench/size-spread runs it). Deposits the R_d = 1 bed
 * of tests/order_bed.h once per size spread given and prints one CSV row per bed: the spread,
 * the bed, its diameters and the order measures (q6, n12, phi, layering; order_bed.h defines
 * them). One thread.
 *
 * Usage: gp_dem_order [--lx L] [--gap G] [--height H] [--seed S] [--fill T] [--settle T] f...
 * (L, G, H in diameters; defaults 24, 4, 12; seed 1; fill 1.2 s; settle 0.4 s).
 */
#include "order_bed.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The number in `s`, or exit 2 naming the option: a bench row from a typo is worse than none. */
static double num(const char *opt, const char *s)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end) {
        fprintf(stderr, "gp_dem_order: %s needs a number, not '%s'\n", opt, s);
        exit(2);
    }
    return v;
}

int main(int argc, char **argv)
{
    struct order_bed_cfg c = {0.003, 0, 24, 4, 12, 0.4, 1.2, 1};
    int header = 0;
    for (int a = 1; a < argc; a++) {
        const char *o = argv[a];
        if (a + 1 < argc && !strcmp(o, "--lx"))
            c.lx = num(o, argv[++a]);
        else if (a + 1 < argc && !strcmp(o, "--gap"))
            c.gap = num(o, argv[++a]);
        else if (a + 1 < argc && !strcmp(o, "--height"))
            c.height = num(o, argv[++a]);
        else if (a + 1 < argc && !strcmp(o, "--seed")) {
            char *end;
            const char *v = argv[++a];
            c.seed = strtoull(v, &end, 10);
            if (end == v || *end)
                return fprintf(stderr, "gp_dem_order: --seed needs an integer\n"), 2;
        } else if (a + 1 < argc && !strcmp(o, "--fill"))
            c.fill_time = num(o, argv[++a]);
        else if (a + 1 < argc && !strcmp(o, "--settle"))
            c.t_settle = num(o, argv[++a]);
        else {
            if (!header++)
                printf("f,lx_d,gap_d,height_d,seed,n,n_interior,mean_d_rel,min_d_rel,max_d_rel,"
                       "q6,n12,phi,layering,n_wall,q6_wall,kinetic_J,cpu_s\n");
            c.f = num("a size spread", o);
            const clock_t t0 = clock();
            struct gp_dem *sim = order_bed_run(&c);
            if (!sim) {
                fprintf(stderr, "gp_dem_order: the bed with f = %g failed\n", c.f);
                return 1;
            }
            struct order_result r;
            order_measure(sim, &c, &r);
            gp_dem_destroy(sim);
            printf(
                "%g,%g,%g,%g,%llu,%zu,%zu,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%.4f,%zu,%.4f,%.3g,%.1f\n",
                c.f, c.lx, c.gap, c.height, (unsigned long long)c.seed, r.n, r.n_interior,
                r.mean_d / c.d, r.min_d / c.d, r.max_d / c.d, r.q6, r.n12, r.phi, r.layering,
                r.n_wall, r.q6_wall, r.kinetic, (double)(clock() - t0) / CLOCKS_PER_SEC);
            fflush(stdout);
        }
    }
    if (!header) {
        fprintf(stderr, "usage: gp_dem_order [--lx L] [--gap G] [--height H] [--seed S] "
                        "[--fill T] [--settle T] f...\n");
        return 2;
    }
    return 0;
}
