/*
 * store_query.c: read-only SQL for users (`granpipe query`, `results`, `status`): the authorizer
 * that refuses anything but reading, the row callback API, the table / CSV / JSON printers, and
 * the time and temporary-memory limits of `granpipe query`.
 */
#include "store_int.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#define GP_VIEWS_HINT                                                                              \
    "use SELECT over the views tasks, params, metrics, lineage, runs, artifacts, events"

/* Pragmas that only read, allowed without an argument (a bare query). */
static const char *const read_pragmas[] = {
    "user_version",    "schema_version", "application_id", "journal_mode", "page_size",
    "page_count",      "freelist_count", "encoding",       "table_list",   "database_list",
    "compile_options", "collation_list", "function_list",  "pragma_list",  "foreign_keys",
    "integrity_check", "quick_check",    "data_version",   NULL,
};
/* Pragmas whose argument names what to read: table_info(tasks). */
static const char *const arg_pragmas[] = {
    "table_info",       "table_xinfo",     "index_list",  "index_info", "index_xinfo",
    "foreign_key_list", "integrity_check", "quick_check", NULL,
};
/* Functions that reach outside the database. */
static const char *const bad_functions[] = {
    "load_extension", "readfile", "writefile", "edit", "fts3_tokenizer", "zipfile", NULL,
};

static int in_list(const char *const *list, const char *name)
{
    for (; name && *list; list++)
        if (!strcasecmp(*list, name)) return 1;
    return 0;
}

static const char *action_name(int action)
{
    switch (action) {
    case SQLITE_INSERT:
        return "INSERT";
    case SQLITE_UPDATE:
        return "UPDATE";
    case SQLITE_DELETE:
        return "DELETE";
    case SQLITE_CREATE_INDEX:
    case SQLITE_CREATE_TEMP_INDEX:
        return "CREATE INDEX";
    case SQLITE_CREATE_TABLE:
    case SQLITE_CREATE_TEMP_TABLE:
        return "CREATE TABLE";
    case SQLITE_CREATE_TRIGGER:
    case SQLITE_CREATE_TEMP_TRIGGER:
        return "CREATE TRIGGER";
    case SQLITE_CREATE_VIEW:
    case SQLITE_CREATE_TEMP_VIEW:
        return "CREATE VIEW";
    case SQLITE_CREATE_VTABLE:
        return "CREATE VIRTUAL TABLE";
    case SQLITE_DROP_INDEX:
    case SQLITE_DROP_TEMP_INDEX:
        return "DROP INDEX";
    case SQLITE_DROP_TABLE:
    case SQLITE_DROP_TEMP_TABLE:
        return "DROP TABLE";
    case SQLITE_DROP_TRIGGER:
    case SQLITE_DROP_TEMP_TRIGGER:
        return "DROP TRIGGER";
    case SQLITE_DROP_VIEW:
    case SQLITE_DROP_TEMP_VIEW:
        return "DROP VIEW";
    case SQLITE_DROP_VTABLE:
        return "DROP VIRTUAL TABLE";
    case SQLITE_ALTER_TABLE:
        return "ALTER TABLE";
    case SQLITE_ATTACH:
        return "ATTACH";
    case SQLITE_DETACH:
        return "DETACH";
    case SQLITE_TRANSACTION:
        return "transaction control (BEGIN/COMMIT/ROLLBACK)";
    case SQLITE_SAVEPOINT:
        return "SAVEPOINT";
    case SQLITE_ANALYZE:
        return "ANALYZE";
    case SQLITE_REINDEX:
        return "REINDEX";
    default:
        return "this statement";
    }
}

