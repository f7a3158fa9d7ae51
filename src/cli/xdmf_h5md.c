/*
 * xdmf_h5md.c: the XDMF writer of `granpipe export --xdmf` (docs/formats.md "XDMF"), a module
 * loaded only by that command, so that HDF5 (and the libraries it pulls in) is not mapped into
 * every granpipe process: start-up and each forked task are cheaper without it.
 *
 * H5MD stores every per-particle quantity as one [frame][particle](...) dataset. XDMF readers
 * disagree on how to take frame i of such a dataset: ParaView's Xdmf3 readers (its default) do
 * not read XDMF 2 HyperSlab items ("Skipping unrecognized array type [None]", 0 points), its
 * legacy reader does not read XDMF 3's "file:/dataset|start:stride:count:space" form, and meshio
 * reads whole datasets only. So the frames are given as HDF5 virtual datasets (no copy of the
 * data): an /xdmf group holds, per frame t, /xdmf/frames/<t>/<quantity> of shape [N](3) mapped
 * onto row t of the H5MD dataset, species and diameter as whole-dataset views and a [N][1]
 * connectivity 0..N-1 for the Polyvertex topology; the XML names only those plain datasets. One
 * Uniform grid per frame in a temporal collection: position as geometry and as a point array
 * (for readers that take the geometry of the first grid only), velocity, id (frozen) per frame,
 * species and diameter in every frame.
 */
#include "xdmf_h5md.h"

#include <hdf5.h>
#include <stdlib.h>
#include <string.h>

#define GP__NQ 6
static const struct {
    const char *name, *src;
    int per_frame, required;
} quantities[GP__NQ] = {
    {"position", "/particles/all/position/value", 1, 1},
    {"velocity", "/particles/all/velocity/value", 1, 0},
    {"id", "/particles/all/id/value", 1, 0},
    {"frozen", "/particles/all/frozen/value", 1, 0},
    {"species", "/particles/all/species", 0, 0},
    {"diameter", "/particles/all/diameter", 0, 0},
};

struct gp__q {
    int present, rank, ncomp;
    hsize_t dims[3];
    hid_t type;
    const char *ntype;
    int prec;
};

/* s as XML character data (& < > " ' escaped), malloc'd; NULL when out of memory. */
static char *xml_escape(const char *s)
{
    static const char chars[] = "&<>\"'";
    static const char *const ents[] = {"&amp;", "&lt;", "&gt;", "&quot;", "&apos;"};
    size_t n = 1;
    for (const char *p = s; *p; p++) n += strchr(chars, *p) ? 6 : 1;
    char *e = malloc(n), *q = e;
    if (!e) return NULL;
    for (const char *p = s; *p; p++) {
        const char *c = strchr(chars, *p);
        if (c)
            q = stpcpy(q, ents[c - chars]);
        else
            *q++ = *p;
    }
    *q = 0;
    return e;
}

/* The XDMF NumberType and Precision of an HDF5 type; 0, or -1 when XDMF has none for it. */
static int xdmf_type(hid_t t, const char **ntype, int *prec)
{
    size_t size = H5Tget_size(t);
    H5T_class_t c = H5Tget_class(t);
    *prec = (int)size;
    if (c == H5T_FLOAT && (size == 4 || size == 8)) return *ntype = "Float", 0;
    if (c != H5T_INTEGER || (size != 1 && size != 4 && size != 8)) return -1;
    int sign = H5Tget_sign(t) == H5T_SGN_2;
    if (size == 1) return *ntype = sign ? "Char" : "UChar", 0;
    return *ntype = sign ? "Int" : "UInt", 0;
}

/* Open quantity k of f into q (absent optional quantities: present = 0); -1 if malformed. */
static int open_quantity(hid_t f, int k, struct gp__q *q)
{
    memset(q, 0, sizeof *q);
    q->type = H5I_INVALID_HID;
    if (H5Lexists(f, quantities[k].src, H5P_DEFAULT) <= 0) return quantities[k].required ? -1 : 0;
    hid_t d = H5Dopen2(f, quantities[k].src, H5P_DEFAULT);
    if (d < 0) return -1;
    hid_t s = H5Dget_space(d);
    q->rank = H5Sget_simple_extent_ndims(s);
    if (q->rank >= 1 && q->rank <= 3) H5Sget_simple_extent_dims(s, q->dims, NULL);
    H5Sclose(s);
    q->type = H5Dget_type(d);
    H5Dclose(d);
    int want = quantities[k].per_frame ? 2 : 1;
    q->ncomp = q->rank == want + 1 ? (int)q->dims[want] : 1;
    if ((q->rank != want && q->rank != want + 1) || (q->rank == want + 1 && q->ncomp != 3) ||
        xdmf_type(q->type, &q->ntype, &q->prec) != 0)
        return -1;
    q->present = 1;
    return 0;
}

static hid_t new_group(hid_t parent, const char *name)
{
    hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
    H5Pset_obj_track_times(gcpl, 0);
    hid_t g = H5Gcreate2(parent, name, H5P_DEFAULT, gcpl, H5P_DEFAULT);
    H5Pclose(gcpl);
    return g;
}

