/*
 * store_fs.c: every path inside a store is reached from the store's directory descriptor, one
 * component at a time, never through a symbolic link: directories are opened with
 * O_DIRECTORY|O_NOFOLLOW, files with O_NOFOLLOW, removals use unlinkat() (which removes a link,
 * never its target) and descend only into directories opened that way. A link found where the
 * store expects a file or a directory is refused with a message naming it.
 */
#include "store_int.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Deeper trees (in a stage's scratch directory) are left in place rather than recursed into. */
#define GP_RM_MAX_DEPTH 64

enum gp_status gp__store_link_refused(struct gp_store_err *err, const char *path)
{
    return gp__store_fail(err, GP_ESTORE,
                          "store: %s is a symbolic link; a store never follows links out of "
                          "itself (remove it)",
                          path);
}

/* The message for a failed open of `name` in dirfd (shown as `shown`). */
static enum gp_status open_failed(int dirfd, const char *name, const char *shown, int e,
                                  const char *expected, struct gp_store_err *err)
{
    struct stat sb;
    if (fstatat(dirfd, name, &sb, AT_SYMLINK_NOFOLLOW) == 0 && S_ISLNK(sb.st_mode))
        return gp__store_link_refused(err, shown);
    if (e == ENOTDIR || e == ENXIO)
        return gp__store_fail(err, GP_ESTORE, "store: %s is not %s (remove it)", shown, expected);
    if (e == ENOENT) return gp__store_fail(err, GP_ENOTFOUND, "store: no %s", shown);
    return gp__store_fail(err, GP_EIO, "store: %s: %s", shown, strerror(e));
}

int gp__store_opendir_at(int dirfd, const char *name, const char *shown, struct gp_store_err *err)
{
    int fd = openat(dirfd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) {
        int e = errno;
        open_failed(dirfd, name, shown, e, "a directory", err);
        errno = e;
    }
    return fd;
}

int gp__store_openfile_at(int dirfd, const char *name, int flags, unsigned mode, const char *shown,
                          struct gp_store_err *err)
{
    /* O_NONBLOCK: a FIFO planted in the store must not block the open */
    int fd = openat(dirfd, name, flags | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK, (mode_t)mode);
    if (fd < 0) {
        int e = errno;
        open_failed(dirfd, name, shown, e, "a regular file", err);
        errno = e;
        return -1;
    }
    struct stat sb;
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        close(fd);
        gp__store_fail(err, GP_ESTORE, "store: %s is not a regular file (remove it)", shown);
        errno = EINVAL;
        return -1;
    }
    if (!(flags & O_NONBLOCK)) fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
    return fd;
}

/* The part of path below the store's directory: path itself if relative, the rest of an
 * absolute path under s->dir, NULL if it is elsewhere or not a clean relative path. */
static const char *rel_of(const struct gp_store *s, const char *path)
{
    if (!path) return NULL;
    if (path[0] == '/') {
        size_t n = strlen(s->dir);
        if (strncmp(path, s->dir, n) != 0 || path[n] != '/') return NULL;
        path += n + 1;
    }
    if (!*path || strlen(path) >= PATH_MAX) return NULL;
    for (const char *p = path; *p;) {
        const char *end = strchr(p, '/');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        if (len == 0 || (len == 1 && p[0] == '.') || (len == 2 && p[0] == '.' && p[1] == '.'))
            return NULL;
        p += len + (end ? 1 : 0);
        if (end && !*p) return NULL; /* trailing '/' */
    }
    return path;
}

/*
 * Open the directory that holds the last component of rel (creating the missing ones with
 * `create`); its name goes to leaf. Returns a descriptor the caller closes, or -1 with err set.
 */
static int walk(struct gp_store *s, const char *rel, int create, char *leaf,
                struct gp_store_err *err)
{
    char buf[PATH_MAX], shown[PATH_MAX + 512];
    snprintf(buf, sizeof buf, "%s", rel);
    int fd = fcntl(s->root_fd, F_DUPFD_CLOEXEC, 0);
    if (fd < 0) return gp__store_fail(err, GP_EIO, "store: %s: %s", s->dir, strerror(errno)), -1;
    char *comp = buf;
    for (char *slash; (slash = strchr(comp, '/')); comp = slash + 1) {
        *slash = '\0';
        snprintf(shown, sizeof shown, "%s/%s", s->dir, buf);
        if (create && mkdirat(fd, comp, 0755) != 0 && errno != EEXIST) {
            int e = errno;
            gp__store_fail(err, GP_EIO, "store: cannot create %s: %s", shown, strerror(e));
            close(fd);
            errno = e;
            return -1;
        }
        int next = gp__store_opendir_at(fd, comp, shown, err);
        int e = errno;
        close(fd);
        if (next < 0) {
            errno = e;
            return -1;
        }
        fd = next;
        *slash = '/';
    }
    size_t n = strlen(comp);
    if (n > NAME_MAX) {
        gp__store_fail(err, GP_EINVAL, "store: name too long in %s/%s", s->dir, rel);
        close(fd);
        errno = ENAMETOOLONG;
        return -1;
    }
    memcpy(leaf, comp, n + 1);
    return fd;
}

