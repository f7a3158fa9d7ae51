/* mk_fields_seed: writes small `fields` artifacts (docs/formats.md) for the fuzz_h5_fields seed
 * corpus. Usage: mk_fields_seed DIR. Not a test; run by hand when the format changes. */
#include "gp_stageio.h"

#include <stdio.h>

static int one(const char *path, int with_samples, int with_core)
{
    hid_t f = gp_h5_create(path);
    if (f < 0) return -1;
    double z[4] = {0, 0.01, 0.02, 0.03}, c[4] = {0.1, 0.2, 0.3, 0.4};
    double g[6] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
    hsize_t gd[2] = {2, 3};
    int rc = gp_h5_write(f, "/fields/c", H5T_NATIVE_DOUBLE, 2, gd, g, "1");
    rc |= gp_h5_write_1d(f, "/profile/z", 4, z, "m") | gp_h5_write_1d(f, "/profile/c", 4, c, "1");
    rc |= gp_h5_set_attr_string(f, "/fields", "frame", with_core ? "tumbler" : "heap");
    rc |= gp_h5_set_attr_string(f, "/fields", "source", "dem");
    rc |= gp_h5_set_attr_double(f, "/fields", "c_bar", 0.25);
    rc |= gp_h5_set_attr_double(f, "/fields", "R_d", 1.5);
    rc |= gp_h5_set_attr_double(f, "/fields", "R_rho", 2.0);
    if (with_samples) {
        double phi[4] = {1e-3, 2e-3, -1e-3, 0};
        int sp[4] = {0, 1, 0, 1};
        hsize_t n = 4;
        rc |= gp_h5_write_1d(f, "/samples/c", 4, c, "1");
        rc |= gp_h5_write_1d(f, "/samples/phi_scaled", 4, phi, "1");
        rc |= gp_h5_write(f, "/samples/species", H5T_NATIVE_INT32, 1, &n, sp, "");
    }
    if (with_core) {
        double t[3] = {0, 1, 2}, cc[3] = {0.3, 0.35, 0.4}, rot[3] = {0, 0.5, 1};
        rc |= gp_h5_write_1d(f, "/profile/core/time", 3, t, "s");
        rc |= gp_h5_write_1d(f, "/profile/core/c", 3, cc, "1");
        rc |= gp_h5_write_1d(f, "/profile/core/rotations", 3, rot, "1");
    }
    rc |= gp_h5_provenance(f, "bin",
                           "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef",
                           "0.1.0", "fields-1");
    H5Fclose(f);
    return rc;
}

int main(int argc, char **argv)
{
    if (argc != 2) return 2;
    char p[4096];
    int rc = 0;
    snprintf(p, sizeof p, "%s/fields-heap.h5", argv[1]);
    rc |= one(p, 1, 0);
    snprintf(p, sizeof p, "%s/fields-tumbler.h5", argv[1]);
    rc |= one(p, 0, 1);
    return rc ? 1 : 0;
}