/* A virtual dataset `name` in g: row `frame` of src (or all of it when frame < 0). */
static int make_view(hid_t g, const char *name, const struct gp__q *q, const char *src_file,
                     const char *src, long frame)
{
    int f = frame >= 0, vrank = q->rank - f;
    hid_t vs = H5Screate_simple(vrank, q->dims + f, NULL);
    hid_t ss = H5Screate_simple(q->rank, q->dims, NULL);
    hsize_t start[3] = {f ? (hsize_t)frame : 0, 0, 0}, count[3] = {q->dims[0], q->dims[1], 3};
    if (f) count[0] = 1;
    int rc = -1;
    if (H5Sselect_hyperslab(ss, H5S_SELECT_SET, start, NULL, count, NULL) >= 0) {
        hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
        H5Pset_obj_track_times(dcpl, 0);
        if (H5Pset_virtual(dcpl, vs, src_file, src, ss) >= 0) {
            hid_t d = H5Dcreate2(g, name, q->type, vs, H5P_DEFAULT, dcpl, H5P_DEFAULT);
            if (d >= 0) rc = 0, H5Dclose(d);
        }
        H5Pclose(dcpl);
    }
    H5Sclose(vs);
    H5Sclose(ss);
    return rc;
}

/* The /xdmf group of views in vf for T frames of N particles; 0 or -1. */
static int write_views(hid_t vf, const char *src_file, const struct gp__q *q, hsize_t T, hsize_t N)
{
    hid_t x = new_group(vf, "xdmf");
    hid_t fr = x >= 0 ? new_group(x, "frames") : H5I_INVALID_HID;
    int rc = x >= 0 && fr >= 0 ? 0 : -1;
    int32_t *conn = rc ? NULL : malloc(N * sizeof *conn);
    if (!conn) rc = -1;
    for (hsize_t i = 0; !rc && i < N; i++) conn[i] = (int32_t)i;
    if (!rc) {
        hsize_t cd[2] = {N, 1};
        hid_t s = H5Screate_simple(2, cd, NULL);
        hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
        H5Pset_obj_track_times(dcpl, 0);
        hid_t d = H5Dcreate2(x, "connectivity", H5T_STD_I32LE, s, H5P_DEFAULT, dcpl, H5P_DEFAULT);
        rc = d >= 0 && H5Dwrite(d, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, conn) >= 0 ? 0
                                                                                               : -1;
        if (d >= 0) H5Dclose(d);
        H5Pclose(dcpl);
        H5Sclose(s);
    }
    free(conn);
    for (int k = 0; !rc && k < GP__NQ; k++)
        if (q[k].present && !quantities[k].per_frame)
            rc = make_view(x, quantities[k].name, &q[k], src_file, quantities[k].src, -1);
    for (hsize_t t = 0; !rc && t < T; t++) {
        char name[32];
        snprintf(name, sizeof name, "%llu", (unsigned long long)t);
        hid_t g = new_group(fr, name);
        if (g < 0) rc = -1;
        for (int k = 0; !rc && k < GP__NQ; k++)
            if (q[k].present && quantities[k].per_frame)
                rc = make_view(g, quantities[k].name, &q[k], src_file, quantities[k].src, (long)t);
        if (g >= 0) H5Gclose(g);
    }
    if (fr >= 0) H5Gclose(fr);
    if (x >= 0) H5Gclose(x);
    return rc;
}

static void data_item(FILE *o, const struct gp__q *q, hsize_t N, const char *views, const char *ds)
{
    fprintf(o, "<DataItem Dimensions=\"%llu", (unsigned long long)N);
    if (q->ncomp == 3) fprintf(o, " 3");
    fprintf(o, "\" NumberType=\"%s\" Precision=\"%d\" Format=\"HDF\">%s:%s</DataItem>", q->ntype,
            q->prec, views, ds);
}

