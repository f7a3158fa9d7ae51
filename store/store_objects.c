/*
 * store_objects.c: the content-addressed object directory objects/xx/<sha256>: moving a
 * finished artifact in durably (fsync, hash, chmod 0444, rename, fsync dir), dedup onto an
 * existing object only after re-hashing it, paths, and the check done before an object is reused
 * (size, then its fingerprint, or a re-hash where the fingerprint does not hold).
 */
#include "store_int.h"

#include "gp_sha256.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static int is_hex64(const char *hex)
{
    if (!hex || strlen(hex) != 64) return 0;
    for (const char *p = hex; *p; p++)
        if (!((*p >= '0' && *p <= '9') || (*p >= 'a' && *p <= 'f'))) return 0;
    return 1;
}

enum gp_status gp_store_object_path(const struct gp_store *s, const char *hex, char *buf,
                                    size_t size)
{
    if (!is_hex64(hex)) return GP_EINVAL;
    int n = snprintf(buf, size, "%s/objects/%.2s/%s", s->dir, hex, hex);
    return n < 0 || (size_t)n >= size ? GP_EINVAL : GP_OK;
}

/* HDF5: the superblock signature at 0, 512, 1024, 2048, ... (a user block may precede it). */
static int looks_hdf5(int fd, uint64_t size)
{
    static const unsigned char sig[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
    for (uint64_t off = 0; off + 8 <= size; off = off ? 2 * off : 512) {
        unsigned char b[8];
        if (pread(fd, b, 8, (off_t)off) != 8) return 0;
        if (!memcmp(b, sig, 8)) return 1;
    }
    return 0;
}

static enum gp_status check_format(int fd, const char *path, const char *format, uint64_t size,
                                   struct gp_store_err *err)
{
    if (!format) return GP_OK;
    if (!strcmp(format, "h5") && !looks_hdf5(fd, size))
        return gp__store_fail(err, GP_EFORMAT, "store: %s is not an HDF5 file (no signature)",
                              path);
    if (!strcmp(format, "json")) {
        json_error_t je;
        json_t *j = json_load_file(path, JSON_DECODE_ANY, &je);
        if (!j)
            return gp__store_fail(err, GP_EFORMAT, "store: %s is not valid JSON: line %d: %s", path,
                                  je.line, je.text);
        json_decref(j);
    }
    return GP_OK;
}

/* Does the object file `hex` in dir_fd (objects/xx) hold exactly the content `hex` of `size`
 * bytes? Re-hashed (a fingerprint is not enough: this is the one chance to replace a damaged
 * file with good bytes); *sb receives its stat from before the read. */
static int holds_content(int dir_fd, const char *hex, uint64_t size, struct stat *sb)
{
    int fd = openat(dir_fd, hex, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) return 0;
    char got[GP_SHA256_HEX_LEN + 1];
    uint64_t n = 0;
    int same = fstat(fd, sb) == 0 && S_ISREG(sb->st_mode) && (uint64_t)sb->st_size == size &&
               gp_sha256_fd(fd, got, &n) == 0 && n == size && !strcmp(got, hex);
    close(fd);
    return same;
}

enum gp_status gp_store_object_put(struct gp_store *s, const char *tmp_path, const char *format,
                                   char out_hex[65], uint64_t *out_size, struct gp_store_err *err)
{
    out_hex[0] = '\0';
    int fd = open(tmp_path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW); /* a link is not an artifact */
    if (fd < 0)
        return gp__store_fail(err, GP_EIO, "store: cannot open %s: %s", tmp_path, strerror(errno));
    enum gp_status st = GP_OK;
    int dir_fd = -1; /* objects/xx */
    char hex[GP_SHA256_HEX_LEN + 1];
    uint64_t size = 0;
    struct stat sb;
    if (s->group_sync) {
        s->unsynced = 1; /* gp_store_commit() flushes the file system before it commits */
    } else if (fsync(fd) != 0) {
        st = gp__store_fail(err, GP_EIO, "store: fsync %s: %s", tmp_path, strerror(errno));
        goto out;
    }
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        st = gp__store_fail(err, GP_EIO, "store: %s is not a regular file", tmp_path);
        goto out;
    }
    if ((st = check_format(fd, tmp_path, format, (uint64_t)sb.st_size, err)) != GP_OK) goto out;
    if (gp_sha256_fd(fd, hex, &size) != 0) {
        st = gp__store_fail(err, GP_EIO, "store: cannot read %s: %s", tmp_path, strerror(errno));
        goto out;
    }
    char dir[4096], dst[4200], xx[3] = {hex[0], hex[1], '\0'};
    snprintf(dir, sizeof dir, "%s/objects/%.2s", s->dir, hex);
    snprintf(dst, sizeof dst, "%s/%s", dir, hex);
    int made_dir = 0;
    if (mkdirat(s->objects_fd, xx, 0755) == 0)
        made_dir = 1;
    else if (errno != EEXIST) {
        st = gp__store_fail(err, GP_EIO, "store: cannot create %s: %s", dir, strerror(errno));
        goto out;
    }
    if ((dir_fd = gp__store_opendir_at(s->objects_fd, xx, dir, err)) < 0) { /* not a link */
        st = GP_ESTORE;
        goto out;
    }
    struct stat ob; /* a link named like the object is replaced by the rename below */
    if (holds_content(dir_fd, hex, size, &ob)) {
        /* dedup: the same content is already stored (anything else there is replaced below) */
        unlink(tmp_path);
    } else {
        if (fchmod(fd, 0444) != 0) {
            st = gp__store_fail(err, GP_EIO, "store: chmod %s: %s", tmp_path, strerror(errno));
            goto out;
        }
        if (renameat(AT_FDCWD, tmp_path, dir_fd, hex) != 0) {
            int e = errno;
            st = gp__store_fail(
                err, GP_EIO, "store: cannot move %s to %s: %s%s", tmp_path, dst, strerror(e),
                e == EXDEV ? " (write temporary files under the store's tmp/)" : "");
            goto out;
        }
        if (fstat(fd, &ob) != 0) { /* after the rename, which may move ctime */
            st = gp__store_fail(err, GP_EIO, "store: stat %s: %s", dst, strerror(errno));
            goto out;
        }
    }
    if (!s->group_sync && fsync(dir_fd) != 0) {
        st = gp__store_fail(err, GP_EIO, "store: fsync %s: %s", dir, strerror(errno));
        goto out;
    }
    if (made_dir && !s->group_sync) {
        if (fsync(s->objects_fd) != 0) {
            st =
                gp__store_fail(err, GP_EIO, "store: fsync %s/objects: %s", s->dir, strerror(errno));
            goto out;
        }
    }
    if ((st = gp__store_fp_put(s, hex, &ob, err)) != GP_OK) goto out;
    memcpy(out_hex, hex, sizeof hex);
    if (out_size) *out_size = size;
out:
    if (dir_fd >= 0) close(dir_fd);
    close(fd);
    return st;
}

