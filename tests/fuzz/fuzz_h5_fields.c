/*
 * fuzz_h5_fields: the HDF5 input readers the analysis stages use on their inputs
 * (stages/lib/fields: gp_fields_load and the whole-dataset readers). The input is written to a file
 * and read as a `fields` artifact; a reader must fail with a message or return consistent
 * lengths, never crash. HDF5 1.10 itself is not hardened against hostile files: inputs that do not
 * start with the HDF5 signature are only exercised through H5Fis_hdf5.
 */
#include "fuzz_common.h"
#include "gp_stageio.h"

#include <fcntl.h>
#include <string.h>
#include <unistd.h>

static char path[300];

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    const char *tmp = getenv("TMPDIR");
    snprintf(path, sizeof path, "%s/gp-fuzz-h5.%ld.h5", tmp && *tmp ? tmp : "/tmp", (long)getpid());
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    return 0;
}

/* libhdf5 sizes some of its own allocations from the file it reads: a hostile file can ask for
 * petabytes, which ASan aborts on by default. HDF5 treats a failed allocation as an error, which
 * the fields reader must then report: that is the behaviour under test. */
const char *__asan_default_options(void);
const char *__asan_default_options(void)
{
    return "allocator_may_return_null=1";
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 256 * 1024) return 0;
    if (!path[0]) LLVMFuzzerInitialize(NULL, NULL);
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd < 0) return 0;
    size_t off = 0;
    while (off < size) {
        ssize_t w = write(fd, data + off, size - off);
        if (w <= 0) break;
        off += (size_t)w;
    }
    close(fd);
    struct gp_fields_file ff;
    char err[512] = "";
    if (gp_fields_load(path, &ff, err, sizeof err) == 0) {
        FUZZ_CHECK(!ff.n_dep || ff.dep_c, "n_dep without data");
        FUZZ_CHECK(!ff.n_core || (ff.core_c && ff.core_t && ff.core_rot), "core lengths");
        FUZZ_CHECK(!ff.n_prof || (ff.prof_c && ff.prof_z), "profile lengths");
        FUZZ_CHECK(!ff.n_samples || (ff.s_c && ff.s_phi && ff.s_species), "sample lengths");
        double sum = 0;
        for (size_t i = 0; i < ff.n_samples; i++) sum += ff.s_c[i] + ff.s_phi[i] + ff.s_species[i];
        for (size_t i = 0; i < ff.n_prof; i++) sum += ff.prof_c[i] + ff.prof_z[i];
        for (size_t i = 0; i < ff.n_core; i++) sum += ff.core_c[i] + ff.core_t[i] + ff.core_rot[i];
        for (size_t i = 0; i < ff.n_dep; i++) sum += ff.dep_c[i];
        if (ff.dep_x)
            for (size_t i = 0; i <= ff.n_dep; i++) sum += ff.dep_x[i];
        (void)sum;
        gp_fields_release(&ff);
    } else {
        FUZZ_CHECK(err[0], "failure without a message");
    }
    hid_t f = gp_h5_open(path);
    if (f >= 0) {
        static const char *sets[] = {"/fields/c", "/samples/c", "/profile/z", "/deposit/c",
                                     "/trajectory/position"};
        for (size_t i = 0; i < sizeof sets / sizeof *sets; i++) {
            double *v = NULL;
            hsize_t dims[4];
            int rank = 0;
            size_t count = 0;
            if (gp_h5_read_double(f, sets[i], &v, dims, &rank, &count) == 0) {
                FUZZ_CHECK(rank >= 0 && rank <= 4, "rank %d", rank);
                free(v);
            }
        }
        double x;
        char s[64];
        gp_h5_get_attr_double(f, "/fields", "c_bar", &x);
        gp_h5_get_attr_string(f, "/parameters/granpipe", "task_key", s, sizeof s);
        H5Fclose(f);
    }
    return 0;
}
