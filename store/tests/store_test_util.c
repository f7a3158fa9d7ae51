/* store_test_util.c: helpers shared by the store tests (see store_test_util.h). */
#define _XOPEN_SOURCE 700 /* nftw */
#include "store_test_util.h"

#include <errno.h>
#include <ftw.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

char *st_tmpdir(const char *tag)
{
    const char *base = getenv("TMPDIR");
    char buf[512];
    snprintf(buf, sizeof buf, "%s/gpstore-%s-XXXXXX", base && *base ? base : "/tmp", tag);
    if (!mkdtemp(buf)) {
        perror("mkdtemp");
        exit(2);
    }
    return strdup(buf);
}

static int rm_one(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
    return remove(p);
}

void st_rmrf(const char *path)
{
    nftw(path, rm_one, 16, FTW_DEPTH | FTW_PHYS);
}

int st_write(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    if (!f) return -1;
    size_t n = fwrite(data, 1, len, f);
    return fclose(f) == 0 && n == len ? 0 : -1;
}

double st_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

long long st_sql_int(const char *dir, const char *sql)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/store.db", dir);
    sqlite3 *db = NULL;
    long long v = -1;
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK) {
        sqlite3_stmt *q = NULL;
        if (sqlite3_prepare_v2(db, sql, -1, &q, NULL) == SQLITE_OK && sqlite3_step(q) == SQLITE_ROW)
            v = sqlite3_column_int64(q, 0);
        else
            fprintf(stderr, "st_sql_int(%s): %s\n", sql, sqlite3_errmsg(db));
        sqlite3_finalize(q);
    }
    sqlite3_close(db);
    return v;
}

int st_sql_exec(const char *dir, const char *sql)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/store.db", dir);
    sqlite3 *db = NULL;
    int rc = sqlite3_open(path, &db);
    if (rc == SQLITE_OK) rc = sqlite3_exec(db, sql, NULL, NULL, NULL);
    sqlite3_close(db);
    return rc;
}

int st_put_text(struct gp_store *s, const char *name, const char *text, char hex[65])
{
    char path[1024];
    if (gp_store_tmp_path(s, name, path, sizeof path) != GP_OK) return -1;
    if (st_write(path, text, strlen(text)) != 0) return -1;
    struct gp_store_err err;
    if (gp_store_object_put(s, path, "json", hex, NULL, &err) != GP_OK) {
        fprintf(stderr, "%s\n", err.msg);
        return -1;
    }
    return 0;
}

void st_append(struct gp_store *s, const char *run, const char *kind, const char *key,
               const char *payload)
{
    struct gp_store_err err;
    if (gp_store_append(s, run, kind, key, payload, NULL, &err) != GP_OK) {
        fprintf(stderr, "append %s %s: %s\n", kind, key ? key : "-", err.msg);
        exit(2);
    }
}

char *st_planned(const char *stage, const char *label, double rho, const char *input)
{
    char *buf = malloc(2048);
    char inputs[256] = "{}";
    if (input) snprintf(inputs, sizeof inputs, "{\"species\": [\"%s\"]}", input);
    snprintf(buf, 2048,
             "{\"stage\": \"%s\", \"stage_version\": \"1.0\", \"node\": \"sim\", "
             "\"label\": \"%s\", \"preimage\": {\"schema\": 1, \"stage\": \"%s\", "
             "\"params\": {\"R_rho\": %.17g, \"n\": 100, \"mode\": \"mixed\"}}, "
             "\"params\": {\"R_rho\": {\"type\": \"double\", \"value\": %.17g, \"hashed\": true}, "
             "\"n\": {\"type\": \"int\", \"value\": 100, \"hashed\": true}, "
             "\"periodic\": {\"type\": \"bool\", \"value\": true, \"hashed\": true}, "
             "\"mode\": {\"type\": \"enum\", \"value\": \"mixed\", \"hashed\": true}, "
             "\"radii\": {\"type\": \"list\", \"value\": [0.1, 0.2], \"hashed\": true}, "
             "\"threads\": {\"type\": \"int\", \"value\": 4, \"hashed\": false}}, "
             "\"sweep\": {\"R_rho\": %.17g}, \"inputs\": %s}",
             stage, label, stage, rho, rho, rho, inputs);
    return buf;
}

void st_succeed(struct gp_store *s, const char *run, const char *key, const char *hex, size_t size)
{
    char ok[512];
    snprintf(ok, sizeof ok,
             "{\"artifacts\": [{\"port\": \"out\", \"sha256\": \"%s\", \"size\": %zu, "
             "\"format\": \"json\"}], \"metrics\": [], \"wall_s\": 0.1}",
             hex, size);
    char *p = st_planned("bin", key, 1.0, NULL);
    st_append(s, run, "task_planned", key, p);
    free(p);
    st_append(s, run, "task_started", key, "{\"attempt\": 1}");
    st_append(s, run, "task_succeeded", key, ok);
}
