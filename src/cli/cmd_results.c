/*
 * cmd_results.c: `granpipe results FILE`: one row per sweep point of a pipeline, with the sweep
 * variables and every metric of every task at that point (columns "node.metric"). A task that
 * varies over fewer variables (a fan-in, a stage that runs once) fills every point it covers; a
 * task that several nodes name (equal parameters) fills the columns of each. A metric column
 * whose every value is integral prints as integers; the metrics' units go into --json and, with
 * --units, a second header row.
 */
#include "cli.h"

#include <fnmatch.h>
#include <getopt.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct metric_cell {
    size_t task; /* plan task index */
    size_t seq;  /* the order the store gave it in */
    char *name;  /* the metric */
    char *value;
    char *unit; /* as the stage recorded it, may be NULL */
};

struct results {
    const struct gp_plan *plan;
    char **columns;     /* the sweep variables, then "node.metric" */
    const char **units; /* per column: the metric's unit (NULL for sweep variables, unknown) */
    size_t n_columns;
    char **all; /* every "node.metric" the pipeline has, whatever --columns says */
    size_t n_all;
    struct metric_cell *cells;
    size_t n_cells, cap_cells;
    const char *filter; /* --columns: comma-separated names or globs of metric columns, or NULL */
};

/* Does "node.metric" match one of the comma-separated patterns of --columns? */
static int column_wanted(const char *columns, const char *name)
{
    if (!columns) return 1;
    char pattern[256];
    for (const char *p = columns; *p;) {
        size_t n = strcspn(p, ",");
        if (n && n < sizeof pattern) {
            memcpy(pattern, p, n);
            pattern[n] = '\0';
            if (fnmatch(pattern, name, 0) == 0) return 1;
        }
        p += n + (p[n] == ',');
    }
    return 0;
}

static size_t column_of(struct results *r, const char *name)
{
    for (size_t i = 0; i < r->n_columns; i++)
        if (!strcmp(r->columns[i], name)) return i;
    char **c = realloc(r->columns, (r->n_columns + 1) * sizeof *c);
    if (!c) return (size_t)-1;
    r->columns = c;
    const char **u = realloc(r->units, (r->n_columns + 1) * sizeof *u);
    if (!u) return (size_t)-1;
    r->units = u;
    r->units[r->n_columns] = NULL;
    r->columns[r->n_columns] = strdup(name);
    return r->n_columns++;
}

static void remember(struct results *r, const char *name)
{
    for (size_t i = 0; i < r->n_all; i++)
        if (!strcmp(r->all[i], name)) return;
    char **a = realloc(r->all, (r->n_all + 1) * sizeof *a);
    if (!a) return;
    r->all = a;
    if ((r->all[r->n_all] = strdup(name))) r->n_all++;
}

/* The column "node.metric", created in first-seen order; (size_t)-1 when --columns leaves it out
 * or out of memory. */
static size_t node_column(struct results *r, const char *node, const char *metric)
{
    char name[256];
    snprintf(name, sizeof name, "%s.%s", node, metric);
    remember(r, name);
    return column_wanted(r->filter, name) ? column_of(r, name) : (size_t)-1;
}

static int metric_row(void *ctx, const struct gp_store_row *row)
{
    struct results *r = ctx;
    if (row->n < 4 || !row->text[0] || !row->text[1]) return 0;
    const struct gp_plan_task *t = gp_plan_find_task(r->plan, row->text[0]);
    if (!t) return 0;
    node_column(r, t->node, row->text[1]); /* columns in the order the store recorded them */
    if (r->n_cells == r->cap_cells) {
        size_t cap = r->cap_cells ? 2 * r->cap_cells : 256;
        struct metric_cell *c = realloc(r->cells, cap * sizeof *c);
        if (!c) return 1;
        r->cells = c;
        r->cap_cells = cap;
    }
    r->cells[r->n_cells++] = (struct metric_cell){t->index, r->n_cells, strdup(row->text[1]),
                                                  strdup(row->text[2] ? row->text[2] : ""),
                                                  row->text[3] ? strdup(row->text[3]) : NULL};
    return 0;
}

