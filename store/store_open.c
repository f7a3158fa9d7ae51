/*
 * store_open.c: opening and closing a store: the workspace directories, the writer's lock file,
 * the SQLite connection settings (WAL, synchronous=FULL, busy timeout, defensive mode), the
 * cleanup of tmp/ after a crash, and the refusals of an open: links in place of the store's
 * files and directories, an empty store.db, a store directory owned by another user.
 */
#include "store_int.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/vfs.h>
#include <time.h>
#include <unistd.h>

#define GP_BUSY_TIMEOUT_MS 10000

const char *gp_store_default_dir(void)
{
    const char *e = getenv("GRANPIPE_STORE");
    return e && *e ? e : GP_STORE_DEFAULT_DIR;
}

static char *join(const char *a, const char *b)
{
    size_t n = strlen(a) + strlen(b) + 2;
    char *p = malloc(n);
    if (p) snprintf(p, n, "%s/%s", a, b);
    return p;
}

/* mkdir -p */
static int mkdirs(const char *path)
{
    char buf[PATH_MAX];
    if (strlen(path) >= sizeof buf) {
        errno = ENAMETOOLONG;
        return -1;
    }
    strcpy(buf, path);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(buf, 0755) != 0 && errno != EEXIST) return -1;
        *p = '/';
    }
    if (mkdir(buf, 0755) != 0 && errno != EEXIST) return -1;
    return 0;
}

/* WAL needs shared memory that network file systems do not provide (docs/store.md). */
static int is_network_fs(const char *dir)
{
    struct statfs fs;
    if (statfs(dir, &fs) != 0) return 0;
    switch ((unsigned long)fs.f_type) {
    case 0x6969UL:     /* NFS */
    case 0xFF534D42UL: /* CIFS */
    case 0xFE534D42UL: /* SMB2 */
    case 0x517BUL:     /* SMB */
    case 0x0BD00BD0UL: /* Lustre */
    case 0x47504653UL: /* GPFS */
    case 0x5346414FUL: /* AFS */
        return 1;
    default:
        return 0;
    }
}

/* Describe the holder of the lock from the lock file ("pid N host H started T"). */
static void describe_holder(int fd, char *out, size_t size)
{
    char buf[256] = {0};
    ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
    long pid = 0;
    char host[128] = "", started[64] = "";
    if (n <= 0 || sscanf(buf, "pid %ld host %127s started %63s", &pid, host, started) < 1) {
        snprintf(out, size, "a process that has not written its pid yet");
        return;
    }
    char me[128] = "";
    gethostname(me, sizeof me - 1);
    const char *gone = "";
    if (!strcmp(host, me) && pid > 0 && kill((pid_t)pid, 0) != 0 && errno == ESRCH)
        gone = "; that process has exited, but a child process it started still holds the lock";
    snprintf(out, size, "pid %ld on host %s, started %s%s", pid, host[0] ? host : "?",
             started[0] ? started : "?", gone);
}

static enum gp_status take_lock(struct gp_store *s, int wait, struct gp_store_err *err)
{
    char shown[PATH_MAX + 8];
    snprintf(shown, sizeof shown, "%s/lock", s->dir);
    int fd = gp__store_openfile_at(s->root_fd, "lock", O_RDWR | O_CREAT, 0644, shown, err);
    if (fd < 0) return GP_ESTORE;
    int rc;
    while ((rc = flock(fd, LOCK_EX | (wait ? 0 : LOCK_NB))) != 0 && errno == EINTR) {
    }
    if (rc != 0) {
        int e = errno;
        if (e == EWOULDBLOCK) {
            char who[384];
            describe_holder(fd, who, sizeof who);
            close(fd);
            return gp__store_fail(err, GP_ESTORE,
                                  "store: %s " GP_STORE_BUSY_TEXT " (%s); wait for it to "
                                  "finish (--wait queues behind it) or use another --store DIR",
                                  s->dir, who);
        }
        close(fd);
        return gp__store_fail(err, GP_EIO, "store: cannot lock %s/lock: %s", s->dir, strerror(e));
    }
    char host[128] = "";
    gethostname(host, sizeof host - 1);
    for (char *p = host; *p; p++)
        if (*p == ' ' || *p == '\n') *p = '_';
    time_t now = time(NULL);
    struct tm tm;
    char started[64];
    gmtime_r(&now, &tm);
    strftime(started, sizeof started, "%Y-%m-%dT%H:%M:%SZ", &tm);
    char line[256];
    int n = snprintf(line, sizeof line, "pid %ld host %s started %s\n", (long)getpid(),
                     host[0] ? host : "?", started);
    if (ftruncate(fd, 0) != 0 || pwrite(fd, line, (size_t)n, 0) != n) {
        /* the lock is what matters; the text is only for messages */
    }
    s->lock_fd = fd;
    return GP_OK;
}