static int authorize(void *ctx, int action, const char *a1, const char *a2, const char *db,
                     const char *trigger)
{
    struct gp_store_auth *auth = ctx;
    char what[sizeof auth->refused];
    switch (action) {
    case SQLITE_SELECT:
    case SQLITE_READ:
    case SQLITE_RECURSIVE:
        return SQLITE_OK;
    case SQLITE_FUNCTION:
        if (!in_list(bad_functions, a2)) return SQLITE_OK;
        snprintf(what, sizeof what, "the function %s()", a2);
        break;
    case SQLITE_PRAGMA:
        if (!a2 && in_list(read_pragmas, a1)) return SQLITE_OK;
        if (a2 && in_list(arg_pragmas, a1)) return SQLITE_OK;
        snprintf(what, sizeof what, "PRAGMA %s%s%s", a1 ? a1 : "", a2 ? "=" : "", a2 ? a2 : "");
        break;
    case SQLITE_INSERT:
    case SQLITE_UPDATE:
    case SQLITE_DELETE:
        /* CREATE/DROP/ALTER first ask to write the schema table: name the statement instead */
        if (a1 && (!strcmp(a1, "sqlite_master") || !strcmp(a1, "sqlite_temp_master") ||
                   !strcmp(a1, "sqlite_schema") || !strcmp(a1, "sqlite_temp_schema"))) {
            snprintf(what, sizeof what, "@schema");
            break;
        }
        /* fall through */
    default:
        snprintf(what, sizeof what, "%s", action_name(action));
    }
    if (!auth->refused[0]) memcpy(auth->refused, what, sizeof what); /* the first refusal */
    return SQLITE_DENY;
}

void gp__store_authorizer_install(sqlite3 *db, struct gp_store_auth *auth)
{
    sqlite3_set_authorizer(db, auth ? authorize : NULL, auth);
    /* no ATTACH even if the authorizer were bypassed */
    sqlite3_limit(db, SQLITE_LIMIT_ATTACHED, auth ? 0 : 10);
}

/* The statement's first word, upper-cased (two for CREATE, DROP and ALTER: "DROP TABLE"), for
 * messages about statements the authorizer does not name (VACUUM, schema changes). */
static void first_words(const char *sql, char *out, size_t size)
{
    size_t n = 0;
    for (int w = 0; w < 2; w++) {
        while (*sql && isspace((unsigned char)*sql)) sql++;
        if (w == 1 && strncmp(out, "CREATE", 6) && strncmp(out, "DROP", 4) &&
            strncmp(out, "ALTER", 5))
            break;
        if (w == 1 && n + 1 < size) out[n++] = ' ';
        while (*sql && !isspace((unsigned char)*sql) && *sql != ';' && *sql != '(' && n + 1 < size)
            out[n++] = (char)toupper((unsigned char)*sql++);
        out[n] = '\0';
    }
    out[n] = '\0';
}

struct rowbuf {
    int n;
    const char **names;
    char **text;
    enum gp_store_value_type *type;
    int64_t *ival;
    double *rval;
};

static void rowbuf_free(struct rowbuf *r)
{
    if (r->text)
        for (int i = 0; i < r->n; i++) free(r->text[i]);
    free(r->names);
    free(r->text);
    free(r->type);
    free(r->ival);
    free(r->rval);
    memset(r, 0, sizeof *r);
}

static int rowbuf_init(struct rowbuf *r, sqlite3_stmt *q)
{
    memset(r, 0, sizeof *r);
    r->n = sqlite3_column_count(q);
    size_t n = (size_t)r->n + 1;
    r->names = calloc(n, sizeof *r->names);
    r->text = calloc(n, sizeof *r->text);
    r->type = calloc(n, sizeof *r->type);
    r->ival = calloc(n, sizeof *r->ival);
    r->rval = calloc(n, sizeof *r->rval);
    if (!r->names || !r->text || !r->type || !r->ival || !r->rval) return -1;
    for (int i = 0; i < r->n; i++) r->names[i] = sqlite3_column_name(q, i);
    return 0;
}