static int cmp_cell_task(const void *a, const void *b)
{
    const struct metric_cell *x = a, *y = b;
    if (x->task != y->task) return (x->task > y->task) - (x->task < y->task);
    return (x->seq > y->seq) - (x->seq < y->seq);
}

/* One sweep point: a value text per sweep variable (NULL where the point does not set it). */
struct point {
    const char **values;
};

/* The values of the variables in `names` at row point p (or at plan point pt), joined with
 * '\x1f'. */
static char *projection(const struct gp_plan *plan, const struct point *p,
                        const struct gp_plan_point *pt, const char *const *names, size_t n)
{
    size_t len = 1;
    const char **vals = calloc(n + 1, sizeof *vals);
    if (!vals) return NULL;
    for (size_t i = 0; i < n; i++) {
        if (pt) {
            const struct gp_sweep_value *sv = gp_plan_point_value(pt, names[i]);
            vals[i] = sv ? sv->text : "";
        } else {
            size_t v = 0, nv = gp_plan_sweep_count(plan);
            while (v < nv && strcmp(gp_plan_sweep_name(plan, v), names[i])) v++;
            vals[i] = v < nv && p->values[v] ? p->values[v] : "";
        }
        len += strlen(vals[i]) + 1;
    }
    char *out = malloc(len);
    size_t o = 0;
    for (size_t i = 0; out && i < n; i++)
        o += (size_t)snprintf(out + o, len - o, "%s\x1f", vals[i]);
    if (out) out[o] = '\0';
    free(vals);
    return out;
}

struct proj_entry {
    char *text;
    size_t point;
};

static int cmp_proj(const void *a, const void *b)
{
    const struct proj_entry *x = a, *y = b;
    int c = strcmp(x->text, y->text);
    return c ? c : (x->point > y->point) - (x->point < y->point);
}

/* Points: those of the node that varies over the most variables (all of them, in a full
 * sweep). A pipeline without a sweep has one empty point. */
static size_t make_points(const struct gp_plan *plan, struct point **out)
{
    size_t nv = gp_plan_sweep_count(plan), best = (size_t)-1, best_vars = 0;
    for (size_t i = 0; i < gp_plan_node_count(plan); i++) {
        const struct gp_plan_node *n = gp_plan_node(plan, i);
        if (best == (size_t)-1 || n->n_vars > best_vars) {
            best = i;
            best_vars = n->n_vars;
        }
    }
    const struct gp_plan_node *node = best == (size_t)-1 ? NULL : gp_plan_node(plan, best);
    size_t n = node && best_vars ? node->n_tasks : 1;
    struct point *pts = calloc(n, sizeof *pts);
    for (size_t k = 0; pts && k < n; k++) {
        pts[k].values = calloc(nv + 1, sizeof *pts[k].values);
        if (!pts[k].values || !best_vars) continue;
        for (size_t v = 0; v < nv; v++) {
            const struct gp_sweep_value *sv =
                gp_plan_point_value(&node->points[k], gp_plan_sweep_name(plan, v));
            pts[k].values[v] = sv ? sv->text : NULL;
        }
    }
    *out = pts;
    return pts ? n : 0;
}

/* The cells of task ti: a run of the cells sorted by task. */
static const struct metric_cell *task_cells(const struct results *r, size_t ti, size_t *n)
{
    size_t lo = 0, hi = r->n_cells;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (r->cells[mid].task < ti)
            lo = mid + 1;
        else
            hi = mid;
    }
    size_t end = lo;
    while (end < r->n_cells && r->cells[end].task == ti) end++;
    *n = end - lo;
    return &r->cells[lo];
}

/* The matrix of cells, row point x column: the sweep values, then per node and point every
 * metric of the task the point names, in each row whose values the point's agree with. */