static void write_xml(FILE *o, const struct gp__q *q, const double *time, hsize_t T, hsize_t N,
                      const char *views)
{
    fprintf(o, "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
               "<Xdmf Version=\"3.0\">\n  <Domain>\n"
               "    <Grid Name=\"particles\" GridType=\"Collection\" "
               "CollectionType=\"Temporal\">\n");
    for (hsize_t t = 0; t < T; t++) {
        char ds[96];
        fprintf(o,
                "    <Grid Name=\"frame_%llu\" GridType=\"Uniform\">\n"
                "      <Time Value=\"%.17g\"/>\n"
                "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"%llu\" "
                "NodesPerElement=\"1\">\n"
                "        <DataItem Dimensions=\"%llu 1\" NumberType=\"Int\" Precision=\"4\" "
                "Format=\"HDF\">%s:/xdmf/connectivity</DataItem>\n"
                "      </Topology>\n      <Geometry GeometryType=\"XYZ\">\n        ",
                (unsigned long long)t, time[t], (unsigned long long)N, (unsigned long long)N,
                views);
        snprintf(ds, sizeof ds, "/xdmf/frames/%llu/position", (unsigned long long)t);
        data_item(o, &q[0], N, views, ds);
        fprintf(o, "\n      </Geometry>\n");
        for (int k = 0; k < GP__NQ; k++) {
            if (!q[k].present) continue;
            if (quantities[k].per_frame)
                snprintf(ds, sizeof ds, "/xdmf/frames/%llu/%s", (unsigned long long)t,
                         quantities[k].name);
            else
                snprintf(ds, sizeof ds, "/xdmf/%s", quantities[k].name);
            fprintf(o,
                    "      <Attribute Name=\"%s\" AttributeType=\"%s\" Center=\"Node\">\n"
                    "        ",
                    quantities[k].name, q[k].ncomp == 3 ? "Vector" : "Scalar");
            data_item(o, &q[k], N, views, ds);
            fprintf(o, "\n      </Attribute>\n");
        }
        fprintf(o, "    </Grid>\n");
    }
    fprintf(o, "    </Grid>\n  </Domain>\n</Xdmf>\n");
}

int gp_xdmf_write(const struct gp_xdmf_job *job, FILE *o, char *err, size_t err_size)
{
    /* XDMF names heavy data as "file:dataset" and the readers split at the first ':' */
    if (strchr(job->views_ref, ':'))
        return snprintf(err, err_size,
                        "'%s' contains ':', which XDMF cannot name (\"file:dataset\"); choose "
                        "an output name without ':'",
                        job->views_ref),
               -1;
    int inplace = strcmp(job->traj, job->views) == 0;
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(job->traj, inplace ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return snprintf(err, err_size, "cannot open '%s' as HDF5", job->traj), -1;
    struct gp__q q[GP__NQ];
    double *time = NULL;
    hid_t vf = H5I_INVALID_HID;
    int rc = -1;
    for (int k = 0; k < GP__NQ; k++) q[k].type = H5I_INVALID_HID;
    for (int k = 0; k < GP__NQ; k++)
        if (open_quantity(f, k, &q[k]) != 0) {
            snprintf(err, err_size, "'%s' is not an H5MD trajectory (%s is missing or malformed)",
                     job->traj, quantities[k].src);
            goto done;
        }
    hsize_t T = q[0].dims[0], N = q[0].dims[1], td[1] = {0};
    for (int k = 1; k < GP__NQ; k++) {
        int pf = quantities[k].per_frame;
        if (q[k].present && (pf ? q[k].dims[0] != T || q[k].dims[1] != N : q[k].dims[0] != N)) {
            snprintf(err, err_size, "%s of '%s' has not the shape of position/value",
                     quantities[k].src, job->traj);
            goto done;
        }
    }
    if (T == 0 || N == 0) {
        snprintf(err, err_size, "'%s' has no frames or no particles", job->traj);
        goto done;
    }
    hid_t d = H5Dopen2(f, "/particles/all/position/time", H5P_DEFAULT);
    hid_t s = d >= 0 ? H5Dget_space(d) : H5I_INVALID_HID;
    time = malloc(T * sizeof *time);
    int ok = s >= 0 && time && H5Sget_simple_extent_ndims(s) == 1 &&
             H5Sget_simple_extent_dims(s, td, NULL) == 1 && td[0] == T &&
             H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, time) >= 0;
    if (s >= 0) H5Sclose(s);
    if (d >= 0) H5Dclose(d);
    if (!ok) {
        snprintf(err, err_size, "cannot read the %llu frame times of '%s'", (unsigned long long)T,
                 job->traj);
        goto done;
    }
    if (inplace && H5Lexists(f, "/xdmf", H5P_DEFAULT) > 0) {
        snprintf(err, err_size, "'%s' has an /xdmf group already", job->traj);
        goto done;
    }
    vf = inplace ? f : H5Fcreate(job->views, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (vf < 0) {
        snprintf(err, err_size, "cannot create '%s'", job->views);
        goto done;
    }
    if (write_views(vf, inplace ? "." : job->traj_ref, q, T, N) != 0) {
        snprintf(err, err_size, "cannot write the frame views into '%s'", job->views);
        goto done;
    }
    char *views = xml_escape(job->views_ref);
    if (!views) {
        snprintf(err, err_size, "out of memory");
        goto done;
    }
    write_xml(o, q, time, T, N, views);
    free(views);
    rc = 0;
    if (ferror(o)) rc = -1, snprintf(err, err_size, "cannot write the XDMF file");
done:
    for (int k = 0; k < GP__NQ; k++)
        if (q[k].type >= 0) H5Tclose(q[k].type);
    if (vf >= 0 && vf != f && H5Fclose(vf) < 0 && rc == 0)
        rc = -1, snprintf(err, err_size, "cannot close '%s'", job->views);
    if (H5Fclose(f) < 0 && rc == 0)
        rc = -1, snprintf(err, err_size, "cannot close '%s'", job->traj);
    free(time);
    return rc;
}