static int rowbuf_fill(struct rowbuf *r, sqlite3_stmt *q)
{
    for (int i = 0; i < r->n; i++) {
        free(r->text[i]);
        r->text[i] = NULL;
        r->ival[i] = 0;
        r->rval[i] = 0;
        char num[48];
        switch (sqlite3_column_type(q, i)) {
        case SQLITE_NULL:
            r->type[i] = GP_STORE_NULL;
            continue;
        case SQLITE_INTEGER:
            r->type[i] = GP_STORE_INT;
            r->ival[i] = sqlite3_column_int64(q, i);
            r->rval[i] = (double)r->ival[i];
            snprintf(num, sizeof num, "%lld", (long long)r->ival[i]);
            r->text[i] = strdup(num);
            break;
        case SQLITE_FLOAT:
            r->type[i] = GP_STORE_REAL;
            r->rval[i] = sqlite3_column_double(q, i);
            gp__store_fmt_real(r->rval[i], num, sizeof num);
            r->text[i] = strdup(num);
            break;
        case SQLITE_BLOB: {
            r->type[i] = GP_STORE_BLOB;
            const unsigned char *b = sqlite3_column_blob(q, i);
            int len = sqlite3_column_bytes(q, i);
            r->text[i] = malloc(2 * (size_t)len + 1);
            if (r->text[i]) {
                static const char hex[] = "0123456789abcdef";
                for (int k = 0; k < len; k++) {
                    r->text[i][2 * k] = hex[b[k] >> 4];
                    r->text[i][2 * k + 1] = hex[b[k] & 15];
                }
                r->text[i][2 * len] = '\0';
            }
            break;
        }
        default:
            r->type[i] = GP_STORE_TEXT;
            r->text[i] = strdup((const char *)sqlite3_column_text(q, i));
        }
        if (!r->text[i]) return -1;
    }
    return 0;
}

static struct gp_store_row as_row(const struct rowbuf *r)
{
    struct gp_store_row row = {r->n,    r->names, (const char *const *)r->text,
                               r->type, r->ival,  r->rval};
    return row;
}

static enum gp_status refused(struct gp_store_err *err, const char *what)
{
    return gp__store_fail(err, GP_ESTORE, "query: the store is read-only: %s is not allowed (%s)",
                          what, GP_VIEWS_HINT);
}

enum gp_status gp_store_query_rows(struct gp_store *s, const char *sql, gp_store_row_fn begin,
                                   gp_store_row_fn fn, void *ctx, struct gp_store_err *err)
{
    if (!sql) return gp__store_fail(err, GP_EINVAL, "query: no SQL given");
    if (!s->authorizer_on) gp__store_authorizer_install(s->db, &s->auth);
    enum gp_status st = GP_OK;
    const char *next = sql;
    while (st == GP_OK && *next) {
        sqlite3_stmt *q = NULL;
        const char *tail = NULL;
        s->auth.refused[0] = '\0';
        int rc = sqlite3_prepare_v2(s->db, next, -1, &q, &tail);
        if (rc != SQLITE_OK) {
            if (!strcmp(s->auth.refused, "@schema")) {
                char word[48];
                first_words(next, word, sizeof word);
                st = refused(err, word);
            } else if (s->auth.refused[0] || (rc & 0xff) == SQLITE_AUTH) {
                st = refused(err, s->auth.refused[0] ? s->auth.refused : "this statement");
            } else {
                st = gp__store_fail(err, GP_ESTORE, "query: %s", sqlite3_errmsg(s->db));
            }
            break;
        }
        next = tail ? tail : "";
        if (!q) continue; /* whitespace or a comment */
        if (!sqlite3_stmt_readonly(q)) {
            char word[48];
            first_words(sqlite3_sql(q), word, sizeof word);
            sqlite3_finalize(q);
            st = refused(err, word);
            break;
        }
        struct rowbuf rb;
        if (rowbuf_init(&rb, q) != 0) {
            st = gp__store_fail(err, GP_ENOMEM, "query: out of memory");
        } else {
            struct gp_store_row row = as_row(&rb);
            if (begin && begin(ctx, &row) != 0) st = GP_ECANCELED;
            while (st == GP_OK && (rc = sqlite3_step(q)) == SQLITE_ROW) {
                if (rowbuf_fill(&rb, q) != 0) {
                    st = gp__store_fail(err, GP_ENOMEM, "query: out of memory");
                    break;
                }
                row = as_row(&rb);
                if (fn && fn(ctx, &row) != 0) st = GP_ECANCELED;
            }
            if (st == GP_OK && rc != SQLITE_DONE)
                st = gp__store_fail(err, GP_ESTORE, "query: %s", sqlite3_errmsg(s->db));
        }
        rowbuf_free(&rb);
        sqlite3_finalize(q);
    }
    if (!s->authorizer_on) gp__store_authorizer_install(s->db, NULL);
    return st;
}

