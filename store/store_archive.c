/*
 * store_archive.c: what `granpipe archive import` needs from the store beyond appending events:
 * recognizing an event that is already in the log, and adding an object from untrusted bytes
 * without ever replacing a file that is already there.
 */
#define _GNU_SOURCE /* linkat() flags */
#include "gp_sha256.h"
#include "store_int.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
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

enum gp_status gp_store_event_exists(struct gp_store *s, double time, const char *run_id,
                                     const char *kind, const char *task_key,
                                     const char *payload_json, int *exists,
                                     struct gp_store_err *err)
{
    *exists = 0;
    if (!kind || !payload_json) return gp__store_fail(err, GP_EINVAL, "store: bad event");
    /* task events through the task_key index, run events through events_kind */
    const char *sql = task_key ? "SELECT 1 FROM events WHERE task_key = ?1 AND kind = ?2 AND "
                                 "time = ?3 AND run_id IS ?4 AND payload = ?5 LIMIT 1"
                               : "SELECT 1 FROM events WHERE kind = ?2 AND task_key IS NULL AND "
                                 "time = ?3 AND run_id IS ?4 AND payload = ?5 LIMIT 1";
    sqlite3_stmt *q = NULL;
    int rc = sqlite3_prepare_v2(s->db, sql, -1, &q, NULL);
    if (rc != SQLITE_OK) return gp__store_dbfail(s, err, rc, "looking up an event");
    if (task_key) sqlite3_bind_text(q, 1, task_key, -1, SQLITE_STATIC);
    sqlite3_bind_text(q, 2, kind, -1, SQLITE_STATIC);
    sqlite3_bind_double(q, 3, time);
    if (run_id)
        sqlite3_bind_text(q, 4, run_id, -1, SQLITE_STATIC);
    else
        sqlite3_bind_null(q, 4);
    sqlite3_bind_text(q, 5, payload_json, -1, SQLITE_STATIC);
    rc = sqlite3_step(q);
    sqlite3_finalize(q);
    if (rc == SQLITE_ROW) {
        *exists = 1;
        return GP_OK;
    }
    if (rc != SQLITE_DONE) return gp__store_dbfail(s, err, rc, "looking up an event");
    return GP_OK;
}

/* Does the file `hex` in dir_fd hold exactly that content of `size` bytes? */
static int same_content(int dir_fd, const char *hex, uint64_t size)
{
    int fd = openat(dir_fd, hex, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) return 0;
    struct stat sb;
    char got[GP_SHA256_HEX_LEN + 1];
    uint64_t n = 0;
    int same = fstat(fd, &sb) == 0 && S_ISREG(sb.st_mode) && (uint64_t)sb.st_size == size &&
               gp_sha256_fd(fd, got, &n) == 0 && n == size && !strcmp(got, hex);
    close(fd);
    return same;
}

/* Copy everything fn gives into fd, at most limit + 1 bytes (one more tells "too long"). */
static enum gp_status copy_in(int fd, gp_store_read_fn fn, void *ctx, uint64_t limit,
                              uint64_t *n_out, const char *shown, struct gp_store_err *err)
{
    enum { CHUNK = 1 << 16 };
    char *buf = malloc(CHUNK); /* not static: different handles may import from other threads */
    if (!buf) return gp__store_fail(err, GP_ENOMEM, "store: out of memory");
    uint64_t n = 0;
    enum gp_status st = GP_OK;
    for (;;) {
        long got = fn(ctx, buf, CHUNK);
        if (got < 0) {
            st = gp__store_fail(err, GP_EIO, "store: cannot read the object's bytes");
            break;
        }
        if (got == 0) break;
        n += (uint64_t)got;
        if (n > limit) break;
        for (long off = 0; off < got && st == GP_OK;) {
            ssize_t w = write(fd, buf + off, (size_t)(got - off));
            if (w < 0 && errno == EINTR) continue;
            if (w <= 0)
                st = gp__store_fail(err, GP_EIO, "store: cannot write %s: %s", shown,
                                    strerror(errno));
            else
                off += w;
        }
        if (st != GP_OK) break;
    }
    free(buf);
    *n_out = n;
    return st;
}

