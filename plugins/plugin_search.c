/*
 * plugin_search.c: the trust rules for stage libraries: resolving a library (symlinks included),
 * opening its directory and the file in it once, and checking what was opened (owner, mode), so
 * that the file checked is the file loaded.
 */
#include "plugins_int.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Owner and mode rules shared by files and directories: owned by the effective user or root,
 * not group- or world-writable (a sticky bit does not make a writable directory acceptable). */
static int unsafe(const struct stat *st, const char *path, int is_dir, char *why, size_t n)
{
    uid_t me = geteuid();
    if (st->st_uid != me && st->st_uid != 0) {
        gp__fmt(why, n, "%s%sowned by uid %u, not by you (uid %u) or root", path,
                is_dir ? "is in a directory " : "is ", (unsigned)st->st_uid, (unsigned)me);
        return -1;
    }
    if (st->st_mode & (S_IWGRP | S_IWOTH)) {
        const char *who = st->st_mode & S_IWOTH ? "world" : "group";
        gp__fmt(why, n, "%s is %s%s-writable%s", path, is_dir ? "in a " : "", who,
                is_dir ? " directory" : "");
        return -1;
    }
    return 0;
}

int gp__library_open_fd(const char *path, char *real, size_t real_size, char *why, size_t n)
{
    char resolved[PATH_MAX];
    if (!realpath(path, resolved)) {
        gp__fmt(why, n, "cannot resolve %s: %s", path, strerror(errno));
        return -1;
    }
    snprintf(real, real_size, "%s", resolved);
    char *slash = strrchr(resolved, '/'); /* realpath gives an absolute path */
    const char *base = slash + 1;
    *slash = '\0';
    const char *dir = resolved[0] ? resolved : "/";
    int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    struct stat st;
    if (dfd < 0 || fstat(dfd, &st) != 0) {
        gp__fmt(why, n, "cannot open the directory of %s: %s", real, strerror(errno));
        if (dfd >= 0) close(dfd);
        return -1;
    }
    if (unsafe(&st, real, 1, why, n)) {
        close(dfd);
        return -1;
    }
    /* The file in the directory just checked, not whatever the name points to by then. */
    int fd = openat(dfd, base, O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
    int e = errno;
    close(dfd);
    if (fd < 0) {
        gp__fmt(why, n, "cannot open %s: %s", real,
                e == ELOOP ? "it was replaced by a symbolic link" : strerror(e));
        return -1;
    }
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        gp__fmt(why, n, "%s is not a regular file", real);
        close(fd);
        return -1;
    }
    if (unsafe(&st, real, 0, why, n)) {
        close(fd);
        return -1;
    }
    return fd;
}
