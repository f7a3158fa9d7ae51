/*
 * cmd_init.c: `granpipe init [FILE] [--force]`: write a commented starter pipeline (a small
 * mixture sweep -> the quick bounded heap -> bin -> fitflux) for a user to edit. The text is a
 * constant; the test that `granpipe plan` accepts it is tests/cli/test_init.sh.
 */
#include "cli.h"

#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <string.h>
#include <unistd.h>

static const char starter[] =
    "# A starter granpipe pipeline, written by `granpipe init`. Edit it, then:\n"
    "#   granpipe plan FILE     what would run, what is cached, and why\n"
    "#   granpipe run FILE      run it (only what is not cached runs; run again to resume)\n"
    "#   granpipe results FILE  one row per sweep point with every metric\n"
    "# Every stage's parameters, with units, limits and presets: `granpipe describe STAGE`\n"
    "# (`granpipe stages` lists the stages). docs/pipelines.md describes every key.\n"
    "\n"
    "# name: identifies the pipeline in the store (`granpipe status`, reports).\n"
    "name: starter\n"
    "description: bounded-heap sweep over the feed concentration, binned and fitted\n"
    "\n"
    "# sweep: variables; every node that uses ${var} runs once per value, and nodes listed with\n"
    "# `over:` gather all of them. Several variables make a grid (every combination).\n"
    "sweep:\n"
    "  c_bar: [0.25, 0.5, 0.75]\n"
    "\n"
    "# stages: named nodes. `use:` the stage, `with:` its parameters, `needs:` its inputs as\n"
    "# NODE.PORT of an upstream node, `preset:` a named set of parameter values of the stage.\n"
    "stages:\n"
    "  # The species table of a bidisperse mixture: large particles of diameter d_l (m), size\n"
    "  # ratio R_d = d_l/d_s, density ratio R_rho = rho_l/rho_s, and the volume fraction c_l of\n"
    "  # large particles (here the swept feed concentration).\n"
    "  mix:\n"
    "    use: mixture\n"
    "    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 4, c_l: ${c_bar} }\n"
    "\n"
    "  # DEM of a quasi-2D bounded heap fed with that mixture. The `quick` preset is a small\n"
    "  # heap (8 cm wide, 8 s of feeding) that runs in about a minute on one core; `paper` is the\n"
    "  # full-size heap (hours). `resources: threads` is how many cores one task uses.\n"
    "  heap:\n"
    "    use: dem.heap\n"
    "    needs: { species: mix.species }\n"
    "    preset: quick\n"
    "    resources: { threads: 1 }\n"
    "\n"
    "  # Eulerian fields of the flowing layer and the segregation-flux samples: averaged from\n"
    "  # t_start (s) on, on cells dx small diameters long; cells closer than feed_margin and\n"
    "  # end_margin (m) to the feed zone and the endwall, or with fewer than min_count particle\n"
    "  # samples, are left out of the flux samples.\n"
    "  binned:\n"
    "    use: bin\n"
    "    needs: { trajectory: heap.trajectory, deposit: heap.deposit }\n"
    "    with: { t_start: 4, dx: 6, feed_margin: 0.01, end_margin: 0.01, min_count: 10 }\n"
    "\n"
    "  # The joint least-squares fit of the segregation flux model over every sweep point\n"
    "  # (over: [c_bar] gathers them): A, B, the equilibrium concentration c_eq = 1 + A/B and\n"
    "  # the segregation measure Phibar^2, with their standard errors.\n"
    "  fit:\n"
    "    use: fitflux\n"
    "    needs: { fields: binned.fields }\n"
    "    over: [c_bar]\n";

static const char init_text[] =
    "Writes a commented starter pipeline to FILE (default pipeline.yaml): a sweep over the\n"
    "feed concentration of a mixture, the quick bounded heap, bin and the flux fit. It is\n"
    "accepted by `granpipe plan` as written. An existing FILE is not overwritten without\n"
    "--force; '-' writes to standard output.\n\n"
    "options:\n"
    "  --force        overwrite FILE if it exists\n";

int cmd_init(int argc, char **argv)
{
    static const struct option opts[] = {
        {"force", no_argument, NULL, 'f'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    int force = 0, c;
    optind = 0;
    while ((c = getopt_long(argc, argv, "hf", opts, NULL)) != -1) {
        if (c == 'f')
            force = 1;
        else if (c == 'h')
            return gp_cli_usage(stdout, argv[0], init_text), 0;
        else
            return gp_cli_usage(stderr, argv[0], init_text), 2;
    }
    if (argc - optind > 1) return gp_cli_usage(stderr, argv[0], init_text), 2;
    const char *file = optind < argc ? argv[optind] : "pipeline.yaml";
    if (!strcmp(file, "-")) return fputs(starter, stdout) == EOF ? 2 : 0;
    int fd =
        open(file, O_WRONLY | O_CREAT | O_NOFOLLOW | O_CLOEXEC | (force ? O_TRUNC : O_EXCL), 0644);
    if (fd < 0 && errno == EEXIST)
        return gp_cli_fail("%s exists; not overwritten (--force replaces it)", file);
    if (fd < 0) return gp_cli_fail("cannot create %s: %s", file, strerror(errno));
    size_t n = sizeof starter - 1, off = 0;
    while (off < n) {
        ssize_t w = write(fd, starter + off, n - off);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) {
            close(fd);
            return gp_cli_fail("cannot write %s: %s", file, strerror(errno));
        }
        off += (size_t)w;
    }
    if (close(fd) != 0) return gp_cli_fail("cannot write %s: %s", file, strerror(errno));
    printf("%s: a starter pipeline (mixture sweep -> dem.heap quick -> bin -> fitflux)\n"
           "next: granpipe plan %s   then   granpipe run %s\n",
           file, file, file);
    return 0;
}