static const char **fill_matrix(struct results *r, const struct point *pts, size_t n_pts)
{
    const struct gp_plan *plan = r->plan;
    size_t nv = gp_plan_sweep_count(plan), n_nodes = gp_plan_node_count(plan);
    qsort(r->cells, r->n_cells, sizeof *r->cells, cmp_cell_task);
    for (size_t nd = 0; nd < n_nodes; nd++) { /* columns first: the matrix needs their number */
        const struct gp_plan_node *node = gp_plan_node(plan, nd);
        for (size_t k = 0, n; k < node->n_tasks; k++) {
            const struct metric_cell *c = task_cells(r, node->tasks[k], &n);
            for (size_t i = 0; i < n; i++) {
                size_t col = node_column(r, node->name, c[i].name);
                if (col != (size_t)-1 && !r->units[col]) r->units[col] = c[i].unit;
            }
        }
    }
    const char **m = calloc(n_pts * r->n_columns + 1, sizeof *m);
    struct proj_entry *idx = calloc(n_pts + 1, sizeof *idx);
    if (!m || !idx) {
        free(idx);
        free(m);
        return NULL;
    }
    for (size_t p = 0; p < n_pts; p++)
        for (size_t v = 0; v < nv; v++) m[p * r->n_columns + v] = pts[p].values[v];
    /* Per node: the row points sorted by their projection on the node's variables; each point
     * of the node then fills the run of rows whose projection equals its values. */
    for (size_t nd = 0; nd < n_nodes; nd++) {
        const struct gp_plan_node *node = gp_plan_node(plan, nd);
        for (size_t p = 0; p < n_pts; p++) {
            idx[p].text = projection(plan, &pts[p], NULL, node->vars, node->n_vars);
            idx[p].point = p;
        }
        qsort(idx, n_pts, sizeof *idx, cmp_proj);
        for (size_t k = 0, n; k < node->n_tasks; k++) {
            const struct metric_cell *c = task_cells(r, node->tasks[k], &n);
            if (!n) continue;
            char *key = projection(plan, NULL, &node->points[k], node->vars, node->n_vars);
            size_t lo = 0, hi = n_pts;
            while (key && lo < hi) {
                size_t mid = (lo + hi) / 2;
                if (strcmp(idx[mid].text ? idx[mid].text : "", key) < 0)
                    lo = mid + 1;
                else
                    hi = mid;
            }
            for (size_t i = 0; key && i < n; i++) {
                size_t col = node_column(r, node->name, c[i].name);
                for (size_t q = lo;
                     col != (size_t)-1 && q < n_pts && idx[q].text && !strcmp(idx[q].text, key);
                     q++)
                    m[idx[q].point * r->n_columns + col] = c[i].value;
            }
            free(key);
        }
        for (size_t p = 0; p < n_pts; p++) free(idx[p].text);
    }
    free(idx);
    return m;
}

static void print_csv_field(const char *s)
{
    if (!strpbrk(s, ",\"\r\n")) {
        fputs(s, stdout);
        return;
    }
    putchar('"');
    for (; *s; s++) {
        if (*s == '"') putchar('"');
        putchar(*s);
    }
    putchar('"');
}

static void print_json_string(const char *s)
{
    putchar('"');
    for (; *s; s++) {
        if (*s == '"' || *s == '\\')
            printf("\\%c", *s);
        else if ((unsigned char)*s < 0x20)
            printf("\\u%04x", *s);
        else
            putchar(*s);
    }
    putchar('"');
}

/* Is x a number with no fraction that a double holds exactly (|x| <= 2^53)? */
static int integral(const char *x, long long *out)
{
    char *end;
    double v = strtod(x, &end);
    if (end == x || *end || !isfinite(v) || v != floor(v) || fabs(v) > 9007199254740992.0) return 0;
    *out = (long long)v;
    return 1;
}

/* A plain integer text ("-12", "3000")? */
static int integer_text(const char *x)
{
    if (*x == '-') x++;
    if (!*x) return 0;
    for (; *x; x++)
        if (*x < '0' || *x > '9') return 0;
    return 1;
}

/* Metric columns whose every value is integral print as integers ("1125", not "1125.0"): the
 * cells of m are replaced by texts kept in *owned (n_owned of them) until the output is done. */
