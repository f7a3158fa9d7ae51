/*
 * species_read.c: reading the `species` table written by the mixture stage (docs/formats.md):
 * the large (0) and small (1) diameters, densities and size spreads and the volume concentration
 * c_l, and adding the two species to an engine handle.
 */
#include "dem_stage_int.h"

#include <jansson.h>
#include <math.h>
#include <string.h>

static double num(const json_t *o, const char *key)
{
    const json_t *v = json_object_get(o, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

int dem_species_read(const char *path, struct dem_species *sp, char *err, size_t esz)
{
    json_error_t je;
    json_t *root = path ? json_load_file(path, 0, &je) : NULL;
    if (!root) {
        snprintf(err, esz, "cannot read the species table '%s'", path ? path : "(none)");
        return -1;
    }
    int rc = -1;
    const json_t *arr = json_object_get(root, "species");
    if (!json_is_array(arr) || json_array_size(arr) != 2) {
        snprintf(err, esz, "species table '%s': need exactly 2 species (large, small)", path);
        goto done;
    }
    memset(sp, 0, sizeof *sp);
    for (int i = 0; i < 2; i++) {
        const json_t *s = json_array_get(arr, (size_t)i);
        sp->d[i] = num(s, "diameter");
        sp->rho[i] = num(s, "density");
        if (!(sp->d[i] > 0) || !(sp->rho[i] > 0)) {
            snprintf(err, esz, "species table '%s': species %d lacks diameter/density", path, i);
            goto done;
        }
        /* a table without the field (written before it existed) is monodisperse */
        const json_t *f = json_object_get(s, "size_spread");
        sp->spread[i] = f ? (json_is_number(f) ? json_number_value(f) : NAN) : 0.0;
        if (!(sp->spread[i] >= 0 && sp->spread[i] < 0.5)) {
            snprintf(err, esz, "species table '%s': species %d size_spread outside [0, 0.5)", path,
                     i);
            goto done;
        }
    }
    sp->c_l = num(root, "c_l");
    if (!isfinite(sp->c_l)) sp->c_l = num(json_array_get(arr, 0), "volume_fraction");
    if (!(sp->c_l >= 0 && sp->c_l <= 1)) {
        snprintf(err, esz, "species table '%s': c_l missing or outside [0, 1]", path);
        goto done;
    }
    sp->R_d = sp->d[0] / sp->d[1];
    sp->R_rho = sp->rho[0] / sp->rho[1];
    rc = 0;
done:
    json_decref(root);
    return rc;
}

int dem_species_add(struct gp_dem *sim, const struct dem_species *sp)
{
    int first = -1;
    for (int i = 0; i < 2; i++) {
        const int s = gp_dem_species_add(sim, sp->d[i], sp->rho[i]);
        if (s < 0) return s;
        const int rc = gp_dem_species_spread_set(sim, s, sp->spread[i]);
        if (rc) return rc;
        if (i == 0) first = s;
    }
    return first;
}
