/*
 * xdmf_h5md.c: the XDMF sidecar writer of `granpipe export --xdmf` (ECOSYSTEM.md §3.2), a module
 * loaded only by that command, so that HDF5 (and the libraries it pulls in) is not mapped into
 * every granpipe process: start-up and each forked task are cheaper without it. The XML points
 * into the stored HDF5 datasets by absolute path (no copy): one Polyvertex grid per frame in a
 * temporal collection, position as geometry, velocity, id (and frozen) per frame and
 * species and diameter as time-independent attributes.
 */
#include "xdmf_h5md.h"

#include <hdf5.h>
#include <stdlib.h>
#include <string.h>

/* The path as XML character data (& < > " ' escaped), malloc'd; NULL when out of memory. */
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

int gp_xdmf_write(const char *h5, FILE *o, char *err, size_t err_size)
{
    /* XDMF names heavy data as "file:dataset" and both ParaView readers split at the first ':' */
    if (strchr(h5, ':'))
        return snprintf(err, err_size,
                        "'%s' contains ':', which XDMF cannot name (\"file:dataset\"); move the "
                        "store to a path without ':'",
                        h5),
               -1;
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(h5, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return snprintf(err, err_size, "cannot open '%s' as HDF5", h5), -1;
    hsize_t pd[3] = {0, 0, 0}, td[1] = {0};
    const char *P = "/particles/all/position/value";
    if (dims_of(f, P, pd, 3) != 3 || pd[2] != 3 ||
        dims_of(f, "/particles/all/position/time", td, 1) != 1 || td[0] != pd[0]) {
        H5Fclose(f);
        return snprintf(err, err_size, "'%s' is not an H5MD trajectory (no %s)", h5, P), -1;
    }
    hsize_t T = pd[0], N = pd[1];
    double *time = malloc((T + 1) * sizeof *time);
    hid_t d = H5Dopen2(f, "/particles/all/position/time", H5P_DEFAULT);
    if (!time || d < 0 || H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, time) < 0) {
        if (d >= 0) H5Dclose(d);
        free(time);
        H5Fclose(f);
        return snprintf(err, err_size, "cannot read the frame times of '%s'", h5), -1;
    }
    H5Dclose(d);
    int has_vel = H5Lexists(f, "/particles/all/velocity/value", H5P_DEFAULT) > 0;
    int has_id = H5Lexists(f, "/particles/all/id/value", H5P_DEFAULT) > 0;
    int has_frz = H5Lexists(f, "/particles/all/frozen/value", H5P_DEFAULT) > 0;
    int has_sp = H5Lexists(f, "/particles/all/species", H5P_DEFAULT) > 0;
    int has_dia = H5Lexists(f, "/particles/all/diameter", H5P_DEFAULT) > 0;
    H5Fclose(f);
    char *path = xml_escape(h5);
    if (!path) {
        free(time);
        return snprintf(err, err_size, "out of memory"), -1;
    }
    h5 = path;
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
    free(path);
    if (ferror(o)) return snprintf(err, err_size, "cannot write the sidecar"), -1;
    return 0;
}
