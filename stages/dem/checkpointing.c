/*
 * checkpointing.c: checkpoints of a DEM task in its scratch directory. A generation g is the
 * engine checkpoint `engine-<g>.ckpt` plus the stage's `state` file (struct dem_ckpt_state,
 * the periodic-image state per ID and the heap's free-surface history), which names g and is
 * replaced atomically (write, fsync, rename) after the engine file is complete. So after a
 * kill -9 at any point the `state` file names a complete generation; older ones are removed.
 */
#include "dem_stage_int.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static void engine_path(char *buf, size_t n, const char *dir, uint64_t gen)
{
    snprintf(buf, n, "%s/engine-%llu.ckpt", dir, (unsigned long long)gen);
}

static int fsync_path(const char *path)
{
    int fd = open(path, O_RDONLY);
    if (fd < 0) return -1;
    int rc = fsync(fd);
    close(fd);
    return rc;
}

int dem_ckpt_save(const char *dir, struct dem_ckpt_state *st, const struct gp_dem *sim,
                  const int32_t *img, const double *last_wrapped, const struct dem_surface_hist *fs,
                  const struct dem_archive *ar, char *err, size_t esz)
{
    char path[1100], tmp[1100], fin[1100];
    mkdir(dir, 0777);
    uint64_t gen = st->gen + 1;
    engine_path(path, sizeof path, dir, gen);
    if (gp_dem_checkpoint_write(sim, path) != GP_DEM_OK || fsync_path(path)) {
        snprintf(err, esz, "cannot write the engine checkpoint '%s': %s", path, gp_dem_errmsg(sim));
        return -1;
    }
    struct dem_ckpt_state s = *st;
    s.magic = DEM_CKPT_MAGIC;
    s.gen = gen;
    snprintf(tmp, sizeof tmp, "%s/state.tmp", dir);
    snprintf(fin, sizeof fin, "%s/state", dir);
    FILE *f = fopen(tmp, "wb");
    if (!f) return snprintf(err, esz, "cannot create '%s'", tmp), -1;
    size_t n = s.nrows_img;
    int bad = fwrite(&s, sizeof s, 1, f) != 1;
    if (n && !bad)
        bad = fwrite(img, sizeof *img, 3 * n, f) != 3 * n ||
              fwrite(last_wrapped, sizeof *last_wrapped, 3 * n, f) != 3 * n;
    uint8_t has_fs = fs != NULL;
    bad |= fwrite(&has_fs, 1, 1, f) != 1;
    if (fs && !bad) bad = dem_surface_save(fs, f);
    uint8_t has_ar = ar != NULL;
    bad |= fwrite(&has_ar, 1, 1, f) != 1;
    if (ar && !bad) bad = dem_archive_save(ar, f);
    bad |= fflush(f) != 0 || fsync(fileno(f)) != 0;
    bad |= fclose(f) != 0;
    if (bad || rename(tmp, fin)) return snprintf(err, esz, "cannot write '%s'", fin), -1;
    int dfd = open(dir, O_RDONLY);
    if (dfd >= 0) fsync(dfd), close(dfd);
    if (st->gen) {
        engine_path(path, sizeof path, dir, st->gen);
        unlink(path);
    }
    *st = s;
    return 0;
}

