/*
 * cmd_export.c: `granpipe export TASK [--h5 FILE] [--xdmf [-o FILE]]`: a standalone copy of a
 * task's H5MD trajectory artifact, and an XDMF file for it (docs/formats.md "XDMF") so ParaView,
 * VisIt and meshio open it: finds the artifact in the store, copies it, and has the exporter
 * module (xdmf_h5md.c, the only HDF5 user of the binary) write the frame views and the XML.
 */
#include "cli.h"
#include "xdmf_h5md.h"

#include <dlfcn.h>
#include <errno.h>
#include <getopt.h>
#include <libgen.h>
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
    "--h5 FILE copies the task's H5MD trajectory artifact out of the store, so that it no\n"
    "longer depends on the store (moving the store or 'granpipe gc' do not break it).\n"
    "--xdmf writes an XDMF file for it: one Polyvertex grid per frame in a temporal\n"
    "collection, which ParaView's default reader, its legacy 'XDMF Reader', VisIt and meshio\n"
    "open. The frames are HDF5 virtual datasets (views of the [frame][particle] datasets, no\n"
    "copy of the data) in an /xdmf group: with --h5 inside FILE itself (then FILE and the\n"
    "XDMF file, named by a relative path, travel together); without --h5 in a small\n"
    "<name>.views.h5 beside the XDMF file that reads the artifact in the store by its\n"
    "absolute path.\n\n"
    "options:\n"
    "  --h5 FILE      write a standalone copy of the trajectory to FILE (with --xdmf plus\n"
    "                 the /xdmf frame views)\n"
    "  --xdmf         write the XDMF file\n"
    "  -o FILE        the XDMF file (default: FILE of --h5 with .xdmf for .h5, else <first\n"
    "                 12 hex of the key>.xdmf)\n"
    "  --port PORT    the artifact's output port (default: trajectory, else the first h5 one)\n";

/* `path` without a final suffix `ext` (if it has it) plus `add`, into out; -1 if too long. */
static int swap_suffix(char *out, size_t n, const char *path, const char *ext, const char *add)
{
    size_t l = strlen(path), e = strlen(ext);
    if (l > e && strcmp(path + l - e, ext) == 0) l -= e;
    return snprintf(out, n, "%.*s%s", (int)l, path, add) < (int)n ? 0 : -1;
}

/* How a file at `xml_path` names the file `target`: its base name when both sit in the same
 * directory, else target's absolute path. -1 if a directory does not exist. */
static int reference(char *out, size_t n, const char *xml_path, const char *target)
{
    char a[PATH_MAX + 32], b[PATH_MAX + 32], da[PATH_MAX], db[PATH_MAX];
    snprintf(a, sizeof a, "%s", xml_path);
    snprintf(b, sizeof b, "%s", target);
    if (!realpath(dirname(a), da) || !realpath(dirname(b), db)) return -1;
    snprintf(b, sizeof b, "%s", target);
    const char *base = basename(b);
    if (strcmp(da, db) == 0) return snprintf(out, n, "%s", base) < (int)n ? 0 : -1;
    return snprintf(out, n, "%s/%s", db, base) < (int)n ? 0 : -1;
}

/* Would the file `path` be written inside the store directory `store`? */
static int in_store(const char *store, const char *path)
{
    char a[PATH_MAX + 32], d[PATH_MAX];
    snprintf(a, sizeof a, "%s", path);
    if (!realpath(dirname(a), d)) return 0;
    size_t n = strlen(store);
    return strncmp(d, store, n) == 0 && (d[n] == 0 || d[n] == '/');
}

/* Copy the file src to dst (created or truncated) and flush it to disk; 0 or -1 with errno. */
static int copy_file(const char *src, const char *dst)
{
    FILE *in = fopen(src, "rb");
    if (!in) return -1;
    FILE *out = fopen(dst, "wb");
    if (!out) {
        int e = errno;
        fclose(in);
        return errno = e, -1;
    }
    char buf[1 << 16];
    size_t n;
    int rc = 0;
    while (rc == 0 && (n = fread(buf, 1, sizeof buf, in)) > 0)
        if (fwrite(buf, 1, n, out) != n) rc = -1;
    int e = errno;
    if (ferror(in)) rc = -1;
    if (fflush(out) != 0 || fsync(fileno(out)) != 0) rc = -1, e = errno;
    if (fclose(out) != 0 && rc == 0) rc = -1, e = errno;
    fclose(in);
    return errno = e, rc;
}