enum gp_status gp_store_mkdir(struct gp_store *s, const char *path, char *abs, size_t size,
                              struct gp_store_err *err)
{
    const char *rel = rel_of(s, path);
    if (!rel) return gp__store_fail(err, GP_EINVAL, "store: bad path %s", path ? path : "");
    if (!s->writable) return gp__store_fail(err, GP_EINVAL, "store: the store is read-only");
    char leaf[NAME_MAX + 1], shown[PATH_MAX + 512];
    snprintf(shown, sizeof shown, "%s/%s", s->dir, rel);
    if (abs && (size_t)snprintf(abs, size, "%s", shown) >= size)
        return gp__store_fail(err, GP_EINVAL, "store: path too long: %s", shown);
    int dfd = walk(s, rel, 1, leaf, err);
    if (dfd < 0) return GP_ESTORE;
    enum gp_status st = GP_OK;
    if (mkdirat(dfd, leaf, 0755) != 0 && errno != EEXIST)
        st = gp__store_fail(err, GP_EIO, "store: cannot create %s: %s", shown, strerror(errno));
    int fd = st == GP_OK ? gp__store_opendir_at(dfd, leaf, shown, err) : -1;
    if (st == GP_OK && fd < 0) st = GP_ESTORE;
    if (fd >= 0) close(fd);
    close(dfd);
    return st;
}

int gp_store_open_file(struct gp_store *s, const char *path, int flags, unsigned mode,
                       struct gp_store_err *err)
{
    const char *rel = rel_of(s, path);
    if (!rel) return gp__store_fail(err, GP_EINVAL, "store: bad path %s", path ? path : ""), -1;
    char leaf[NAME_MAX + 1], shown[PATH_MAX + 512];
    snprintf(shown, sizeof shown, "%s/%s", s->dir, rel);
    int dfd = walk(s, rel, 0, leaf, err);
    if (dfd < 0) return -1;
    int fd = gp__store_openfile_at(dfd, leaf, flags, mode, shown, err);
    int e = errno;
    close(dfd);
    errno = e;
    return fd;
}

/* Remove name in dirfd: a file or link with unlinkat (a link goes, its target stays), a
 * directory after its entries. Returns 0, or -1 with errno. */
static int remove_at(int dirfd, const char *name, int depth);

int gp__store_empty_fd(int fd, int depth)
{
    int dup = openat(fd, ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC); /* its own offset */
    DIR *d = dup >= 0 ? fdopendir(dup) : NULL;
    if (!d) {
        if (dup >= 0) close(dup);
        return -1;
    }
    int rc = 0, removed;
    do { /* removing while reading may skip entries: read again until a pass removes nothing */
        removed = 0;
        rewinddir(d);
        struct dirent *e;
        while ((e = readdir(d))) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
            if (remove_at(fd, e->d_name, depth) == 0)
                removed = 1;
            else
                rc = -1;
        }
    } while (removed && rc == 0);
    closedir(d);
    return rc;
}

static int remove_at(int dirfd, const char *name, int depth)
{
    if (unlinkat(dirfd, name, 0) == 0) return 0;
    if (errno == ENOENT) return 0;
    if (errno != EISDIR && errno != EPERM) return -1;
    if (depth >= GP_RM_MAX_DEPTH) {
        errno = ELOOP;
        return -1;
    }
    int fd = openat(dirfd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) return -1; /* replaced by a link meanwhile: left for the next removal */
    gp__store_empty_fd(fd, depth + 1);
    close(fd);
    if (unlinkat(dirfd, name, AT_REMOVEDIR) == 0 || errno == ENOENT) return 0;
    return -1;
}

enum gp_status gp_store_remove(struct gp_store *s, const char *path, struct gp_store_err *err)
{
    const char *rel = rel_of(s, path);
    if (!rel) return gp__store_fail(err, GP_EINVAL, "store: bad path %s", path ? path : "");
    if (!s->writable) return gp__store_fail(err, GP_EINVAL, "store: the store is read-only");
    char leaf[NAME_MAX + 1];
    struct gp_store_err e2;
    int dfd = walk(s, rel, 0, leaf, &e2);
    if (dfd < 0) {
        if (errno == ENOENT) return GP_OK; /* nothing to remove */
        if (err) *err = e2;
        return GP_ESTORE;
    }
    int rc = remove_at(dfd, leaf, 0);
    int e = errno;
    close(dfd);
    if (rc != 0)
        return gp__store_fail(err, GP_EIO, "store: cannot remove %s/%s: %s", s->dir, rel,
                              strerror(e));
    return GP_OK;
}
