/*
 * cmd_path.c: `granpipe path TASK [PORT]`: the absolute path of a task's artifact in the store,
 * for scripts (h5py, pandas) that read it in place. The task resolves as in `show`.
 */
#include "cli.h"

#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>

struct path_ports {
    char ports[1024], path[PATH_MAX], want_path[PATH_MAX];
    const char *want;
    int n, found;
};

static int port_row(void *ctx, const struct gp_store_row *row)
{
    struct path_ports *p = ctx;
    if (row->n < 2 || !row->text[0] || !row->text[1]) return 0;
    size_t l = strlen(p->ports);
    snprintf(p->ports + l, sizeof p->ports - l, "%s%s", l ? ", " : "", row->text[0]);
    snprintf(p->path, sizeof p->path, "%s", row->text[1]);
    if (p->want && strcmp(p->want, row->text[0]) == 0) {
        snprintf(p->want_path, sizeof p->want_path, "%s", row->text[1]);
        p->found = 1;
    }
    p->n++;
    return 0;
}

static const char path_text[] =
    "TASK is a key, a key prefix (at least 4 hex digits) or a task label such as 'heap'.\n"
    "Prints the absolute path of the task's artifact on PORT in the store (PORT may be left\n"
    "out when the task has one artifact), e.g. h5py.File(\"$(granpipe path heap trajectory)\").\n"
    "The file belongs to the store: read it, do not change it; 'granpipe export --h5' makes a\n"
    "copy that outlives moving the store or 'granpipe gc'.\n";

int cmd_path(int argc, char **argv)
{
    static const struct option opts[] = {
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL;
    int c;
    optind = 0;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'S')
            dir = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, argv[0], path_text), 0;
        else
            return gp_cli_usage(stderr, argv[0], path_text), 2;
    }
    if (optind != argc - 1 && optind != argc - 2)
        return gp_cli_usage(stderr, argv[0], path_text), 2;
    const char *port = optind == argc - 2 ? argv[optind + 1] : NULL;
    struct gp_store *s = gp_cli_store(dir, GP_STORE_READ_ONLY);
    if (!s) return 2;
    int rc = 2;
    char key[65];
    if (gp_cli_resolve_task(s, argv[optind], key) != 0) goto done;
    char sql[256];
    snprintf(sql, sizeof sql, "SELECT port, path FROM artifacts WHERE key = '%s' ORDER BY port",
             key);
    struct path_ports p = {.want = port};
    struct gp_store_err err = {{0}};
    if (gp_store_query_rows(s, sql, NULL, port_row, &p, &err) != GP_OK) {
        gp_cli_fail("%s", err.msg);
        goto done;
    }
    const char *rel = NULL;
    if (p.n == 0)
        gp_cli_fail("task %.12s (%s) has no artifacts (see 'granpipe show %.12s')", key,
                    argv[optind], key);
    else if (port && !p.found)
        gp_cli_fail("task %.12s has no port '%s'; its ports: %s", key, port, p.ports);
    else if (!port && p.n > 1)
        gp_cli_fail("task %.12s has %d artifacts: give the port, one of %s", key, p.n, p.ports);
    else
        rel = port ? p.want_path : p.path;
    if (!rel || gp_cli_object_ok(s, rel) != 0) goto done;
    printf("%s/%s\n", gp_store_dir(s), rel);
    rc = 0;
done:
    gp_store_close(s);
    return rc;
}
