/*
 * store_fingerprint.c: the object fingerprints (table object_fingerprints, schema v4): what an
 * object file looked like (size, mtime_ns, ctime_ns, inode) when its content was last hashed and
 * found to match its name. Reuse trusts an object without reading it only while its fingerprint
 * holds. Physical cache state, not provenance: not event-sourced, untouched by gp_store_rebuild().
 */
#include "store_int.h"

#include <string.h>
#include <sys/stat.h>
#include <time.h>

static int64_t ns_of(struct timespec t)
{
    return (int64_t)t.tv_sec * 1000000000 + (int64_t)t.tv_nsec;
}

void gp__store_fp_of_stat(const struct stat *sb, struct gp_store_fingerprint *fp)
{
    fp->known = 1;
    fp->size = (uint64_t)sb->st_size;
    fp->mtime_ns = ns_of(sb->st_mtim);
    fp->ctime_ns = ns_of(sb->st_ctim);
    fp->inode = (uint64_t)sb->st_ino;
}

int gp__store_fp_holds(const struct gp_store_fingerprint *fp, const struct stat *sb)
{
    return fp && fp->known && fp->size == (uint64_t)sb->st_size &&
           fp->mtime_ns == ns_of(sb->st_mtim) && fp->ctime_ns == ns_of(sb->st_ctim) &&
           fp->inode == (uint64_t)sb->st_ino;
}

void gp__store_fp_read(sqlite3_stmt *q, int col, struct gp_store_fingerprint *fp)
{
    fp->known = sqlite3_column_type(q, col) != SQLITE_NULL;
    fp->size = (uint64_t)sqlite3_column_int64(q, col);
    fp->mtime_ns = sqlite3_column_int64(q, col + 1);
    fp->ctime_ns = sqlite3_column_int64(q, col + 2);
    fp->inode = (uint64_t)sqlite3_column_int64(q, col + 3);
}

enum gp_status gp__store_fp_get(struct gp_store *s, const char *hex,
                                struct gp_store_fingerprint *fp, struct gp_store_err *err)
{
    memset(fp, 0, sizeof *fp);
    sqlite3_stmt *q = gp__store_stmt(s, GP_ST_FP_GET,
                                     "SELECT size, mtime_ns, ctime_ns, inode FROM "
                                     "object_fingerprints WHERE sha256 = ?1",
                                     err);
    if (!q) return GP_ESTORE;
    sqlite3_bind_text(q, 1, hex, -1, SQLITE_STATIC);
    int rc = sqlite3_step(q);
    if (rc == SQLITE_ROW) gp__store_fp_read(q, 0, fp);
    sqlite3_reset(q);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE)
        return gp__store_dbfail(s, err, rc, "reading a fingerprint");
    return GP_OK;
}

enum gp_status gp__store_fp_put(struct gp_store *s, const char *hex, const struct stat *sb,
                                struct gp_store_err *err)
{
    if (!s->writable) return GP_OK; /* a READ_ONLY handle re-hashes again next time */
    struct gp_store_fingerprint fp;
    gp__store_fp_of_stat(sb, &fp);
    sqlite3_stmt *q = gp__store_stmt(
        s, GP_ST_FP_PUT,
        "INSERT OR REPLACE INTO object_fingerprints(sha256, size, mtime_ns, ctime_ns, inode, "
        "hashed) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        err);
    if (!q) return GP_ESTORE;
    sqlite3_bind_text(q, 1, hex, -1, SQLITE_STATIC);
    sqlite3_bind_int64(q, 2, (sqlite3_int64)fp.size);
    sqlite3_bind_int64(q, 3, fp.mtime_ns);
    sqlite3_bind_int64(q, 4, fp.ctime_ns);
    sqlite3_bind_int64(q, 5, (sqlite3_int64)fp.inode);
    sqlite3_bind_double(q, 6, (double)time(NULL));
    int rc = sqlite3_step(q);
    sqlite3_reset(q);
    return rc == SQLITE_DONE ? GP_OK : gp__store_dbfail(s, err, rc, "recording a fingerprint");
}

enum gp_status gp__store_fp_drop(struct gp_store *s, const char *hex, struct gp_store_err *err)
{
    if (!s->writable) return GP_OK;
    sqlite3_stmt *q =
        gp__store_stmt(s, GP_ST_FP_DROP, "DELETE FROM object_fingerprints WHERE sha256 = ?1", err);
    if (!q) return GP_ESTORE;
    sqlite3_bind_text(q, 1, hex, -1, SQLITE_STATIC);
    int rc = sqlite3_step(q);
    sqlite3_reset(q);
    return rc == SQLITE_DONE ? GP_OK : gp__store_dbfail(s, err, rc, "dropping a fingerprint");
}
