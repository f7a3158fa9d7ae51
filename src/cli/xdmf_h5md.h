/*
 * xdmf_h5md.h: the interface of the XDMF exporter module (xdmf_h5md.c, built as gp_xdmf.so and
 * opened with dlopen by `granpipe export`).
 */
#ifndef GP_XDMF_H5MD_H
#define GP_XDMF_H5MD_H

#include <stddef.h>
#include <stdio.h>

#define GP_XDMF_SYMBOL "gp_xdmf_write"

/* Write the XDMF sidecar of the H5MD trajectory file h5 (absolute path) to o. 0, or -1 with a
 * message in err (lower case, no final full stop). Reentrant; HDF5's own locking applies. */
__attribute__((visibility("default"))) int gp_xdmf_write(const char *h5, FILE *o, char *err,
                                                         size_t err_size);
typedef int (*gp_xdmf_write_fn)(const char *h5, FILE *o, char *err, size_t err_size);

#endif
