/* test_store_links.c: the store never follows a symbolic link out of itself. A link in place of
 * any of its files or directories is refused with a message naming it, and the files outside
 * that the link points to are left exactly as they were; gp_store_mkdir/open_file/remove never
 * go through a link; gc leaves a linked objects/xx alone; an empty store.db is refused unless
 * GP_STORE_INIT_EMPTY. */
#include "gp_test.h"
#include "store_test_util.h"

#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define REFUSAL "is a symbolic link; a store never follows links out of itself"

/* A victim directory outside the store: victim/keep and victim/sub/deep. */
static void make_victim(const char *v)
{
    char p[4096];
    mkdir(v, 0755);
    snprintf(p, sizeof p, "%s/keep", v);
    st_write(p, "keep me", 7);
    snprintf(p, sizeof p, "%s/sub", v);
    mkdir(p, 0755);
    snprintf(p, sizeof p, "%s/sub/deep", v);
    st_write(p, "deep", 4);
}

/* The victim is intact: both files with their content, nothing else in it. */
static int victim_intact(const char *v)
{
    char p[4096], buf[16] = {0};
    snprintf(p, sizeof p, "%s/keep", v);
    FILE *f = fopen(p, "r");
    if (!f) return 0;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    if (n != 7 || memcmp(buf, "keep me", 7) != 0) return 0;
    struct stat sb;
    snprintf(p, sizeof p, "%s/sub/deep", v);
    if (stat(p, &sb) != 0 || sb.st_size != 4) return 0;
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "test $(find '%s' | wc -l) -eq 4", v);
    return system(cmd) == 0;
}

/* Replace dir/name (a store's file or directory) by a link to target; 0 on success. */
static int plant(const char *dir, const char *name, const char *target)
{
    char p[4096], cmd[8400];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", p);
    if (system(cmd) != 0) return -1;
    return symlink(target, p);
}

/* A new store in dir; GP_OK on success. */
static enum gp_status make_store(const char *dir)
{
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    enum gp_status st = gp_store_open(dir, GP_STORE_WRITE, &s, &err);
    gp_store_close(s);
    return st;
}

GP_TEST(open_refuses_every_linked_part)
{
    static const char *const parts[] = {"tmp",          "objects",      "logs",
                                        "scratch",      "lock",         "store.db",
                                        "store.db-wal", "store.db-shm", "store.db-journal"};
    char *base = st_tmpdir("links-open");
    for (size_t i = 0; i < sizeof parts / sizeof parts[0]; i++) {
        char dir[1024], victim[1024], target[4200], want[4300];
        snprintf(dir, sizeof dir, "%s/s%zu", base, i);
        snprintf(victim, sizeof victim, "%s/v%zu", base, i);
        GP_ASSERT_EQ_INT(make_store(dir), GP_OK);
        make_victim(victim);
        /* a directory part points to the victim directory, a file part to a file in it */
        int is_dir = i < 4;
        snprintf(target, sizeof target, "%s%s", victim, is_dir ? "" : "/keep");
        GP_ASSERT_EQ_INT(plant(dir, parts[i], target), 0);
        snprintf(want, sizeof want, "%s/%s " REFUSAL, dir, parts[i]);
        for (unsigned mode = 0; mode < 2; mode++) {
            struct gp_store *s = NULL;
            struct gp_store_err err = {{0}};
            enum gp_status st =
                gp_store_open(dir, mode ? GP_STORE_WRITE : GP_STORE_READ_ONLY, &s, &err);
            if (mode == 0 && !strcmp(parts[i], "lock")) { /* readers never open the lock */
                GP_ASSERT_EQ_INT(st, GP_OK);
                gp_store_close(s);
                continue;
            }
            GP_ASSERT_MSG(st == GP_ESTORE, "%s as a link: open (mode %u) gave %d: %s", parts[i],
                          mode, (int)st, err.msg);
            GP_ASSERT_CONTAINS(err.msg, want);
        }
        GP_ASSERT_MSG(victim_intact(victim), "%s as a link: the victim changed", parts[i]);
    }
    st_rmrf(base);
    free(base);
}