/* ---- printers ---- */

struct printer {
    enum gp_store_format format;
    FILE *out;
    int n_rows; /* of the current statement */
    int n_stmts;
    /* table: every row buffered to size the columns */
    int ncol;
    char **names;
    char ***cells;
    int *right; /* numeric column */
    size_t nrows, cap;
};

static void json_string_out(FILE *out, const char *t)
{
    fputc('"', out);
    for (const unsigned char *p = (const unsigned char *)t; *p; p++) {
        switch (*p) {
        case '"':
            fputs("\\\"", out);
            break;
        case '\\':
            fputs("\\\\", out);
            break;
        case '\n':
            fputs("\\n", out);
            break;
        case '\r':
            fputs("\\r", out);
            break;
        case '\t':
            fputs("\\t", out);
            break;
        default:
            if (*p < 0x20)
                fprintf(out, "\\u%04x", *p);
            else
                fputc(*p, out);
        }
    }
    fputc('"', out);
}

static void csv_field(FILE *out, const char *t)
{
    if (!t) return;
    if (!strpbrk(t, ",\"\r\n")) {
        fputs(t, out);
        return;
    }
    fputc('"', out);
    for (const char *p = t; *p; p++) {
        if (*p == '"') fputc('"', out);
        fputc(*p, out);
    }
    fputc('"', out);
}

static void table_flush(struct printer *p)
{
    if (!p->names) return;
    size_t *w = calloc((size_t)p->ncol + 1, sizeof *w);
    if (w) {
        for (int c = 0; c < p->ncol; c++) w[c] = strlen(p->names[c]);
        for (size_t r = 0; r < p->nrows; r++)
            for (int c = 0; c < p->ncol; c++) {
                size_t k = strlen(p->cells[r][c]);
                if (k > w[c]) w[c] = k;
            }
        for (int c = 0; c < p->ncol; c++) {
            if (p->right[c])
                fprintf(p->out, "%s%*s", c ? "  " : "", (int)w[c], p->names[c]);
            else
                fprintf(p->out, "%s%-*s", c ? "  " : "", c + 1 < p->ncol ? (int)w[c] : 0,
                        p->names[c]);
        }
        fputc('\n', p->out);
        for (int c = 0; c < p->ncol; c++) {
            fputs(c ? "  " : "", p->out);
            for (size_t k = 0; k < w[c]; k++) fputc('-', p->out);
        }
        fputc('\n', p->out);
        for (size_t r = 0; r < p->nrows; r++) {
            for (int c = 0; c < p->ncol; c++) {
                int last = c + 1 == p->ncol;
                if (p->right[c])
                    fprintf(p->out, "%s%*s", c ? "  " : "", (int)w[c], p->cells[r][c]);
                else
                    fprintf(p->out, "%s%-*s", c ? "  " : "", last ? 0 : (int)w[c], p->cells[r][c]);
            }
            fputc('\n', p->out);
        }
        fprintf(p->out, "(%zu row%s)\n", p->nrows, p->nrows == 1 ? "" : "s");
    }
    free(w);
    for (size_t r = 0; r < p->nrows; r++) {
        for (int c = 0; c < p->ncol; c++) free(p->cells[r][c]);
        free(p->cells[r]);
    }
    for (int c = 0; c < p->ncol; c++) free(p->names[c]);
    free(p->names);
    free(p->cells);
    free(p->right);
    p->names = NULL;
    p->cells = NULL;
    p->right = NULL;
    p->nrows = p->cap = 0;
}

static void stmt_end(struct printer *p)
{
    if (!p->n_stmts) return;
    if (p->format == GP_STORE_FORMAT_TABLE) table_flush(p);
    if (p->format == GP_STORE_FORMAT_JSON) fputs(p->n_rows ? "\n]\n" : "]\n", p->out);
}