static int integerize(const struct results *r, const char **m, size_t n_pts, size_t first,
                      char ***owned, size_t *n_owned)
{
    for (size_t col = first; col < r->n_columns; col++) {
        long long v;
        int all = 1, any = 0;
        for (size_t p = 0; all && p < n_pts; p++) {
            const char *x = m[p * r->n_columns + col];
            if (!x || !*x) continue;
            any = 1;
            all = integral(x, &v);
        }
        if (!all || !any) continue;
        char **o = realloc(*owned, (*n_owned + n_pts) * sizeof *o);
        if (!o) return -1;
        *owned = o;
        for (size_t p = 0; p < n_pts; p++) {
            const char *x = m[p * r->n_columns + col];
            if (!x || !*x || !integral(x, &v)) continue;
            char buf[32];
            snprintf(buf, sizeof buf, "%lld", v);
            if (!(o[*n_owned] = strdup(buf))) return -1;
            m[p * r->n_columns + col] = o[(*n_owned)++];
        }
    }
    return 0;
}

/* A cell as the table shows it: integers as they are, other numbers with 6 significant digits
 * (CSV and JSON keep every digit), text as it is, "" for no value. */
static const char *shown(const char *x, char *buf, size_t size)
{
    if (!x) return "";
    if (integer_text(x)) return x;
    char *end;
    double v = strtod(x, &end);
    if (end == x || *end) return x;
    snprintf(buf, size, "%.6g", v);
    return buf;
}

static void print_csv(const struct results *r, const char **m, size_t n_pts, int units)
{
    for (size_t col = 0; col < r->n_columns; col++) {
        if (col) putchar(',');
        print_csv_field(r->columns[col]);
    }
    printf("\n");
    for (size_t col = 0; units && col < r->n_columns; col++) {
        if (col) putchar(',');
        print_csv_field(r->units[col] ? r->units[col] : "");
    }
    if (units) printf("\n");
    for (size_t p = 0; p < n_pts; p++) {
        for (size_t col = 0; col < r->n_columns; col++) {
            if (col) putchar(',');
            print_csv_field(m[p * r->n_columns + col] ? m[p * r->n_columns + col] : "");
        }
        printf("\n");
    }
}

/* {"pipeline", "file", "columns": [...], "units": {metric column: unit}, "rows": [{...}]} */
static void print_json(const struct results *r, const char **m, size_t n_pts)
{
    printf("{\"pipeline\": ");
    print_json_string(gp_plan_name(r->plan));
    printf(", \"file\": ");
    print_json_string(gp_plan_path(r->plan));
    printf(",\n \"columns\": [");
    for (size_t col = 0; col < r->n_columns; col++) {
        printf("%s", col ? ", " : "");
        print_json_string(r->columns[col]);
    }
    printf("],\n \"units\": {");
    for (size_t col = 0, k = 0; col < r->n_columns; col++) {
        if (!r->units[col]) continue;
        printf("%s", k++ ? ", " : "");
        print_json_string(r->columns[col]);
        printf(": ");
        print_json_string(r->units[col]);
    }
    printf("},\n \"rows\": [");
    for (size_t p = 0; p < n_pts; p++) {
        printf("%s\n  {", p ? "," : "");
        int first = 1;
        for (size_t col = 0; col < r->n_columns; col++) {
            const char *x = m[p * r->n_columns + col];
            if (!x) continue;
            printf("%s", first ? "" : ", ");
            first = 0;
            print_json_string(r->columns[col]);
            char *end;
            double v = strtod(x, &end);
            printf(": ");
            if (*x && !*end && isfinite(v))
                fputs(x, stdout);
            else if (*x && !*end)
                fputs("null", stdout); /* nan, inf: not JSON numbers */
            else
                print_json_string(x);
        }
        printf("}");
    }
    printf("\n ]}\n");
}

