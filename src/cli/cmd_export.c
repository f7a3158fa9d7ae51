/*
 * cmd_export.c: `granpipe export TASK --xdmf [-o FILE]`: an XDMF sidecar (ECOSYSTEM.md §3.2) for
 * the H5MD trajectory artifact of a task, so ParaView/VisIt open it: finds the artifact in the
 * store and has the exporter module (xdmf_h5md.c, the only HDF5 user of the binary) write it.
 */
#include "cli.h"
#include "xdmf_h5md.h"

#include <dlfcn.h>
#include <getopt.h>
#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

struct export_art {
    char port[64], path[PATH_MAX], format[16];
    int found;
};

static int art_row(void *ctx, const struct gp_store_row *row)
{
    struct export_art *a = ctx;
    if (row->n < 3 || !row->text[0] || !row->text[1] || !row->text[2]) return 0;
    if (strcmp(row->text[2], "h5") || a->found) return 0;
    snprintf(a->port, sizeof a->port, "%s", row->text[0]);
    snprintf(a->path, sizeof a->path, "%s", row->text[1]);
    a->found = 1;
    return 0;
}

/* The exporter module: next to the binary in the build tree, else in the install tree. */
static gp_xdmf_write_fn load_writer(void **handle)
{
    static const char *const paths[] = {GP_XDMF_BUILD_PATH, GP_XDMF_INSTALL_PATH};
    const char *why = "not found";
    for (size_t i = 0; i < sizeof paths / sizeof paths[0]; i++) {
        if (access(paths[i], R_OK) != 0) continue;
        if ((*handle = dlopen(paths[i], RTLD_NOW | RTLD_LOCAL))) {
            gp_xdmf_write_fn fn = (gp_xdmf_write_fn)(uintptr_t)dlsym(*handle, GP_XDMF_SYMBOL);
            if (fn) return fn;
            dlclose(*handle);
        }
        why = dlerror();
    }
    *handle = NULL;
    gp_cli_fail("cannot load the XDMF exporter (%s or %s): %s; rebuild or reinstall granpipe",
                paths[0], paths[1], why ? why : "dlopen failed");
    return NULL;
}

static const char export_text[] =
    "TASK is a key, a key prefix (at least 4 hex digits) or a task label such as 'sim'.\n"
    "--xdmf writes an XDMF sidecar for the task's H5MD trajectory artifact: XML that points\n"
    "into the stored HDF5 datasets (no copy), one Polyvertex grid per frame in a temporal\n"
    "collection (HyperSlab selections of the [frame][particle] datasets), so ParaView and\n"
    "VisIt open the trajectory. In ParaView choose the 'XDMF Reader': its Xdmf3 readers\n"
    "(Xdmf3ReaderS/T) do not read HyperSlab items and show no points (ParaView 5.11).\n\n"
    "options:\n"
    "  --xdmf         write the XDMF sidecar (the only export format so far)\n"
    "  -o FILE        output file (default: <first 12 hex of the key>.xdmf; '-' = stdout)\n"
    "  --port PORT    the artifact's output port (default: trajectory, else the first h5 one)\n";

int cmd_export(int argc, char **argv)
{
    static const struct option opts[] = {
        {"xdmf", no_argument, NULL, 'x'},       {"output", required_argument, NULL, 'o'},
        {"port", required_argument, NULL, 'p'}, {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},       {NULL, 0, NULL, 0},
    };
    const char *dir = NULL, *out = NULL, *port = "trajectory";
    int xdmf = 0, c, port_given = 0;
    optind = 0;
    while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
        if (c == 'x')
            xdmf = 1;
        else if (c == 'o')
            out = optarg;
        else if (c == 'p')
            port = optarg, port_given = 1;
        else if (c == 'S')
            dir = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, argv[0], export_text), 0;
        else
            return gp_cli_usage(stderr, argv[0], export_text), 2;
    }
    if (optind != argc - 1) return gp_cli_usage(stderr, argv[0], export_text), 2;
    if (!xdmf) return gp_cli_fail("say which format to export: --xdmf");
    struct gp_store *s = gp_cli_store(dir, GP_STORE_READ_ONLY);
    if (!s) return 2;
    char key[65];
    int rc = 2;
    if (gp_cli_resolve_task(s, argv[optind], key) != 0) goto done;
    char sql[512];
    struct export_art a = {{0}, {0}, {0}, 0};
    struct gp_store_err err = {{0}};
    for (int pass = 0; pass < 2 - port_given && !a.found; pass++) { /* a named port or nothing */
        snprintf(sql, sizeof sql,
                 "SELECT port, path, format FROM artifacts WHERE key = '%s'%s%s%s ORDER BY port",
                 key, pass ? "" : " AND port = '", pass ? "" : port, pass ? "" : "'");
        if (strchr(port, '\'')) break;
        if (gp_store_query_rows(s, sql, NULL, art_row, &a, &err) != GP_OK) {
            gp_cli_fail("%s", err.msg);
            goto done;
        }
    }
    if (!a.found) {
        if (port_given)
            gp_cli_fail("task %.12s has no HDF5 artifact on port '%s' (see 'granpipe show %.12s')",
                        key, port, key);
        else
            gp_cli_fail("task %.12s has no HDF5 artifact to export (see 'granpipe show %.12s')",
                        key, key);
        goto done;
    }
    if (gp_cli_object_ok(s, a.path) != 0) goto done;
    char h5[PATH_MAX + 512];
    snprintf(h5, sizeof h5, "%s/%s", gp_store_dir(s), a.path);
    char def[64];
    snprintf(def, sizeof def, "%.12s.xdmf", key);
    if (!out) out = def;
    FILE *o = strcmp(out, "-") ? fopen(out, "w") : stdout;
    if (!o) {
        gp_cli_fail("cannot create '%s'", out);
        goto done;
    }
    void *module = NULL;
    gp_xdmf_write_fn write_xdmf = load_writer(&module);
    char why[PATH_MAX + 256] = "";
    int w = write_xdmf ? write_xdmf(h5, o, why, sizeof why) : -1;
    if (module) dlclose(module);
    if (o != stdout && fclose(o) != 0 && !w) {
        w = -1;
        snprintf(why, sizeof why, "cannot write '%s'", out);
    }
    if (w) {
        if (why[0]) gp_cli_fail("%s", why);
        if (o != stdout) remove(out);
        goto done;
    }
    if (o != stdout) printf("%s (port %s of %.12s: %s)\n", out, a.port, key, h5);
    rc = 0;
done:
    gp_store_close(s);
    return rc;
}