GP_TEST(paths_inside_never_follow_links)
{
    char *base = st_tmpdir("links-paths");
    char dir[1024], victim[1024], p[4200];
    snprintf(dir, sizeof dir, "%s/store", base);
    snprintf(victim, sizeof victim, "%s/victim", base);
    make_victim(victim);
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);

    /* mkdir: a real directory (and its parents) is made or accepted, a link refused */
    char abs[4096];
    GP_ASSERT_EQ_INT(gp_store_mkdir(s, "scratch/k1/a/b", abs, sizeof abs, &err), GP_OK);
    snprintf(p, sizeof p, "%s/scratch/k1/a/b", dir);
    GP_ASSERT_STREQ(abs, p);
    GP_ASSERT_EQ_INT(gp_store_mkdir(s, p, NULL, 0, &err), GP_OK); /* absolute, existing */
    snprintf(p, sizeof p, "%s/scratch/k2", dir);
    GP_ASSERT_EQ_INT(symlink(victim, p), 0);
    GP_ASSERT_EQ_INT(gp_store_mkdir(s, "scratch/k2", NULL, 0, &err), GP_ESTORE);
    GP_ASSERT_CONTAINS(err.msg, REFUSAL);
    GP_ASSERT_CONTAINS(err.msg, "scratch/k2");
    GP_ASSERT_EQ_INT(gp_store_mkdir(s, "scratch/k2/x", NULL, 0, &err), GP_ESTORE);
    GP_ASSERT_CONTAINS(err.msg, REFUSAL);

    /* paths that leave the store are not paths inside it */
    GP_ASSERT_EQ_INT(gp_store_mkdir(s, "scratch/../../x", NULL, 0, &err), GP_EINVAL);
    GP_ASSERT_EQ_INT(gp_store_mkdir(s, victim, NULL, 0, &err), GP_EINVAL);
    GP_ASSERT_EQ_INT(gp_store_remove(s, "", &err), GP_EINVAL);
    GP_ASSERT_EQ_INT(gp_store_remove(s, "tmp//x", &err), GP_EINVAL);

    /* open_file: a link (also a dangling one, with O_CREAT) and a FIFO are refused */
    snprintf(p, sizeof p, "%s/logs/k.log", dir);
    char target[4200];
    snprintf(target, sizeof target, "%s/keep", victim);
    GP_ASSERT_EQ_INT(symlink(target, p), 0);
    GP_ASSERT_EQ_INT(gp_store_open_file(s, "logs/k.log", O_WRONLY | O_APPEND, 0, &err), -1);
    GP_ASSERT_CONTAINS(err.msg, REFUSAL);
    snprintf(p, sizeof p, "%s/logs/new.log", dir);
    snprintf(target, sizeof target, "%s/created-outside", victim);
    GP_ASSERT_EQ_INT(symlink(target, p), 0);
    GP_ASSERT_EQ_INT(gp_store_open_file(s, p, O_WRONLY | O_CREAT, 0644, &err), -1);
    GP_ASSERT_CONTAINS(err.msg, REFUSAL);
    snprintf(p, sizeof p, "%s/logs/fifo.log", dir);
    GP_ASSERT_EQ_INT(mkfifo(p, 0644), 0);
    GP_ASSERT_EQ_INT(gp_store_open_file(s, "logs/fifo.log", O_WRONLY | O_CREAT, 0644, &err), -1);
    GP_ASSERT_CONTAINS(err.msg, "is not a regular file");
    int fd = gp_store_open_file(s, "logs/ok.log", O_WRONLY | O_CREAT | O_APPEND, 0644, &err);
    GP_ASSERT_MSG(fd >= 0, "%s", err.msg);
    GP_ASSERT_EQ_INT((int)write(fd, "x", 1), 1);
    close(fd);

    /* remove: a tree holding links to the victim (top, nested, a linked directory) goes, the
     * victim stays; a link itself is removed, never its target */
    GP_ASSERT_EQ_INT(gp_store_mkdir(s, "tmp/t/d/e", NULL, 0, &err), GP_OK);
    snprintf(p, sizeof p, "%s/tmp/t/dirlink", dir);
    GP_ASSERT_EQ_INT(symlink(victim, p), 0);
    snprintf(p, sizeof p, "%s/tmp/t/d/e/filelink", dir);
    GP_ASSERT_EQ_INT(symlink(target, p), 0);
    snprintf(p, sizeof p, "%s/tmp/t/d/file", dir);
    GP_ASSERT_EQ_INT(st_write(p, "f", 1), 0);
    GP_ASSERT_EQ_INT(gp_store_remove(s, "tmp/t", &err), GP_OK);
    snprintf(p, sizeof p, "%s/tmp/t", dir);
    struct stat sb;
    GP_ASSERT_MSG(lstat(p, &sb) != 0, "tmp/t was not removed");
    GP_ASSERT_EQ_INT(gp_store_remove(s, "scratch/k2", &err), GP_OK); /* the link */
    snprintf(p, sizeof p, "%s/scratch/k2", dir);
    GP_ASSERT_MSG(lstat(p, &sb) != 0, "the link scratch/k2 was not removed");
    GP_ASSERT_EQ_INT(gp_store_remove(s, "scratch/missing", &err), GP_OK);
    GP_ASSERT_MSG(victim_intact(victim), "the victim changed");

    /* a WRITE open empties tmp/ the same way */
    GP_ASSERT_EQ_INT(gp_store_mkdir(s, "tmp/u/v", NULL, 0, &err), GP_OK);
    snprintf(p, sizeof p, "%s/tmp/u/v/link", dir);
    GP_ASSERT_EQ_INT(symlink(victim, p), 0);
    snprintf(p, sizeof p, "%s/tmp/link", dir);
    GP_ASSERT_EQ_INT(symlink(victim, p), 0);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    gp_store_close(s);
    snprintf(p, sizeof p, "%s/tmp/u", dir);
    GP_ASSERT_MSG(lstat(p, &sb) != 0, "tmp/ was not emptied");
    GP_ASSERT_MSG(victim_intact(victim), "emptying tmp/ changed the victim");
    st_rmrf(base);
    free(base);
}

