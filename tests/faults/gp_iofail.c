/*
 * gp_iofail.c: an LD_PRELOAD shim that makes I/O calls of one process fail, for the fault
 * injection tests (tests/faults/test_io_faults.sh) and bench/reliability.
 *
 * Environment:
 *   GP_IOFAIL_OPS     comma-separated calls to consider: write,pwrite,fsync,fdatasync,rename,
 *                     syncfs,ftruncate (default: all of them)
 *   GP_IOFAIL_PATH    only calls on a file whose path contains this text (for write/fsync/...:
 *                     the path of the descriptor; rename: either name); default: every file
 *   GP_IOFAIL_AT      the N-th considered call fails (1-based); 0 or unset: never (count only)
 *   GP_IOFAIL_STICKY  1: every considered call after the N-th fails too (a full disk stays full)
 *   GP_IOFAIL_ERRNO   ENOSPC (default), EIO, EDQUOT or EROFS
 *   GP_IOFAIL_REPORT  file to which, at exit, "calls=C failed=F" is appended
 * Only the process that loaded the shim first is affected (the granpipe coordinator), not the
 * processes it forks (the spawner and the tasks): they pass every call through.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <unistd.h>

enum {
    OP_WRITE = 1,
    OP_PWRITE = 2,
    OP_FSYNC = 4,
    OP_FDATASYNC = 8,
    OP_RENAME = 16,
    OP_SYNCFS = 32,
    OP_FTRUNCATE = 64
};

static pid_t owner;
static unsigned ops = ~0u;
static const char *pattern;
static long fail_at, calls, failed;
static int sticky, err_no = ENOSPC;
static const char *report;
static char first_fail[4200];

static void on_exit_report(void)
{
    if (!report || getpid() != owner) return;
    FILE *f = fopen(report, "a");
    if (f) {
        fprintf(f, "calls=%ld failed=%ld first=%s\n", calls, failed,
                first_fail[0] ? first_fail : "-");
        fclose(f);
    }
}

__attribute__((constructor)) static void iofail_init(void)
{
    owner = getpid();
    const char *o = getenv("GP_IOFAIL_OPS");
    if (o && *o) {
        ops = 0;
        static const struct {
            const char *name;
            unsigned bit;
        } names[] = {{"write", OP_WRITE},         {"pwrite", OP_PWRITE}, {"fsync", OP_FSYNC},
                     {"fdatasync", OP_FDATASYNC}, {"rename", OP_RENAME}, {"syncfs", OP_SYNCFS},
                     {"ftruncate", OP_FTRUNCATE}};
        for (size_t i = 0; i < sizeof names / sizeof *names; i++)
            if (strstr(o, names[i].name)) ops |= names[i].bit;
        if (strstr(o, "fsync") && !strstr(o, "fdatasync")) ops &= ~(unsigned)OP_FDATASYNC;
    }
    pattern = getenv("GP_IOFAIL_PATH");
    if (pattern && !*pattern) pattern = NULL;
    const char *at = getenv("GP_IOFAIL_AT");
    fail_at = at ? strtol(at, NULL, 10) : 0;
    const char *st = getenv("GP_IOFAIL_STICKY");
    sticky = st && *st == '1';
    const char *e = getenv("GP_IOFAIL_ERRNO");
    if (e && strcmp(e, "EIO") == 0) err_no = EIO;
    if (e && strcmp(e, "EDQUOT") == 0) err_no = EDQUOT;
    if (e && strcmp(e, "EROFS") == 0) err_no = EROFS;
    report = getenv("GP_IOFAIL_REPORT");
    if (report && *report) atexit(on_exit_report);
}

static int fd_matches(int fd)
{
    if (!pattern) return 1;
    char link[64], path[4096];
    snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    ssize_t n = readlink(link, path, sizeof path - 1);
    if (n < 0) return 0;
    path[n] = '\0';
    return strstr(path, pattern) != NULL;
}

/* 1 when this call must fail (errno set). */
static int should_fail_(unsigned op, int matches, const char *opname, int fd, const char *path)
{
    if (getpid() != owner || !(ops & op) || !matches) return 0;
    int saved = errno;
    long k = __atomic_add_fetch(&calls, 1, __ATOMIC_RELAXED);
    errno = saved;
    if (fail_at > 0 && (k == fail_at || (sticky && k > fail_at))) {
        if (__atomic_add_fetch(&failed, 1, __ATOMIC_RELAXED) == 1) {
            char p[4096] = "";
            if (path)
                snprintf(p, sizeof p, "%s", path);
            else {
                char link[64];
                snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
                ssize_t n = readlink(link, p, sizeof p - 1);
                p[n > 0 ? n : 0] = '\0';
            }
            snprintf(first_fail, sizeof first_fail, "%s:%s", opname, p);
        }
        errno = err_no;
        return 1;
    }
    return 0;
}