enum gp_status gp_store_object_import(struct gp_store *s, const char *hex, uint64_t size,
                                      gp_store_read_fn fn, void *ctx, int *added,
                                      struct gp_store_err *err)
{
    *added = 0;
    if (!s->writable)
        return gp__store_fail(err, GP_EINVAL, "store: importing objects needs a WRITE handle");
    if (!is_hex64(hex))
        return gp__store_fail(err, GP_EINVAL, "store: bad object name \"%s\"", hex ? hex : "");
    char rel[128], shown[4300];
    snprintf(rel, sizeof rel, "tmp/import-%s", hex);
    snprintf(shown, sizeof shown, "%s/%s", s->dir, rel);
    int fd = gp_store_open_file(s, rel, O_RDWR | O_CREAT | O_TRUNC, 0600, err);
    if (fd < 0) return GP_EIO;
    enum gp_status st = GP_OK;
    int dir_fd = -1;
    uint64_t n = 0;
    char got[GP_SHA256_HEX_LEN + 1];
    uint64_t hashed = 0;
    if ((st = copy_in(fd, fn, ctx, size, &n, shown, err)) != GP_OK) goto out;
    if (n != size) {
        st = gp__store_fail(err, GP_EFORMAT, "store: object %.12s... has %s%llu bytes, not %llu",
                            hex, n > size ? "more than " : "", (unsigned long long)n,
                            (unsigned long long)size);
        goto out;
    }
    if (fsync(fd) != 0) {
        st = gp__store_fail(err, GP_EIO, "store: fsync %s: %s", shown, strerror(errno));
        goto out;
    }
    /* hash what is on disk, not what was meant to be written */
    if (lseek(fd, 0, SEEK_SET) != 0 || gp_sha256_fd(fd, got, &hashed) != 0) {
        st = gp__store_fail(err, GP_EIO, "store: cannot read %s: %s", shown, strerror(errno));
        goto out;
    }
    if (hashed != size || strcmp(got, hex) != 0) {
        st = gp__store_fail(err, GP_EFORMAT,
                            "store: object %.12s... is not what its name says (its content "
                            "hashes to %.12s...)",
                            hex, got);
        goto out;
    }
    if (fchmod(fd, 0444) != 0) {
        st = gp__store_fail(err, GP_EIO, "store: chmod %s: %s", shown, strerror(errno));
        goto out;
    }
    char xx[3] = {hex[0], hex[1], '\0'}, dir[4200];
    snprintf(dir, sizeof dir, "%s/objects/%s", s->dir, xx);
    int made_dir = 0;
    if (mkdirat(s->objects_fd, xx, 0755) == 0)
        made_dir = 1;
    else if (errno != EEXIST) {
        st = gp__store_fail(err, GP_EIO, "store: cannot create %s: %s", dir, strerror(errno));
        goto out;
    }
    if ((dir_fd = gp__store_opendir_at(s->objects_fd, xx, dir, err)) < 0) {
        st = GP_ESTORE;
        goto out;
    }
    int tmp_fd = gp__store_opendir_at(s->root_fd, "tmp", shown, err);
    if (tmp_fd < 0) {
        st = GP_ESTORE;
        goto out;
    }
    int lrc = linkat(tmp_fd, rel + 4, dir_fd, hex, 0); /* EEXIST: never replaces */
    int le = errno;
    close(tmp_fd);
    if (lrc != 0 && le == EEXIST) {
        if (same_content(dir_fd, hex, size)) goto out; /* already stored: nothing to add */
        st = gp__store_fail(err, GP_EFORMAT,
                            "store: object %s already exists with other content (damaged?); an "
                            "import never overwrites an object: run 'granpipe verify --repair', "
                            "then import again",
                            hex);
        goto out;
    }
    if (lrc != 0) {
        st = gp__store_fail(err, GP_EIO, "store: cannot link %s into %s: %s", shown, dir,
                            strerror(le));
        goto out;
    }
    /* drop the temporary name first: a link count change moves ctime, and the fingerprint must
     * be the stat the object keeps */
    gp_store_remove(s, rel, NULL);
    struct stat ob;
    if (fstat(fd, &ob) != 0 || fsync(dir_fd) != 0 || (made_dir && fsync(s->objects_fd) != 0)) {
        st = gp__store_fail(err, GP_EIO, "store: fsync %s: %s", dir, strerror(errno));
        goto out;
    }
    *added = 1;
    st = gp__store_fp_put(s, hex, &ob, err);
out:
    if (dir_fd >= 0) close(dir_fd);
    close(fd);
    gp_store_remove(s, rel, NULL);
    return st;
}