static void print_table(const struct results *r, const char **m, size_t n_pts, int units)
{
    size_t *w = calloc(r->n_columns + 1, sizeof *w);
    if (!w) return;
    for (size_t col = 0; col < r->n_columns; col++) {
        w[col] = strlen(r->columns[col]);
        if (units && r->units[col] && strlen(r->units[col]) > w[col])
            w[col] = strlen(r->units[col]);
        for (size_t p = 0; p < n_pts; p++) {
            char buf[48];
            const char *x = shown(m[p * r->n_columns + col], buf, sizeof buf);
            if (strlen(x) > w[col]) w[col] = strlen(x);
        }
    }
    for (size_t col = 0; col < r->n_columns; col++)
        printf("%s%-*s", col ? "  " : "", (int)w[col], r->columns[col]);
    printf("\n");
    for (size_t col = 0; units && col < r->n_columns; col++)
        printf("%s%-*s", col ? "  " : "", (int)w[col], r->units[col] ? r->units[col] : "");
    if (units) printf("\n");
    for (size_t p = 0; p < n_pts; p++) {
        for (size_t col = 0; col < r->n_columns; col++) {
            char buf[48];
            printf("%s%*s", col ? "  " : "", (int)w[col],
                   shown(m[p * r->n_columns + col], buf, sizeof buf));
        }
        printf("\n");
    }
    free(w);
}

/* Every pattern of --columns must match a column the pipeline has: else name the nearest. */
static int check_columns(const struct results *r, size_t nv)
{
    if (!r->filter) return 0;
    const char **names = calloc(r->n_all + nv + 1, sizeof *names);
    if (!names) return gp_cli_fail("out of memory"), -1;
    size_t n = 0;
    for (size_t v = 0; v < nv; v++) names[n++] = gp_plan_sweep_name(r->plan, v);
    for (size_t i = 0; i < r->n_all; i++) names[n++] = r->all[i];
    char pattern[256];
    int bad = 0;
    for (const char *p = r->filter; *p && !bad;) {
        size_t len = strcspn(p, ",");
        if (len && len < sizeof pattern) {
            memcpy(pattern, p, len);
            pattern[len] = '\0';
            int hit = 0;
            for (size_t i = 0; i < n && !hit; i++) hit = fnmatch(pattern, names[i], 0) == 0;
            if (!hit) {
                const char *near = gp_plugins_nearest(pattern, names, n);
                /* a bare metric name: the columns are node.metric */
                for (size_t i = nv; !near && i < n; i++) {
                    const char *dot = strchr(names[i], '.');
                    if (dot && !strcmp(dot + 1, pattern)) near = names[i];
                }
                gp_cli_fail("--columns: pipeline '%s' has no column '%s'%s%s%s (columns are the "
                            "sweep variables and node.metric; globs such as '*.c_eq' match "
                            "them; 'granpipe results FILE' shows them all)",
                            gp_plan_name(r->plan), pattern, near ? "; did you mean '" : "",
                            near ? near : "", near ? "'?" : "");
                bad = 1;
            }
        }
        p += len + (p[len] == ',');
    }
    free(names);
    return bad ? -1 : 0;
}

struct succeeded {
    const struct gp_plan *plan;
    size_t n;
};

static int succeeded_row(void *ctx, const struct gp_store_row *row)
{
    struct succeeded *x = ctx;
    if (row->n >= 1 && row->text[0] && gp_plan_find_task(x->plan, row->text[0])) x->n++;
    return 0;
}

static const char results_text[] =
    "options:\n"
    "  --set K=V       as for 'granpipe run': the results of that variant of the pipeline\n"
    "  --csv           CSV (RFC 4180 quoting, LF line ends) with a header line\n"
    "  --json          a JSON object: pipeline, file, columns, units (per metric column)\n"
    "                  and rows (an array of objects, one per sweep point)\n"
    "  --units         a second header line with each metric's unit (table and CSV)\n"
    "  --columns LIST  only these metric columns: comma-separated\n"
    "                  names or globs ('fit.*,*.c_eq'); the sweep\n"
    "                  variables are always shown; a name that matches no column is an\n"
    "                  error\n"
    "Metric columns whose every value is a whole number print as integers. Exit status 1\n"
    "when no task of the pipeline has succeeded yet.\n";