GP_TEST(objects_never_go_through_links)
{
    char *base = st_tmpdir("links-objects");
    char dir[1024], victim[1024], p[4200];
    snprintf(dir, sizeof dir, "%s/store", base);
    snprintf(victim, sizeof victim, "%s/victim", base);
    make_victim(victim);
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    char hex[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "a", "\"alpha\"", hex), 0);
    char xx[3] = {hex[0], hex[1], 0};
    char rel[16];
    snprintf(rel, sizeof rel, "objects/%s", xx);
    GP_ASSERT_EQ_INT(gp_store_remove(s, rel, &err), GP_OK);
    GP_ASSERT_EQ_INT(plant(dir, rel, victim), 0);
    /* the object behind the link is not found, and storing it again is refused */
    GP_ASSERT(gp_store_object_check(s, hex, 7, 0, &err) != GP_OK);
    GP_ASSERT_CONTAINS(err.msg, REFUSAL);
    GP_ASSERT(st_put_text(s, "a", "\"alpha\"", hex) != 0);
    /* gc finds nothing through the link and removes nothing there */
    struct gp_store_gc_report rep = {0};
    GP_ASSERT_EQ_INT(gp_store_gc(s, NULL, NULL, NULL, &rep, &err), GP_OK);
    GP_ASSERT_MSG(victim_intact(victim), "objects/%s as a link: the victim changed", xx);

    /* an output that is a link is not stored (its target would be chmod'ed and linked in) */
    snprintf(p, sizeof p, "%s/tmp/out.json", dir);
    char target[4200];
    snprintf(target, sizeof target, "%s/keep", victim);
    GP_ASSERT_EQ_INT(symlink(target, p), 0);
    uint64_t size = 0;
    GP_ASSERT(gp_store_object_put(s, p, NULL, hex, &size, &err) != GP_OK);
    snprintf(p, sizeof p, "%s/keep", victim);
    struct stat sb;
    GP_ASSERT_EQ_INT(stat(p, &sb), 0);
    GP_ASSERT_MSG((sb.st_mode & 0777) == 0644, "the link's target was chmod'ed to %o",
                  (unsigned)(sb.st_mode & 0777));
    gp_store_close(s);
    GP_ASSERT_MSG(victim_intact(victim), "the victim changed");
    st_rmrf(base);
    free(base);
}

/* The cache pass's check (objects/xx opened once per snapshot) gives what the single check
 * gives: an object found, a size that differs, an object missing, an objects/xx that is a link
 * (refused, never followed). */