static const char *const store_subdirs[] = {"objects", "logs", "tmp", "scratch"};

/* WRITE: create objects/, logs/, tmp/, scratch/ (each must be a real directory, not a link) and
 * keep objects/ open. READ_ONLY: refuse a link among them; open objects/ if it exists. */
static enum gp_status make_dirs(struct gp_store *s, struct gp_store_err *err)
{
    for (size_t i = 0; i < sizeof store_subdirs / sizeof store_subdirs[0]; i++) {
        const char *sub = store_subdirs[i];
        char shown[PATH_MAX + 16];
        snprintf(shown, sizeof shown, "%s/%s", s->dir, sub);
        if (s->writable && mkdirat(s->root_fd, sub, 0755) != 0 && errno != EEXIST)
            return gp__store_fail(err, GP_EIO, "store: cannot create %s: %s", shown,
                                  strerror(errno));
        struct stat sb;
        if (!s->writable && fstatat(s->root_fd, sub, &sb, AT_SYMLINK_NOFOLLOW) != 0) continue;
        int fd = gp__store_opendir_at(s->root_fd, sub, shown, err);
        if (fd < 0) return GP_ESTORE;
        if (!strcmp(sub, "objects"))
            s->objects_fd = fd;
        else
            close(fd);
    }
    return GP_OK;
}

/* Empty tmp/ (partial outputs of a crashed run) without following any link in it. */
static enum gp_status empty_tmp(struct gp_store *s, struct gp_store_err *err)
{
    char shown[PATH_MAX + 8];
    snprintf(shown, sizeof shown, "%s/tmp", s->dir);
    int fd = gp__store_opendir_at(s->root_fd, "tmp", shown, err);
    if (fd < 0) return GP_ESTORE;
    gp__store_empty_fd(fd, 0); /* best effort: what stays is emptied by the next open */
    close(fd);
    return GP_OK;
}

/*
 * store.db and its -wal, -shm and -journal files must not be links (SQLite opens them by path),
 * and store.db must be a regular file. *size receives store.db's size, -1 if it does not exist.
 */
static enum gp_status check_db_files(struct gp_store *s, long long *size, struct gp_store_err *err)
{
    static const char *const names[] = {"store.db", "store.db-wal", "store.db-shm",
                                        "store.db-journal"};
    *size = -1;
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        struct stat sb;
        char shown[PATH_MAX + 32];
        snprintf(shown, sizeof shown, "%s/%s", s->dir, names[i]);
        if (fstatat(s->root_fd, names[i], &sb, AT_SYMLINK_NOFOLLOW) != 0) {
            if (errno == ENOENT) continue;
            return gp__store_fail(err, GP_EIO, "store: %s: %s", shown, strerror(errno));
        }
        if (S_ISLNK(sb.st_mode)) return gp__store_link_refused(err, shown);
        if (!S_ISREG(sb.st_mode))
            return gp__store_fail(err, GP_ESTORE, "store: %s is not a regular file (remove it)",
                                  shown);
        if (i == 0) *size = (long long)sb.st_size;
    }
    return GP_OK;
}