static int print_begin(void *ctx, const struct gp_store_row *row)
{
    struct printer *p = ctx;
    stmt_end(p);
    p->n_stmts++;
    p->n_rows = 0;
    switch (p->format) {
    case GP_STORE_FORMAT_CSV:
        for (int i = 0; i < row->n; i++) {
            if (i) fputc(',', p->out);
            csv_field(p->out, row->names[i]);
        }
        fputs("\n", p->out);
        break;
    case GP_STORE_FORMAT_JSON:
        fputc('[', p->out);
        break;
    case GP_STORE_FORMAT_TABLE:
        p->ncol = row->n;
        p->names = calloc((size_t)row->n + 1, sizeof *p->names);
        p->right = calloc((size_t)row->n + 1, sizeof *p->right);
        if (!p->names || !p->right) return 1;
        for (int i = 0; i < row->n; i++) {
            p->names[i] = strdup(row->names[i] ? row->names[i] : "");
            p->right[i] = 1;
            if (!p->names[i]) return 1;
        }
        break;
    }
    return 0;
}

static int print_row(void *ctx, const struct gp_store_row *row)
{
    struct printer *p = ctx;
    switch (p->format) {
    case GP_STORE_FORMAT_CSV:
        for (int i = 0; i < row->n; i++) {
            if (i) fputc(',', p->out);
            csv_field(p->out, row->text[i]);
        }
        fputs("\n", p->out);
        break;
    case GP_STORE_FORMAT_JSON:
        fputs(p->n_rows ? ",\n  {" : "\n  {", p->out);
        for (int i = 0; i < row->n; i++) {
            if (i) fputs(", ", p->out);
            json_string_out(p->out, row->names[i] ? row->names[i] : "");
            fputs(": ", p->out);
            if (row->type[i] == GP_STORE_NULL)
                fputs("null", p->out);
            else if (row->type[i] == GP_STORE_INT ||
                     (row->type[i] == GP_STORE_REAL && strpbrk(row->text[i], "ni") == NULL))
                fputs(row->text[i], p->out);
            else if (row->type[i] == GP_STORE_REAL)
                fputs("null", p->out); /* inf and nan are not JSON */
            else
                json_string_out(p->out, row->text[i]);
        }
        fputc('}', p->out);
        break;
    case GP_STORE_FORMAT_TABLE:
        if (p->nrows == p->cap) {
            size_t cap = p->cap ? 2 * p->cap : 64;
            char ***nc = realloc(p->cells, cap * sizeof *nc);
            if (!nc) return 1;
            p->cells = nc;
            p->cap = cap;
        }
        char **cells = calloc((size_t)row->n + 1, sizeof *cells);
        if (!cells) return 1;
        for (int i = 0; i < row->n; i++) {
            const char *t = row->text[i] ? row->text[i] : "";
            if (row->type[i] == GP_STORE_BLOB) t = "<blob>";
            cells[i] = strdup(t);
            if (row->type[i] == GP_STORE_TEXT || row->type[i] == GP_STORE_BLOB) p->right[i] = 0;
        }
        p->cells[p->nrows++] = cells;
        break;
    }
    p->n_rows++;
    return 0;
}

enum gp_status gp_store_format_parse(const char *name, enum gp_store_format *out)
{
    if (name && !strcmp(name, "table"))
        *out = GP_STORE_FORMAT_TABLE;
    else if (name && !strcmp(name, "csv"))
        *out = GP_STORE_FORMAT_CSV;
    else if (name && !strcmp(name, "json"))
        *out = GP_STORE_FORMAT_JSON;
    else
        return GP_EINVAL;
    return GP_OK;
}

enum gp_status gp_store_query_print(struct gp_store *s, const char *sql,
                                    enum gp_store_format format, FILE *out,
                                    struct gp_store_err *err)
{
    struct printer p = {0};
    p.format = format;
    p.out = out;
    enum gp_status st = gp_store_query_rows(s, sql, print_begin, print_row, &p, err);
    if (st == GP_ECANCELED) st = gp__store_fail(err, GP_ENOMEM, "query: out of memory");
    stmt_end(&p);
    if (p.names) table_flush(&p);
    fflush(out);
    return st;
}