GP_TEST(cache_checks_match_single_checks)
{
    char *base = st_tmpdir("links-cache");
    char dir[1024], victim[1024];
    snprintf(dir, sizeof dir, "%s/store", base);
    snprintf(victim, sizeof victim, "%s/victim", base);
    make_victim(victim);
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}}, err2 = {{0}};
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    char a_hex[65], b_hex[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "a", "\"alpha\"", a_hex), 0);
    GP_ASSERT_EQ_INT(st_put_text(s, "b", "\"beta\"", b_hex), 0);
    GP_ASSERT(a_hex[0] != b_hex[0] || a_hex[1] != b_hex[1]); /* two objects/xx */
    char rel[16];
    snprintf(rel, sizeof rel, "objects/%c%c", b_hex[0], b_hex[1]);
    GP_ASSERT_EQ_INT(gp_store_remove(s, rel, &err), GP_OK);
    GP_ASSERT_EQ_INT(plant(dir, rel, victim), 0);
    struct gp_store_cache *c = NULL;
    GP_ASSERT_EQ_INT(gp_store_cache_load(s, &c, &err), GP_OK);
    struct gp_store_artifact arts[4];
    memset(arts, 0, sizeof arts);
    memcpy(arts[0].sha256, a_hex, 65), arts[0].size = 7; /* present */
    memcpy(arts[1].sha256, a_hex, 65), arts[1].size = 8; /* another size */
    memcpy(arts[2].sha256, a_hex, 65), arts[2].size = 7;
    arts[2].sha256[63] = arts[2].sha256[63] == '0' ? '1' : '0'; /* same objects/xx, missing */
    memcpy(arts[3].sha256, b_hex, 65), arts[3].size = 6;        /* behind the link */
    enum gp_status want[4] = {GP_OK, GP_EFORMAT, GP_ENOTFOUND, GP_ESTORE};
    for (int round = 0; round < 2; round++) /* the second round uses the opened directories */
        for (size_t i = 0; i < 4; i++) {
            enum gp_status one = gp_store_artifact_check(s, &arts[i], 0, &err);
            enum gp_status got = gp_store_cache_artifact_check(c, s, &arts[i], 0, &err2);
            GP_ASSERT_MSG(one == want[i] || (i == 3 && one != GP_OK),
                          "artifact %zu: single check gave %d: %s", i, (int)one, err.msg);
            GP_ASSERT_MSG(got == one, "artifact %zu: cache check gave %d (%s), single %d (%s)", i,
                          (int)got, err2.msg, (int)one, err.msg);
            GP_ASSERT_MSG(!strcmp(err.msg, err2.msg) || one == GP_OK, "artifact %zu: '%s' vs '%s'",
                          i, err2.msg, err.msg);
        }
    GP_ASSERT_CONTAINS(err2.msg, REFUSAL);
    gp_store_cache_free(c);
    gp_store_close(s);
    GP_ASSERT_MSG(victim_intact(victim), "the victim changed");
    st_rmrf(base);
    free(base);
}

GP_TEST(empty_store_db_is_refused_unless_init_empty)
{
    char *dir = st_tmpdir("links-empty");
    GP_ASSERT_EQ_INT(make_store(dir), GP_OK);
    char p[4200];
    snprintf(p, sizeof p, "%s/store.db", dir);
    GP_ASSERT_EQ_INT(truncate(p, 0), 0);
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_ESTORE);
    GP_ASSERT_CONTAINS(err.msg, "is empty (0 bytes)");
    GP_ASSERT_CONTAINS(err.msg, "store init --force");
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_READ_ONLY, &s, &err), GP_ESTORE);
    GP_ASSERT_CONTAINS(err.msg, "is empty (0 bytes)");
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_READ_ONLY | GP_STORE_INIT_EMPTY, &s, &err),
                     GP_ESTORE);
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE | GP_STORE_INIT_EMPTY, &s, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_schema_version(s), GP_STORE_SCHEMA_VERSION);
    st_append(s, "r", "run_started", NULL, "{\"pipeline\": \"x\"}");
    gp_store_close(s);
    /* INIT_EMPTY never replaces a store that has a history */
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE | GP_STORE_INIT_EMPTY, &s, &err), GP_OK);
    gp_store_close(s);
    GP_ASSERT_EQ_INT((int)st_sql_int(dir, "SELECT count(*) FROM events"), 1);
    st_rmrf(dir);
    free(dir);
}

GP_TEST_MAIN(open_refuses_every_linked_part, paths_inside_never_follow_links,
             objects_never_go_through_links, empty_store_db_is_refused_unless_init_empty,
             cache_checks_match_single_checks)