int dem_ckpt_load(const char *dir, int nthreads, struct dem_ckpt_state *st, struct gp_dem **sim,
                  int32_t **img, double **last_wrapped, size_t *nimg, struct dem_surface_hist *fs,
                  struct dem_archive *ar, char *err, size_t esz)
{
    char fin[1100], path[1100];
    snprintf(fin, sizeof fin, "%s/state", dir);
    FILE *f = fopen(fin, "rb");
    if (!f) return 0;
    struct dem_ckpt_state s;
    int32_t *im = NULL;
    double *lw = NULL;
    if (fread(&s, sizeof s, 1, f) != 1 || s.magic != DEM_CKPT_MAGIC) goto bad;
    size_t n = s.nrows_img;
    if (n) {
        im = malloc(3 * n * sizeof *im);
        lw = malloc(3 * n * sizeof *lw);
        if (!im || !lw || fread(im, sizeof *im, 3 * n, f) != 3 * n ||
            fread(lw, sizeof *lw, 3 * n, f) != 3 * n)
            goto bad;
    }
    uint8_t has_fs = 0;
    if (fread(&has_fs, 1, 1, f) != 1) goto bad;
    if (has_fs && (!fs || dem_surface_load(fs, f))) goto bad;
    uint8_t has_ar = 0;
    if (fread(&has_ar, 1, 1, f) != 1) goto bad;
    if (has_ar && (!ar || dem_archive_load(ar, f))) goto bad;
    fclose(f);
    f = NULL;
    engine_path(path, sizeof path, dir, s.gen);
    int status = 0;
    struct gp_dem *d = gp_dem_checkpoint_read(path, nthreads, &status);
    if (!d) {
        snprintf(err, esz, "cannot read the engine checkpoint '%s': %s", path,
                 gp_dem_strerror(status));
        free(im);
        free(lw);
        return -1;
    }
    *st = s;
    *sim = d;
    *img = im;
    *last_wrapped = lw;
    *nimg = n;
    return 1;
bad:
    if (f) fclose(f);
    free(im);
    free(lw);
    snprintf(err, esz, "checkpoint state '%s' is unreadable; remove it to start over", fin);
    return -1;
}

void dem_archive_free(struct dem_archive *a)
{
    free(a->id);
    free(a->pos);
    free(a->rad);
    free(a->species);
    memset(a, 0, sizeof *a);
}

static int archive_reserve(struct dem_archive *a, size_t n)
{
    if (n <= a->cap) return 0;
    size_t cap = a->cap ? 2 * a->cap : 1024;
    while (cap < n) cap *= 2;
    uint32_t *id = realloc(a->id, cap * sizeof *id);
    if (id) a->id = id;
    double *p = realloc(a->pos, 3 * cap * sizeof *p);
    if (p) a->pos = p;
    double *r = realloc(a->rad, cap * sizeof *r);
    if (r) a->rad = r;
    uint8_t *s = realloc(a->species, cap);
    if (s) a->species = s;
    if (!id || !p || !r || !s) return -1;
    a->cap = cap;
    return 0;
}

int dem_archive_push(struct dem_archive *a, uint32_t id, const double x[3], double r, int s)
{
    if (archive_reserve(a, a->n + 1)) return -1;
    a->id[a->n] = id;
    memcpy(a->pos + 3 * a->n, x, 3 * sizeof *x);
    a->rad[a->n] = r;
    a->species[a->n++] = (uint8_t)s;
    return 0;
}

int dem_archive_save(const struct dem_archive *a, FILE *f)
{
    uint64_t n = a->n;
    if (fwrite(&n, sizeof n, 1, f) != 1) return -1;
    if (n && (fwrite(a->id, sizeof *a->id, n, f) != n ||
              fwrite(a->pos, sizeof *a->pos, 3 * n, f) != 3 * n ||
              fwrite(a->rad, sizeof *a->rad, n, f) != n || fwrite(a->species, 1, n, f) != n))
        return -1;
    return 0;
}

int dem_archive_load(struct dem_archive *a, FILE *f)
{
    uint64_t n;
    if (fread(&n, sizeof n, 1, f) != 1 || archive_reserve(a, n + 1)) return -1;
    if (n && (fread(a->id, sizeof *a->id, n, f) != n ||
              fread(a->pos, sizeof *a->pos, 3 * n, f) != 3 * n ||
              fread(a->rad, sizeof *a->rad, n, f) != n || fread(a->species, 1, n, f) != n))
        return -1;
    a->n = n;
    return 0;
}

void dem_ckpt_clear(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) return;
    struct dirent *e;
    char p[1400];
    while ((e = readdir(d))) {
        if (!strncmp(e->d_name, "engine-", 7) || !strncmp(e->d_name, "state", 5) ||
            !strcmp(e->d_name, "frames.log")) {
            snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
            unlink(p);
        }
    }
    closedir(d);
}