/* check_object() on the object `hex` (a valid name) in dir_fd, its objects/xx (-1: none). Its
 * path is made only for a message: a no-op re-run checks every cached artifact. */
static enum gp_status check_in_dir(struct gp_store *s, int dir_fd, const char *hex, uint64_t size,
                                   const struct gp_store_fingerprint *snap, int deep,
                                   struct gp_store_err *err)
{
    struct stat sb;
    if (dir_fd < 0 || fstatat(dir_fd, hex, &sb, AT_SYMLINK_NOFOLLOW) != 0) {
        int e = dir_fd < 0 ? ENOENT : errno;
        if (e == ENOENT)
            return gp__store_fail(err, GP_ENOTFOUND, "store: object %s is missing", hex);
        return gp__store_fail(err, GP_EIO, "store: object %s: %s", hex, strerror(e));
    }
    if (S_ISLNK(sb.st_mode) || !S_ISREG(sb.st_mode)) {
        char path[4200];
        if (gp_store_object_path(s, hex, path, sizeof path) != GP_OK)
            return gp__store_fail(err, GP_EINVAL, "store: bad object name \"%s\"", hex);
        if (S_ISLNK(sb.st_mode)) return gp__store_link_refused(err, path);
        return gp__store_fail(err, GP_EFORMAT, "store: %s is not a regular file", path);
    }
    if ((uint64_t)sb.st_size != size)
        return gp__store_fail(err, GP_EFORMAT,
                              "store: object %s has %llu bytes, %llu were recorded", hex,
                              (unsigned long long)sb.st_size, (unsigned long long)size);
    /* Trusted unread only while the fingerprint of its last hash holds; the recorded one is
     * read when the snapshot's does not (another task sharing the object may have refreshed it). */
    struct gp_store_fingerprint rec = {0};
    int holds = gp__store_fp_holds(snap, &sb);
    if (!holds) {
        enum gp_status fst = gp__store_fp_get(s, hex, &rec, err);
        if (fst != GP_OK) return fst;
        holds = gp__store_fp_holds(&rec, &sb);
    }
    if (!deep && holds) return GP_OK;
    int fd = openat(dir_fd, hex, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    struct stat fb;
    char got[GP_SHA256_HEX_LEN + 1];
    uint64_t n = 0;
    if (fd < 0 || fstat(fd, &fb) != 0 || gp_sha256_fd(fd, got, &n) != 0) {
        int e = errno;
        if (fd >= 0) close(fd);
        return gp__store_fail(err, GP_EIO, "store: cannot read object %s: %s", hex, strerror(e));
    }
    close(fd);
    if (strcmp(got, hex) != 0 || n != size) {
        gp__store_fp_drop(s, hex, NULL); /* never trusted again before a good put */
        return gp__store_fail(err, GP_EFORMAT,
                              "store: object %s is corrupt (its content hashes "
                              "to %.12s...)",
                              hex, got);
    }
    if (gp__store_fp_holds(&rec, &fb) || gp__store_fp_holds(snap, &fb)) return GP_OK;
    return gp__store_fp_put(s, hex, &fb, err); /* the fingerprint of what was just read */
}

/* gp_store_object_check() with the fingerprint `snap` loaded with the record (NULL: none).
 * objects/xx and the object are looked at without following links: a link planted there is
 * never reused (the task runs again, and storing its output refuses or replaces it). */
static enum gp_status check_object(struct gp_store *s, const char *hex, uint64_t size,
                                   const struct gp_store_fingerprint *snap, int deep,
                                   struct gp_store_err *err)
{
    char path[4200];
    if (gp_store_object_path(s, hex, path, sizeof path) != GP_OK)
        return gp__store_fail(err, GP_EINVAL, "store: bad object name \"%s\"", hex ? hex : "");
    char xx[3] = {hex[0], hex[1], '\0'}, dir[4200];
    snprintf(dir, sizeof dir, "%s/objects/%s", s->dir, xx);
    struct gp_store_err e2;
    int dir_fd = s->objects_fd >= 0 ? gp__store_opendir_at(s->objects_fd, xx, dir, &e2) : -1;
    if (dir_fd < 0 && s->objects_fd >= 0 && errno != ENOENT) {
        if (err) *err = e2;
        return GP_ESTORE;
    }
    enum gp_status st = check_in_dir(s, dir_fd, hex, size, snap, deep, err);
    if (dir_fd >= 0) close(dir_fd);
    return st;
}

enum gp_status gp__store_object_check_in(struct gp_store *s, int dir_fd, const char *hex,
                                         uint64_t size, const struct gp_store_fingerprint *snap,
                                         int deep, struct gp_store_err *err)
{
    if (!hex || !is_hex64(hex))
        return gp__store_fail(err, GP_EINVAL, "store: bad object name \"%s\"", hex ? hex : "");
    return check_in_dir(s, dir_fd, hex, size, snap, deep, err);
}

enum gp_status gp_store_object_check(struct gp_store *s, const char *hex, uint64_t size, int deep,
                                     struct gp_store_err *err)
{
    return check_object(s, hex, size, NULL, deep, err);
}

enum gp_status gp_store_artifact_check(struct gp_store *s, const struct gp_store_artifact *a,
                                       int deep, struct gp_store_err *err)
{
    return check_object(s, a->sha256, a->size, &a->fp, deep, err);
}
