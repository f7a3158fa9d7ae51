/*
 * plugin_search.c: the stage search path (options, GRANPIPE_STAGE_PATH, build tree, install
 * tree) and the safety check of library files and their directories.
 */
#include "plugins_int.h"

#include <errno.h>
#include <libgen.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static int unsafe_stat(const char *what, const char *path, const struct stat *st, char *err,
                       size_t n)
{
    uid_t me = getuid();
    if (st->st_uid != me && st->st_uid != 0) {
        gp__fmt(err, n, "refusing %s '%s': it is owned by uid %u, not by you (uid %u) or root",
                what, path, (unsigned)st->st_uid, (unsigned)me);
        return -1;
    }
    if (st->st_mode & (S_IWGRP | S_IWOTH)) {
        gp__fmt(err, n, "refusing %s '%s': it is %s-writable (chmod go-w '%s')", what, path,
                st->st_mode & S_IWOTH ? "world" : "group", path);
        return -1;
    }
    return 0;
}

int gp__check_file_safety(const char *path, char *err, size_t n)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        gp__fmt(err, n, "cannot stat stage library '%s': %s", path, strerror(errno));
        return -1;
    }
    if (!S_ISREG(st.st_mode)) {
        gp__fmt(err, n, "stage library '%s' is not a regular file", path);
        return -1;
    }
    if (unsafe_stat("stage library", path, &st, err, n)) return -1;
    char copy[PATH_MAX];
    snprintf(copy, sizeof copy, "%s", path);
    const char *dir = dirname(copy);
    if (stat(dir, &st) != 0) {
        gp__fmt(err, n, "cannot stat stage directory '%s': %s", dir, strerror(errno));
        return -1;
    }
    return unsafe_stat("stage directory", dir, &st, err, n);
}