#define should_fail(op, m)      should_fail_(op, m, __func__, fd, NULL)
#define should_fail_path(op, m) should_fail_(op, m, __func__, -1, b)

#define REAL(type, name, args)                                                                     \
    static type(*real_##name) args;                                                                \
    if (!real_##name) *(void **)&real_##name = dlsym(RTLD_NEXT, #name)

ssize_t write(int fd, const void *buf, size_t n)
{
    REAL(ssize_t, write, (int, const void *, size_t));
    if (fd > 2 && should_fail(OP_WRITE, fd_matches(fd))) return -1;
    return real_write(fd, buf, n);
}

ssize_t pwrite(int fd, const void *buf, size_t n, off_t off)
{
    REAL(ssize_t, pwrite, (int, const void *, size_t, off_t));
    if (should_fail(OP_PWRITE, fd_matches(fd))) return -1;
    return real_pwrite(fd, buf, n, off);
}

ssize_t pwrite64(int fd, const void *buf, size_t n, off_t off)
{
    REAL(ssize_t, pwrite64, (int, const void *, size_t, off_t));
    if (should_fail(OP_PWRITE, fd_matches(fd))) return -1;
    return real_pwrite64(fd, buf, n, off);
}

int fsync(int fd)
{
    REAL(int, fsync, (int));
    if (should_fail(OP_FSYNC, fd_matches(fd))) return -1;
    return real_fsync(fd);
}

int fdatasync(int fd)
{
    REAL(int, fdatasync, (int));
    if (should_fail(OP_FDATASYNC, fd_matches(fd))) return -1;
    return real_fdatasync(fd);
}

int syncfs(int fd)
{
    REAL(int, syncfs, (int));
    if (should_fail(OP_SYNCFS, fd_matches(fd))) return -1;
    return real_syncfs(fd);
}

int ftruncate(int fd, off_t len)
{
    REAL(int, ftruncate, (int, off_t));
    if (should_fail(OP_FTRUNCATE, fd_matches(fd))) return -1;
    return real_ftruncate(fd, len);
}

int ftruncate64(int fd, off_t len)
{
    REAL(int, ftruncate64, (int, off_t));
    if (should_fail(OP_FTRUNCATE, fd_matches(fd))) return -1;
    return real_ftruncate64(fd, len);
}

int rename(const char *a, const char *b)
{
    REAL(int, rename, (const char *, const char *));
    int m = !pattern || (a && strstr(a, pattern)) || (b && strstr(b, pattern));
    if (should_fail_path(OP_RENAME, m)) return -1;
    return real_rename(a, b);
}

/* A name relative to directory descriptor d matches when the name or the directory does. */
static int at_matches(int d, const char *name)
{
    if (!pattern || (name && strstr(name, pattern))) return 1;
    return name && name[0] != '/' && d != AT_FDCWD && fd_matches(d);
}

int renameat(int da, const char *a, int db, const char *b)
{
    REAL(int, renameat, (int, const char *, int, const char *));
    int m = at_matches(da, a) || at_matches(db, b);
    if (should_fail_path(OP_RENAME, m)) return -1;
    return real_renameat(da, a, db, b);
}
