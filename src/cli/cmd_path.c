/*
 * cmd_path.c: `granpipe path TASK [PORT]`: the absolute path of a task's artifact in the store,
 * for scripts (h5py, pandas) that read it in place. The task resolves as in `show`.
 */
#include "cli.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The task's stored artifacts: (port, path) pairs in port order, and its stage. */
struct path_ports {
    char **pairs; /* 2 n strings: port, path, port, path, ... */
    char ports[1024], stage[128];
    int n, oom;
};

static int port_row(void *ctx, const struct gp_store_row *row)
{
    struct path_ports *p = ctx;
    if (row->n < 3 || !row->text[0] || !row->text[1]) return 0;
    char **grown = realloc(p->pairs, (size_t)(p->n + 1) * 2 * sizeof *grown);
    if (!grown) return p->oom = 1;
    p->pairs = grown;
    p->pairs[2 * p->n] = strdup(row->text[0]);
    p->pairs[2 * p->n + 1] = strdup(row->text[1]);
    p->n++;
    if (!p->pairs[2 * p->n - 2] || !p->pairs[2 * p->n - 1]) return p->oom = 1;
    size_t l = strlen(p->ports);
    snprintf(p->ports + l, sizeof p->ports - l, "%s%s", l ? ", " : "", row->text[0]);
    snprintf(p->stage, sizeof p->stage, "%s", row->text[2] ? row->text[2] : "");
    return 0;
}

/* The stored artifact on `port`, or NULL. */
static const char *port_path(const struct path_ports *p, const char *port)
{
    for (int i = 0; i < p->n; i++)
        if (strcmp(p->pairs[2 * i], port) == 0) return p->pairs[2 * i + 1];
    return NULL;
}

/* Without a port: the only artifact, else the one on the stage's first declared output port
 * that has one (its main result: the trajectory of a DEM stage). NULL when the stage is not
 * installed to say which that is. */
static const char *default_path(const struct path_ports *p)
{
    if (p->n == 1) return p->pairs[1];
    struct gp_plugins *reg = gp_cli_registry();
    const struct gp_stage_desc *d = reg ? gp_plugins_find(reg, p->stage) : NULL;
    const char *path = NULL;
    for (const struct gp_port_spec *sp = d ? d->ports : NULL; sp && sp->name && !path; sp++)
        if (sp->dir == GP_PORT_OUT) path = port_path(p, sp->name);
    gp_plugins_close(reg);
    return path;
}

static const char path_text[] =
    "TASK is a key, a key prefix (at least 4 hex digits) or a task label such as 'heap'.\n"
    "Prints the absolute path of the task's artifact on PORT in the store. Without PORT: the\n"
    "stage's first declared output (its main result: the trajectory of a DEM stage; 'granpipe\n"
    "show TASK' lists the others), e.g. h5py.File(\"$(granpipe path heap)\").\n"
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
    struct path_ports p = {.pairs = NULL};
    if (gp_cli_resolve_task(s, argv[optind], key) != 0) goto done;
    char sql[256];
    snprintf(sql, sizeof sql,
             "SELECT port, path, stage FROM artifacts WHERE key = '%s' ORDER BY port", key);
    struct gp_store_err err = {{0}};
    int qrc = gp_store_query_rows(s, sql, NULL, port_row, &p, &err);
    if (p.oom) {
        gp_cli_fail("out of memory listing the artifacts of task %.12s", key);
        goto done;
    }
    if (qrc != GP_OK) {
        gp_cli_fail("%s", err.msg);
        goto done;
    }
    const char *rel = NULL;
    if (p.n == 0)
        gp_cli_fail("task %.12s (%s) has no artifacts (see 'granpipe show %.12s')", key,
                    argv[optind], key);
    else if (port && !(rel = port_path(&p, port)))
        gp_cli_fail("task %.12s has no port '%s'; its ports: %s", key, port, p.ports);
    else if (!port && !(rel = default_path(&p)))
        gp_cli_fail("task %.12s has %d artifacts and stage '%s' is not installed to say which is"
                    " its main one: give the port, one of %s",
                    key, p.n, p.stage, p.ports);
    if (!rel || gp_cli_object_ok(s, rel) != 0) goto done;
    printf("%s/%s\n", gp_store_dir(s), rel);
    rc = 0;
done:
    for (int i = 0; i < 2 * p.n; i++) free(p.pairs[i]);
    free(p.pairs);
    gp_store_close(s);
    return rc;
}
