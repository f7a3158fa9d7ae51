/*
 * dem_test_util.h: helpers for the DEM stage tests: a species table file like the mixture
 * stage's, and whole-dataset / single-frame HDF5 readers.
 */
#ifndef DEM_TEST_UTIL_H
#define DEM_TEST_UTIL_H

#include <stddef.h>

/* Write a species table (d_l, R_d, R_rho, rho_s = 1000, c_l) to path. */
/* The size spread of both species in the tables dem_test_species writes. */
#define DEM_TEST_SPREAD 0.05
void dem_test_species(const char *path, double d_l, double R_d, double R_rho, double c_l);
/* Read a whole dataset as double (malloc'ed); *n = elements, dims (up to 3) filled. NULL on
 * failure. */
double *dem_test_read(const char *file, const char *dset, size_t *n, size_t dims[3]);
/* Read frame t of a [T][N][ncomp] dataset as double; NULL on failure. */
double *dem_test_frame(const char *file, const char *dset, size_t t, size_t *n_rows);
double dem_test_attr(const char *file, const char *obj, const char *name);
/* 1 if the two files have identical bytes. */
int dem_test_same_file(const char *a, const char *b);

#endif