enum gp_status gp_store_query(const char *dir, const char *sql, enum gp_store_format format,
                              FILE *out, struct gp_store_err *err)
{
    return gp_store_query_limited(dir, sql, format, out, NULL, err);
}

struct deadline {
    struct timespec end; /* CLOCK_MONOTONIC */
    int hit;
};

/* The progress handler: nonzero interrupts the statement (SQLITE_INTERRUPT). */
static int past_deadline(void *ctx)
{
    struct deadline *d = ctx;
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (now.tv_sec > d->end.tv_sec ||
        (now.tv_sec == d->end.tv_sec && now.tv_nsec >= d->end.tv_nsec))
        d->hit = 1;
    return d->hit;
}

/* Keep the temporary database in memory; the read-only authorizer refuses the pragma, so it
 * is set with the authorizer off. */
static enum gp_status temp_in_memory(struct gp_store *s, struct gp_store_err *err)
{
    sqlite3_set_authorizer(s->db, NULL, NULL);
    int rc = sqlite3_exec(s->db, "PRAGMA temp_store = MEMORY", NULL, NULL, NULL);
    if (s->authorizer_on) gp__store_authorizer_install(s->db, &s->auth);
    if (rc != SQLITE_OK) return gp__store_dbfail(s, err, rc, "setting temp_store");
    return GP_OK;
}

enum gp_status gp_store_query_limited(const char *dir, const char *sql, enum gp_store_format format,
                                      FILE *out, struct gp_store_query_limits *lim,
                                      struct gp_store_err *err)
{
    struct gp_store *s = NULL;
    if (lim) lim->exceeded = 0;
    enum gp_status st = gp_store_open(dir, GP_STORE_READ_ONLY, &s, err);
    if (st != GP_OK) {
        if (err && !strncmp(err->msg, "store: ", 7)) memcpy(err->msg, "query:", 6);
        return st;
    }
    if (!lim) {
        st = gp_store_query_print(s, sql, format, out, err);
        gp_store_close(s);
        return st;
    }
    if ((st = temp_in_memory(s, err)) != GP_OK) {
        gp_store_close(s);
        return st;
    }
    struct deadline d = {{0, 0}, 0};
    if (lim->timeout_s > 0) {
        clock_gettime(CLOCK_MONOTONIC, &d.end);
        double whole = (double)(int64_t)lim->timeout_s;
        d.end.tv_sec += (time_t)whole;
        d.end.tv_nsec += (long)((lim->timeout_s - whole) * 1e9);
        if (d.end.tv_nsec >= 1000000000L) d.end.tv_sec++, d.end.tv_nsec -= 1000000000L;
        sqlite3_progress_handler(s->db, 1000, past_deadline, &d);
    }
    sqlite3_int64 old_limit = -1;
    if (lim->temp_max_bytes > 0)
        old_limit = sqlite3_hard_heap_limit64(sqlite3_memory_used() + lim->temp_max_bytes);
    st = gp_store_query_print(s, sql, format, out, err);
    if (old_limit >= 0) sqlite3_hard_heap_limit64(old_limit);
    sqlite3_progress_handler(s->db, 0, NULL, NULL);
    gp_store_close(s);
    if (st != GP_OK && d.hit) {
        lim->exceeded = GP_STORE_LIMIT_TIME;
        st = gp__store_fail(err, GP_ECANCELED, "query stopped after %g s", lim->timeout_s);
    } else if (st != GP_OK && old_limit >= 0 && err && strstr(err->msg, "out of memory")) {
        lim->exceeded = GP_STORE_LIMIT_TEMP;
        st = gp__store_fail(err, GP_ENOMEM, "query needs more than %g MB of temporary space",
                            (double)lim->temp_max_bytes / (1024.0 * 1024.0));
    }
    return st;
}