/* A WRITE open of a store directory owned by another user is refused: what a run creates there
 * would belong to us, and the store's owner could neither change nor remove it. */
static enum gp_status check_owner(struct gp_store *s, struct gp_store_err *err)
{
    struct stat sb;
    if (fstat(s->root_fd, &sb) != 0)
        return gp__store_fail(err, GP_EIO, "store: %s: %s", s->dir, strerror(errno));
    if (sb.st_uid == geteuid()) return GP_OK;
    return gp__store_fail(err, GP_ESTORE,
                          "store: %s belongs to uid %ld, not to this user (uid %ld): files a run "
                          "created there could not be changed by its owner; run as uid %ld or "
                          "use another --store DIR",
                          s->dir, (long)sb.st_uid, (long)geteuid(), (long)sb.st_uid);
}

/* Open path on s->db with the settings every connection gets. */
static enum gp_status connect_db(struct gp_store *s, const char *path, int flags,
                                 struct gp_store_err *err)
{
    /* NOFOLLOW: SQLite refuses a link as the database file (check_db_files already did) */
    int rc =
        sqlite3_open_v2(path, &s->db, flags | SQLITE_OPEN_NOMUTEX | SQLITE_OPEN_NOFOLLOW, NULL);
    if (rc != SQLITE_OK) return gp__store_dbfail(s, err, rc, "opening store.db");
    sqlite3_extended_result_codes(s->db, 1);
    sqlite3_busy_timeout(s->db, GP_BUSY_TIMEOUT_MS);
    sqlite3_db_config(s->db, SQLITE_DBCONFIG_DEFENSIVE, 1, (int *)NULL);
    sqlite3_db_config(s->db, SQLITE_DBCONFIG_ENABLE_LOAD_EXTENSION, 0, (int *)NULL);
    return GP_OK;
}

/*
 * Create store.db atomically: the schema goes into tmp/store-init.db, which is renamed to
 * store.db only once it is committed. A kill during creation so leaves either no store.db or a
 * complete one, never an empty file that readers would take for a store. The caller holds the
 * writer's lock, so no one else creates it meanwhile.
 */
static enum gp_status create_db(struct gp_store *s, struct gp_store_err *err)
{
    static const char *const leftovers[] = {"", "-journal", "-wal", "-shm"};
    char init[PATH_MAX], tmp_dir[PATH_MAX];
    if (snprintf(init, sizeof init, "%s/tmp/store-init.db", s->dir) >= (int)sizeof init)
        return gp__store_fail(err, GP_EINVAL, "store: path too long: %s", s->dir);
    snprintf(tmp_dir, sizeof tmp_dir, "%s/tmp", s->dir);
    int tmp_fd = gp__store_opendir_at(s->root_fd, "tmp", tmp_dir, err);
    if (tmp_fd < 0) return GP_ESTORE;
    for (size_t i = 0; i < sizeof leftovers / sizeof leftovers[0]; i++) {
        char stale[64];
        snprintf(stale, sizeof stale, "store-init.db%s", leftovers[i]);
        unlinkat(tmp_fd, stale, 0); /* an earlier creation that was stopped */
    }
    enum gp_status st = connect_db(s, init, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, err);
    if (st == GP_OK) st = gp__store_exec(s, "PRAGMA synchronous=FULL", err);
    if (st == GP_OK) st = gp__store_schema_apply(s, err);
    int rc = sqlite3_close_v2(s->db);
    s->db = NULL;
    if (st == GP_OK && rc != SQLITE_OK) st = gp__store_dbfail(s, err, rc, "creating store.db");
    if (st == GP_OK && renameat(tmp_fd, "store-init.db", s->root_fd, "store.db") != 0)
        st = gp__store_fail(err, GP_EIO, "store: cannot rename %s to %s: %s", init, s->db_path,
                            strerror(errno));
    if (st == GP_OK && fsync(s->root_fd) != 0)
        st = gp__store_fail(err, GP_EIO, "store: fsync %s: %s", s->dir, strerror(errno));
    if (st != GP_OK) unlinkat(tmp_fd, "store-init.db", 0);
    close(tmp_fd);
    return st;
}

