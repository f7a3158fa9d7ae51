/*
 * xdmf_h5md.h: the interface of the XDMF exporter module (xdmf_h5md.c, built as gp_xdmf.so and
 * opened with dlopen by `granpipe export`).
 */
#ifndef GP_XDMF_H5MD_H
#define GP_XDMF_H5MD_H

#include <stddef.h>
#include <stdio.h>

#define GP_XDMF_SYMBOL "gp_xdmf_write"

/* What to write. traj is the H5MD trajectory file (read). views is the HDF5 file that receives
 * the frame views (the /xdmf group of virtual datasets, see xdmf_h5md.c): when it is the same
 * path as traj, the group is added to traj itself (opened read-write) and the views name their
 * source ".", so the file can move; otherwise views is created (truncated) and names its source
 * by traj_ref (an absolute path). views_ref is how the XML names the views file: a path relative
 * to the directory of the XML file, or absolute. */
struct gp_xdmf_job {
    const char *traj, *traj_ref, *views, *views_ref;
};

/* Write the views and the XDMF XML to o. 0, or -1 with a message in err (lower case, no final
 * full stop); on failure a views file this call created may be left for the caller to remove.
 * Reentrant; HDF5's own locking applies. */
__attribute__((visibility("default"))) int gp_xdmf_write(const struct gp_xdmf_job *job, FILE *o,
                                                         char *err, size_t err_size);
typedef int (*gp_xdmf_write_fn)(const struct gp_xdmf_job *job, FILE *o, char *err, size_t err_size);

#endif