int cmd_export(int argc, char **argv)
{
    static const struct option opts[] = {
        {"xdmf", no_argument, NULL, 'x'},
        {"output", required_argument, NULL, 'o'},
        {"port", required_argument, NULL, 'p'},
        {"store", required_argument, NULL, 'S'},
        {"h5", required_argument, NULL, 'H'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL, *out = NULL, *port = "trajectory", *h5out = NULL;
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
        else if (c == 'H')
            h5out = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, argv[0], export_text), 0;
        else
            return gp_cli_usage(stderr, argv[0], export_text), 2;
    }
    if (optind != argc - 1) return gp_cli_usage(stderr, argv[0], export_text), 2;
    if (out && !xdmf)
        return gp_cli_fail("-o names the XDMF file: add --xdmf (--h5 takes its FILE)");
    if (!xdmf && !h5out) return gp_cli_fail("say what to export: --h5 FILE and/or --xdmf");
    if (out && strcmp(out, "-") == 0)
        return gp_cli_fail("the XDMF file comes with its frame views: give -o FILE, not -o -");
    struct gp_store *s = gp_cli_store(dir, GP_STORE_READ_ONLY);
    if (!s) return 2;
    char key[65];
    int rc = 2;
    char tmp_h5[PATH_MAX + 64] = "", tmp_xml[PATH_MAX + 64] = "", tmp_views[PATH_MAX + 64] = "";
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
    char src[PATH_MAX + 512];
    snprintf(src, sizeof src, "%s/%s", gp_store_dir(s), a.path);
    char xml[PATH_MAX], views[PATH_MAX + 16], ref[PATH_MAX + 16];
    if (xdmf) {
        int too_long = 0;
        if (out)
            too_long = snprintf(xml, sizeof xml, "%s", out) >= (int)sizeof xml;
        else if (h5out)
            too_long = swap_suffix(xml, sizeof xml, h5out, ".h5", ".xdmf");
        else
            snprintf(xml, sizeof xml, "%.12s.xdmf", key);
        if (h5out)
            snprintf(views, sizeof views, "%s", h5out);
        else
            too_long |= swap_suffix(views, sizeof views, xml, ".xdmf", ".views.h5");
        if (too_long) {
            gp_cli_fail("output file name too long");
            goto done;
        }
        if ((h5out && strcmp(xml, h5out) == 0) || strcmp(xml, views) == 0) {
            gp_cli_fail("the XDMF file '%s' would overwrite its HDF5 file; give -o FILE.xdmf", xml);
            goto done;
        }
        if (reference(ref, sizeof ref, xml, views) != 0) {
            gp_cli_fail("cannot resolve the directories of '%s' and '%s': %s", xml, views,
                        strerror(errno));
            goto done;
        }
    }
    const char *outs[3] = {h5out, xdmf ? xml : NULL, xdmf && !h5out ? views : NULL};
    for (int i = 0; i < 3; i++)
        if (outs[i] && in_store(gp_store_dir(s), outs[i])) {
            gp_cli_fail("'%s' is inside the store %s: write exports outside it", outs[i],
                        gp_store_dir(s));
            goto done;
        }
    if (h5out) {
        snprintf(tmp_h5, sizeof tmp_h5, "%s.tmp-%ld", h5out, (long)getpid());
        if (copy_file(src, tmp_h5) != 0) {
            gp_cli_fail("cannot copy the trajectory to '%s': %s", h5out, strerror(errno));
            goto done;
        }
    }
    if (xdmf) {
        snprintf(tmp_xml, sizeof tmp_xml, "%s.tmp-%ld", xml, (long)getpid());
        FILE *o = fopen(tmp_xml, "w");
        if (!o) {
            gp_cli_fail("cannot create '%s': %s", xml, strerror(errno));
            tmp_xml[0] = 0;
            goto done;
        }
        if (!h5out) snprintf(tmp_views, sizeof tmp_views, "%s.tmp-%ld", views, (long)getpid());
        struct gp_xdmf_job job = {.traj = h5out ? tmp_h5 : src,
                                  .traj_ref = src,
                                  .views = h5out ? tmp_h5 : tmp_views,
                                  .views_ref = ref};
        void *module = NULL;
        gp_xdmf_write_fn write_xdmf = load_writer(&module);
        char why[PATH_MAX + 256] = "";
        int w = write_xdmf ? write_xdmf(&job, o, why, sizeof why) : -1;
        if (module) dlclose(module);
        if (fflush(o) != 0 || fsync(fileno(o)) != 0) {
            if (!w) snprintf(why, sizeof why, "cannot write '%s': %s", xml, strerror(errno));
            w = -1;
        }
        if (fclose(o) != 0 && !w)
            w = -1, snprintf(why, sizeof why, "cannot write '%s': %s", xml, strerror(errno));
        if (w) {
            if (why[0]) gp_cli_fail("%s", why);
            goto done;
        }
    }
    if (h5out && rename(tmp_h5, h5out) != 0) {
        gp_cli_fail("cannot rename the copy to '%s': %s", h5out, strerror(errno));
        goto done;
    }
    tmp_h5[0] = 0;
    if (tmp_views[0] && rename(tmp_views, views) != 0) {
        gp_cli_fail("cannot rename the frame views to '%s': %s", views, strerror(errno));
        goto done;
    }
    tmp_views[0] = 0;
    if (xdmf && rename(tmp_xml, xml) != 0) {
        gp_cli_fail("cannot rename the XDMF file to '%s': %s", xml, strerror(errno));
        goto done;
    }
    tmp_xml[0] = 0;
    if (h5out)
        printf("%s: a copy of port %s of %.12s%s\n", h5out, a.port, key,
               xdmf ? ", with the frame views of the XDMF file" : "");
    if (xdmf && h5out)
        printf("%s: XDMF of %s\n", xml, ref);
    else if (xdmf)
        printf("%s: XDMF of port %s of %.12s through %s, views of %s in the store (moving the "
               "store or collecting the artifact breaks them; --h5 FILE makes a standalone copy)\n",
               xml, a.port, key, ref, src);
    if (xdmf && !strchr(xml, '/'))
        printf("%s: in pvpython, open it as ./%s or by its absolute path (given a bare file name, "
               "ParaView 5.11's XDMF 3 readers look for the HDF5 file in the wrong place; "
               "docs/formats.md)\n",
               xml, xml);
    rc = 0;
done:
    if (tmp_h5[0]) remove(tmp_h5);
    if (tmp_xml[0]) remove(tmp_xml);
    if (tmp_views[0]) remove(tmp_views);
    gp_store_close(s);
    return rc;
}