static enum gp_status open_db(struct gp_store *s, unsigned mode, struct gp_store_err *err)
{
    long long size = -1;
    enum gp_status st = check_db_files(s, &size, err);
    if (st != GP_OK) return st;
    if (size == 0 && !(s->writable && (mode & GP_STORE_INIT_EMPTY)))
        /* SQLite would take an empty file for a new database: the history is silently gone */
        return gp__store_fail(err, GP_ESTORE,
                              "store: %s is empty (0 bytes): the history it held is lost; restore "
                              "it from a backup, or start an empty store there with 'granpipe "
                              "store init --force'",
                              s->db_path);
    if (size == 0) { /* INIT_EMPTY: a journal left next to it belongs to the lost database */
        unlinkat(s->root_fd, "store.db-wal", 0);
        unlinkat(s->root_fd, "store.db-shm", 0);
        unlinkat(s->root_fd, "store.db-journal", 0);
    }
    if (s->writable && size <= 0 && (st = create_db(s, err)) != GP_OK) return st;
    int flags = s->writable ? SQLITE_OPEN_READWRITE : SQLITE_OPEN_READONLY;
    st = connect_db(s, s->db_path, flags, err);
    if (st != GP_OK) return st;
    if (s->writable) {
        s->wal = !is_network_fs(s->dir);
        st = gp__store_exec(s, s->wal ? "PRAGMA journal_mode=WAL" : "PRAGMA journal_mode=DELETE",
                            err);
        if (st == GP_OK) st = gp__store_exec(s, "PRAGMA synchronous=FULL", err);
        /* 64 MiB page cache: a plan of 10,000 tasks stays in memory */
        if (st == GP_OK) st = gp__store_exec(s, "PRAGMA cache_size=-65536", err);
        if (st != GP_OK) return st;
    } else {
        sqlite3_stmt *q = NULL;
        int rc = sqlite3_prepare_v2(s->db, "PRAGMA journal_mode", -1, &q, NULL);
        if (rc == SQLITE_OK && sqlite3_step(q) == SQLITE_ROW) {
            const char *m = (const char *)sqlite3_column_text(q, 0);
            s->wal = m && !strcmp(m, "wal");
        } else {
            sqlite3_finalize(q);
            return gp__store_dbfail(s, err, sqlite3_errcode(s->db), "reading store.db");
        }
        sqlite3_finalize(q);
    }
    return gp__store_schema_apply(s, err);
}

/* The default ".granpipe" (no --store, no GRANPIPE_STORE) must not be a link: a repository
 * could ship one pointing anywhere. A directory the user named is taken as named. */
static enum gp_status check_default_dir(const char *dir, struct gp_store_err *err)
{
    const char *e = getenv("GRANPIPE_STORE");
    if (dir || (e && *e)) return GP_OK;
    struct stat sb;
    if (lstat(GP_STORE_DEFAULT_DIR, &sb) != 0 || !S_ISLNK(sb.st_mode)) return GP_OK;
    return gp__store_fail(err, GP_ESTORE,
                          "store: %s is a symbolic link; a store never follows links out of "
                          "itself (remove it, or name the store with --store DIR to use it)",
                          GP_STORE_DEFAULT_DIR);
}

enum gp_status gp_store_open(const char *dir, unsigned mode, struct gp_store **out,
                             struct gp_store_err *err)
{
    *out = NULL;
    enum gp_status st = check_default_dir(dir, err);
    if (st != GP_OK) return st;
    if (!dir) dir = gp_store_default_dir();
    if (!*dir) return gp__store_fail(err, GP_EINVAL, "store: empty store directory name");
    int writable = (mode & GP_STORE_WRITE) != 0;
    struct stat sb;
    if (!writable) {
        char *db = join(dir, "store.db");
        int rc = db ? lstat(db, &sb) : -1;
        free(db);
        if (rc != 0)
            return gp__store_fail(err, GP_ENOTFOUND,
                                  "store: no store at %s (no %s/store.db): run a pipeline first "
                                  "or pass --store DIR",
                                  dir, dir);
    } else if (mkdirs(dir) != 0) {
        return gp__store_fail(err, GP_EIO, "store: cannot create %s: %s", dir, strerror(errno));
    }

