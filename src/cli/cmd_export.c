/*
 * cmd_export.c: `granpipe export TASK --xdmf [-o FILE]`: an XDMF sidecar (ECOSYSTEM.md §3.2) for
 * the H5MD trajectory artifact of a task, so ParaView/VisIt open it. The XML points into the
 * stored HDF5 datasets by absolute path (no copy): one Polyvertex grid per frame in a temporal
 * collection, position as geometry, velocity, image, id (and frozen) per frame and species and
 * diameter as time-independent attributes.
 */
#include "cli.h"

#include <getopt.h>
#include <hdf5.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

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

static int dims_of(hid_t f, const char *path, hsize_t *dims, int max)
{
    if (H5Lexists(f, path, H5P_DEFAULT) <= 0) return -1;
    hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    if (d < 0) return -1;
    hid_t s = H5Dget_space(d);
    int r = H5Sget_simple_extent_ndims(s);
    if (r > max)
        r = -1;
    else
        H5Sget_simple_extent_dims(s, dims, NULL);
    H5Sclose(s);
    H5Dclose(d);
    return r;
}

static void slab_attr(FILE *o, const char *h5, const char *name, const char *ds, size_t t,
                      hsize_t T, hsize_t N, int ncomp, const char *ntype, int prec)
{
    fprintf(o,
            "      <Attribute Name=\"%s\" AttributeType=\"%s\" Center=\"Node\">\n"
            "        <DataItem ItemType=\"HyperSlab\" Dimensions=\"%llu%s\" Type=\"HyperSlab\">\n",
            name, ncomp == 3 ? "Vector" : "Scalar", (unsigned long long)N, ncomp == 3 ? " 3" : "");
    if (ncomp == 3)
        fprintf(o,
                "          <DataItem Dimensions=\"3 3\" Format=\"XML\">%zu 0 0 1 1 1 1 %llu 3"
                "</DataItem>\n"
                "          <DataItem Dimensions=\"%llu %llu 3\" NumberType=\"%s\" Precision=\"%d\" "
                "Format=\"HDF\">%s:%s</DataItem>\n",
                t, (unsigned long long)N, (unsigned long long)T, (unsigned long long)N, ntype, prec,
                h5, ds);
    else
        fprintf(
            o,
            "          <DataItem Dimensions=\"3 2\" Format=\"XML\">%zu 0 1 1 1 %llu</DataItem>\n"
            "          <DataItem Dimensions=\"%llu %llu\" NumberType=\"%s\" Precision=\"%d\" "
            "Format=\"HDF\">%s:%s</DataItem>\n",
            t, (unsigned long long)N, (unsigned long long)T, (unsigned long long)N, ntype, prec, h5,
            ds);
    fprintf(o, "        </DataItem>\n      </Attribute>\n");
}