int cmd_results(int argc, char **argv)
{
    static const struct option opts[] = {
        {"csv", no_argument, NULL, 'c'},           {"json", no_argument, NULL, 'J'},
        {"store", required_argument, NULL, 'S'},   {"help", no_argument, NULL, 'h'},
        {"columns", required_argument, NULL, 'C'}, {"set", required_argument, NULL, 's'},
        {"units", no_argument, NULL, 'u'},         {NULL, 0, NULL, 0},
    };
    int fmt = 0, units = 0; /* fmt: 0 table, 1 csv, 2 json */
    const char *dir = NULL, *columns = NULL;
    const char **sets = calloc((size_t)argc + 1, sizeof *sets);
    size_t n_sets = 0;
    if (!sets) return gp_cli_fail("out of memory");
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'c')
            fmt = 1;
        else if (c == 'J')
            fmt = 2;
        else if (c == 'S')
            dir = optarg;
        else if (c == 'C')
            columns = optarg;
        else if (c == 's')
            sets[n_sets++] = optarg;
        else if (c == 'u')
            units = 1;
        else {
            free(sets);
            if (c == 'h') return gp_cli_usage(stdout, "results", results_text), 0;
            return gp_cli_usage(stderr, "results", results_text), 2;
        }
    }
    if (optind != argc - 1) {
        free(sets);
        return gp_cli_usage(stderr, "results", results_text), 2;
    }
    struct gp_plugins *reg = gp_cli_registry();
    struct gp_plan *plan = reg ? gp_cli_plan(argv[optind], reg, sets) : NULL;
    struct gp_store *s = plan ? gp_cli_store(dir, GP_STORE_READ_ONLY) : NULL;
    int rc = 2;
    struct results r = {0};
    struct point *pts = NULL;
    char **owned = NULL;
    size_t n_pts = 0, nv = 0, n_owned = 0;
    if (!s) goto out;
    r.plan = plan;
    r.filter = columns;
    nv = gp_plan_sweep_count(plan);
    for (size_t v = 0; v < nv; v++) column_of(&r, gp_plan_sweep_name(plan, v));
    struct gp_store_err err = {{0}};
    struct succeeded done = {plan, 0};
    if (gp_store_query_rows(s, "SELECT key FROM tasks WHERE status = 'succeeded'", NULL,
                            succeeded_row, &done, &err) != GP_OK) {
        rc = gp_cli_fail("%s", err.msg);
        goto out;
    }
    if (done.n == 0) {
        size_t n = gp_plan_task_count(plan);
        gp_cli_fail("pipeline '%s' has no results in the store: none of its %zu task%s has "
                    "succeeded (run it first: 'granpipe run %s'%s; 'granpipe plan' shows what "
                    "would run)",
                    gp_plan_name(plan), n, n == 1 ? "" : "s", argv[optind],
                    n_sets ? " with the same --set options" : "");
        rc = 1;
        goto out;
    }
    if (gp_store_query_rows(s,
                            "SELECT m.key, m.name, m.value, m.unit FROM metrics m JOIN tasks t "
                            "ON t.key = m.key WHERE t.status = 'succeeded' ORDER BY t.first_seq, "
                            "m.rowid",
                            NULL, metric_row, &r, &err) != GP_OK) {
        rc = gp_cli_fail("%s", err.msg);
        goto out;
    }
    n_pts = make_points(plan, &pts);
    const char **m = fill_matrix(&r, pts, n_pts);
    if (!m) goto out;
    if (check_columns(&r, nv) != 0 || integerize(&r, m, n_pts, nv, &owned, &n_owned) != 0) {
        free(m);
        goto out;
    }
    if (fmt == 1)
        print_csv(&r, m, n_pts, units);
    else if (fmt == 2)
        print_json(&r, m, n_pts);
    else
        print_table(&r, m, n_pts, units);
    free(m);
    rc = 0;
out:
    for (size_t i = 0; i < n_owned; i++) free(owned[i]);
    free(owned);
    for (size_t i = 0; i < r.n_columns; i++) free(r.columns[i]);
    free(r.columns);
    free(r.units);
    for (size_t i = 0; i < r.n_all; i++) free(r.all[i]);
    free(r.all);
    for (size_t i = 0; i < r.n_cells; i++) {
        free(r.cells[i].name);
        free(r.cells[i].value);
        free(r.cells[i].unit);
    }
    free(r.cells);
    for (size_t p = 0; p < n_pts; p++) free(pts[p].values);
    free(pts);
    gp_store_close(s);
    gp_plan_destroy(plan);
    gp_plugins_close(reg);
    free(sets);
    return rc;
}
