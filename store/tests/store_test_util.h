/* store_test_util.h: helpers shared by the store tests: scratch directories, files, a sample
 * event history, and plain-SQL helpers on a connection of their own. */
#ifndef STORE_TEST_UTIL_H
#define STORE_TEST_UTIL_H

#include "gp_store.h"

#include <stddef.h>
#include <stdint.h>

/* A new empty directory under $TMPDIR (or /tmp); returns a static-lifetime malloc'd path. */
char *st_tmpdir(const char *tag);
/* rm -rf path */
void st_rmrf(const char *path);
/* Write len bytes to path; 0 on success. */
int st_write(const char *path, const void *data, size_t len);
/* Seconds on a monotonic clock. */
double st_now(void);
/* One integer from SQL on a plain read-only sqlite3 connection to dir/store.db (-1 on error). */
long long st_sql_int(const char *dir, const char *sql);
/* Run SQL on a plain read-write sqlite3 connection to dir/store.db, creating the file if there is
 * none; the SQLite result code. */
int st_sql_exec(const char *dir, const char *sql);
/* Put `text` as an object through tmp/; hex receives its name. 0 on success. */
int st_put_text(struct gp_store *s, const char *name, const char *text, char hex[65]);
/* Append, aborting the test program with a message on failure. */
void st_append(struct gp_store *s, const char *run, const char *kind, const char *key,
               const char *payload);
/* A planned payload for a "sim" task with R_rho = rho and input keys (NULL: none). */
char *st_planned(const char *stage, const char *label, double rho, const char *input);
/* Plan, start and succeed task key (stage "bin") in run, with one artifact `out` (hex, size). */
void st_succeed(struct gp_store *s, const char *run, const char *key, const char *hex, size_t size);

#endif