/* Write the sidecar for the H5MD file h5 (absolute path) to out. 0 or -1 (message printed). */
static int write_xdmf(const char *h5, FILE *o)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(h5, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return gp_cli_fail("cannot open '%s' as HDF5", h5), -1;
    hsize_t pd[3] = {0, 0, 0}, td[1] = {0};
    const char *P = "/particles/all/position/value";
    if (dims_of(f, P, pd, 3) != 3 || pd[2] != 3 ||
        dims_of(f, "/particles/all/position/time", td, 1) != 1 || td[0] != pd[0]) {
        H5Fclose(f);
        return gp_cli_fail("'%s' is not an H5MD trajectory (no %s)", h5, P), -1;
    }
    hsize_t T = pd[0], N = pd[1];
    double *time = malloc((T + 1) * sizeof *time);
    hid_t d = H5Dopen2(f, "/particles/all/position/time", H5P_DEFAULT);
    if (!time || d < 0 || H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, time) < 0) {
        if (d >= 0) H5Dclose(d);
        free(time);
        H5Fclose(f);
        return gp_cli_fail("cannot read the frame times of '%s'", h5), -1;
    }
    H5Dclose(d);
    int has_vel = H5Lexists(f, "/particles/all/velocity/value", H5P_DEFAULT) > 0;
    int has_id = H5Lexists(f, "/particles/all/id/value", H5P_DEFAULT) > 0;
    int has_frz = H5Lexists(f, "/particles/all/frozen/value", H5P_DEFAULT) > 0;
    int has_sp = H5Lexists(f, "/particles/all/species", H5P_DEFAULT) > 0;
    int has_dia = H5Lexists(f, "/particles/all/diameter", H5P_DEFAULT) > 0;
    H5Fclose(f);
    fprintf(o, "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
               "<Xdmf Version=\"3.0\">\n  <Domain>\n"
               "    <Grid Name=\"particles\" GridType=\"Collection\" "
               "CollectionType=\"Temporal\">\n");
    for (size_t t = 0; t < T; t++) {
        fprintf(o,
                "    <Grid Name=\"frame_%zu\" GridType=\"Uniform\">\n      <Time Value=\"%.9g\"/>\n"
                "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"%llu\" "
                "NodesPerElement=\"1\"/>\n"
                "      <Geometry GeometryType=\"XYZ\">\n"
                "        <DataItem ItemType=\"HyperSlab\" Dimensions=\"%llu 3\" "
                "Type=\"HyperSlab\">\n"
                "          <DataItem Dimensions=\"3 3\" Format=\"XML\">%zu 0 0 1 1 1 1 %llu 3"
                "</DataItem>\n"
                "          <DataItem Dimensions=\"%llu %llu 3\" NumberType=\"Float\" "
                "Precision=\"4\" Format=\"HDF\">%s:%s</DataItem>\n"
                "        </DataItem>\n      </Geometry>\n",
                t, time[t], (unsigned long long)N, (unsigned long long)N, t, (unsigned long long)N,
                (unsigned long long)T, (unsigned long long)N, h5, P);
        if (has_vel)
            slab_attr(o, h5, "velocity", "/particles/all/velocity/value", t, T, N, 3, "Float", 4);
        if (has_id) slab_attr(o, h5, "id", "/particles/all/id/value", t, T, N, 1, "Int", 4);
        if (has_frz)
            slab_attr(o, h5, "frozen", "/particles/all/frozen/value", t, T, N, 1, "UChar", 1);
        if (has_sp)
            fprintf(o,
                    "      <Attribute Name=\"species\" AttributeType=\"Scalar\" Center=\"Node\">"
                    "<DataItem Dimensions=\"%llu\" NumberType=\"Int\" Precision=\"4\" "
                    "Format=\"HDF\">%s:/particles/all/species</DataItem></Attribute>\n",
                    (unsigned long long)N, h5);
        if (has_dia)
            fprintf(o,
                    "      <Attribute Name=\"diameter\" AttributeType=\"Scalar\" Center=\"Node\">"
                    "<DataItem Dimensions=\"%llu\" NumberType=\"Float\" Precision=\"4\" "
                    "Format=\"HDF\">%s:/particles/all/diameter</DataItem></Attribute>\n",
                    (unsigned long long)N, h5);
        fprintf(o, "    </Grid>\n");
    }
    fprintf(o, "    </Grid>\n  </Domain>\n</Xdmf>\n");
    free(time);
    return ferror(o) ? -1 : 0;
}

static const char export_text[] =
    "TASK is a key, a key prefix (at least 4 hex digits) or a task label such as 'sim'.\n"
    "--xdmf writes an XDMF sidecar for the task's H5MD trajectory artifact: XML that points\n"
    "into the stored HDF5 datasets (no copy), one Polyvertex grid per frame in a temporal\n"
    "collection, so ParaView and VisIt open the trajectory ('Xdmf3ReaderS' in ParaView).\n\n"
    "options:\n"
    "  --xdmf         write the XDMF sidecar (the only export format so far)\n"
    "  -o FILE        output file (default: <first 12 hex of the key>.xdmf; '-' = stdout)\n"
    "  --port PORT    the artifact's output port (default: the first h5 artifact, trajectory)\n"
    "  --store DIR    the store (default $GRANPIPE_STORE or .granpipe)\n";

int cmd_export(int argc, char **argv)
{
    static const struct option opts[] = {
        {"xdmf", no_argument, NULL, 'x'},       {"output", required_argument, NULL, 'o'},
        {"port", required_argument, NULL, 'p'}, {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},       {NULL, 0, NULL, 0},
    };
    const char *dir = NULL, *out = NULL, *port = "trajectory";
    int xdmf = 0, c;
    optind = 0;
    while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
        if (c == 'x')
            xdmf = 1;
        else if (c == 'o')
            out = optarg;
        else if (c == 'p')
            port = optarg;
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
    for (int pass = 0; pass < 2 && !a.found; pass++) {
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
        gp_cli_fail("task %.12s has no HDF5 artifact to export (see 'granpipe show %.12s')", key,
                    key);
        goto done;
    }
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
    int w = write_xdmf(h5, o);
    if (o != stdout && fclose(o) != 0) w = -1;
    if (w) {
        if (o != stdout) remove(out);
        goto done;
    }
    if (o != stdout) printf("%s (port %s of %.12s: %s)\n", out, a.port, key, h5);
    rc = 0;
done:
    gp_store_close(s);
    return rc;
}
