/*
 * cmd_worker.c: `granpipe worker TASK|SPEC`, what a Slurm job runs for one task (the Slurm
 * executor writes the spec; gp_exec_worker runs it). TASK is a task key or a unique prefix of
 * one (>= 8 hex digits): its spec is the highest attempt's STORE/slurm/<key>-<n>/spec.json. The
 * worker never opens the database.
 */
#include "cli.h"
#include "gp_exec.h"

#include <dirent.h>
#include <getopt.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char worker_options[] =
    "TASK is a task key (or a unique prefix of >= 8 hex digits) whose spec the Slurm executor\n"
    "wrote to STORE/slurm/<key>-<attempt>/spec.json (the highest attempt is run), or the path\n"
    "of a spec file. The worker writes the outcome and exit files next to the outputs; only\n"
    "the coordinator ('granpipe run --executor slurm') writes the store.\n";

/* The spec of the highest attempt of the task whose key starts with prefix; -1 if none/many. */
static int find_spec(const char *store, const char *prefix, char *out, size_t size)
{
    char dir[PATH_MAX];
    snprintf(dir, sizeof dir, "%s/slurm", store);
    DIR *d = opendir(dir);
    if (!d) {
        gp_cli_fail("no Slurm task specs in %s (run 'granpipe run --executor slurm' first)", dir);
        return -1;
    }
    size_t plen = strlen(prefix);
    char key[65] = "";
    long best = 0;
    int ambiguous = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        const char *dash = strrchr(e->d_name, '-');
        if (!dash || dash - e->d_name != 64 || strncmp(e->d_name, prefix, plen)) continue;
        char *end;
        long attempt = strtol(dash + 1, &end, 10);
        if (*end || attempt < 1) continue; /* not an attempt directory (KEY-N) */
        if (key[0] && strncmp(key, e->d_name, 64)) {
            ambiguous = 1;
            continue;
        }
        if (!key[0]) memcpy(key, e->d_name, 64), key[64] = '\0';
        if (attempt > best) best = attempt;
    }
    closedir(d);
    if (ambiguous) return gp_cli_fail("task prefix '%s' is ambiguous", prefix), -1;
    if (!key[0]) return gp_cli_fail("no task spec for '%s' under %s", prefix, dir), -1;
    int len = snprintf(out, size, "%s/%s-%ld/spec.json", dir, key, best);
    return len > 0 && (size_t)len < size ? 0 : -1;
}

int cmd_worker(int argc, char **argv)
{
    static const struct option opts[] = {
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *store = NULL;
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'S') {
            store = optarg;
        } else if (c == 'h') {
            gp_cli_usage(stdout, argv[0], worker_options);
            return 0;
        } else {
            gp_cli_usage(stderr, argv[0], worker_options);
            return 2;
        }
    }
    if (optind != argc - 1) {
        gp_cli_usage(stderr, argv[0], worker_options);
        return 2;
    }
    const char *arg = argv[optind];
    char spec[PATH_MAX];
    size_t hex = strspn(arg, "0123456789abcdef");
    if (!strchr(arg, '/') && hex == strlen(arg) && hex >= 8 && hex <= 64) {
        if (find_spec(store ? store : gp_store_default_dir(), arg, spec, sizeof spec) != 0)
            return 2;
    } else {
        snprintf(spec, sizeof spec, "%s", arg);
    }
    struct gp_plugins *reg = gp_cli_registry();
    if (!reg) return gp_cli_fail("out of memory");
    int rc = gp_exec_worker(spec, reg, stderr);
    gp_plugins_close(reg);
    return rc;
}