    struct gp_store *s = calloc(1, sizeof *s);
    if (!s) return gp__store_fail(err, GP_ENOMEM, "store: out of memory");
    s->root_fd = -1;
    s->lock_fd = -1;
    s->objects_fd = -1;
    s->writable = writable;
    char abs[PATH_MAX];
    if (!realpath(dir, abs)) {
        int e = errno;
        free(s);
        return gp__store_fail(err, GP_EIO, "store: %s: %s", dir, strerror(e));
    }
    s->dir = strdup(abs);
    s->db_path = join(abs, "store.db");
    if (!s->dir || !s->db_path) {
        st = gp__store_fail(err, GP_ENOMEM, "store: out of memory");
        goto fail;
    }
    if ((s->root_fd = gp__store_opendir_at(AT_FDCWD, abs, abs, err)) < 0) {
        st = GP_ESTORE;
        goto fail;
    }
    if (writable && (st = check_owner(s, err)) != GP_OK) goto fail;
    if ((st = make_dirs(s, err)) != GP_OK) goto fail;
    if (writable && (st = take_lock(s, (mode & GP_STORE_WAIT) != 0, err)) != GP_OK) goto fail;
    if ((st = open_db(s, mode, err)) != GP_OK) goto fail;
    if (writable) {
        if ((st = empty_tmp(s, err)) != GP_OK) goto fail;
    } else {
        gp__store_authorizer_install(s->db, &s->auth);
        s->authorizer_on = 1;
    }
    *out = s;
    return GP_OK;
fail:
    gp_store_close(s);
    return st;
}

void gp_store_close(struct gp_store *s)
{
    if (!s) return;
    gp__store_stmts_finalize(s);
    if (s->db) {
        if (!sqlite3_get_autocommit(s->db)) sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
        sqlite3_close_v2(s->db);
    }
    if (s->lock_fd >= 0) close(s->lock_fd); /* releases the flock */
    if (s->objects_fd >= 0) close(s->objects_fd);
    if (s->root_fd >= 0) close(s->root_fd);
    free(s->dir);
    free(s->db_path);
    free(s);
}

const char *gp_store_dir(const struct gp_store *s)
{
    return s->dir;
}

int gp_store_is_writable(const struct gp_store *s)
{
    return s->writable;
}

int gp_store_is_wal(const struct gp_store *s)
{
    return s->wal;
}

int gp_store_schema_version(const struct gp_store *s)
{
    sqlite3_stmt *q = NULL;
    int v = -1;
    if (sqlite3_prepare_v2(s->db, "PRAGMA user_version", -1, &q, NULL) == SQLITE_OK &&
        sqlite3_step(q) == SQLITE_ROW)
        v = sqlite3_column_int(q, 0);
    sqlite3_finalize(q);
    return v;
}

static enum gp_status sub_path(const struct gp_store *s, const char *sub, const char *name,
                               const char *suffix, char *buf, size_t size)
{
    if (!name || !*name || strchr(name, '/') || !strcmp(name, ".") || !strcmp(name, ".."))
        return GP_EINVAL;
    int n = snprintf(buf, size, "%s/%s/%s%s", s->dir, sub, name, suffix);
    return n < 0 || (size_t)n >= size ? GP_EINVAL : GP_OK;
}

enum gp_status gp_store_tmp_path(const struct gp_store *s, const char *name, char *buf, size_t size)
{
    return sub_path(s, "tmp", name, "", buf, size);
}

enum gp_status gp_store_log_path(const struct gp_store *s, const char *name, char *buf, size_t size)
{
    return sub_path(s, "logs", name, ".log", buf, size);
}
