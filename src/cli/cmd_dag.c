/*
 * cmd_dag.c: `granpipe dag FILE`: the planned DAG of a pipeline, as text or as Graphviz DOT
 * (--dot), one graph node per pipeline node with its stage, task count and sweep variables (or
 * one per task with --tasks), coloured by what the store has cached, with one edge per `needs:`
 * connection labelled by the input port.
 */
#include "cli.h"
#include "gp_exec.h"

#include <getopt.h>
#include <stdlib.h>
#include <string.h>

/* A DOT double-quoted string body: '"' and '\' escaped; a newline becomes the \n escape. */
static void dot_text(FILE *out, const char *s)
{
    for (; *s; s++) {
        if (*s == '"' || *s == '\\')
            fprintf(out, "\\%c", *s);
        else if (*s == '\n')
            fputs("\\n", out);
        else if ((unsigned char)*s >= 0x20)
            fputc(*s, out);
    }
}

/* One node-level edge: upstream node -> node over an input port, with how many task edges. */
struct edge {
    size_t from, to;
    const char *port;
    size_t n;    /* task-level edges */
    size_t most; /* the most entries one downstream task gathers on the port */
};

struct edges {
    struct edge *v;
    size_t n, cap;
};

static int add_edge(struct edges *e, size_t from, size_t to, const char *port, size_t entries)
{
    for (size_t i = 0; i < e->n; i++)
        if (e->v[i].from == from && e->v[i].to == to && !strcmp(e->v[i].port, port)) {
            e->v[i].n++;
            if (entries > e->v[i].most) e->v[i].most = entries;
            return 0;
        }
    if (e->n == e->cap) {
        size_t cap = e->cap ? 2 * e->cap : 16;
        struct edge *v = realloc(e->v, cap * sizeof *v);
        if (!v) return -1;
        e->v = v;
        e->cap = cap;
    }
    e->v[e->n++] = (struct edge){from, to, port, 1, entries};
    return 0;
}

/* The node-level edges: per task input entry, its upstream task's node to the task's node. A
 * task shared by several nodes (equal parameters) counts under its own node. */
static int node_edges(const struct gp_plan *plan, struct edges *e)
{
    for (size_t i = 0; i < gp_plan_task_count(plan); i++) {
        const struct gp_plan_task *t = gp_plan_task(plan, i);
        for (size_t p = 0; p < t->n_inputs; p++) {
            const struct gp_plan_input *in = &t->inputs[p];
            /* entries come per `needs:` item, each in sweep order: count each node's run */
            for (size_t k = 0, run = 0; k < in->n; k++) {
                size_t from = gp_plan_task(plan, in->tasks[k])->node_index;
                run++;
                if (k + 1 < in->n && gp_plan_task(plan, in->tasks[k + 1])->node_index == from)
                    continue;
                if (add_edge(e, from, t->node_index, in->port, run) != 0) return -1;
                run = 0;
            }
        }
    }
    return 0;
}

struct node_count {
    size_t tasks, cached;
};

static const char *fill(size_t cached, size_t tasks, int have_store)
{
    if (!have_store || cached == 0) return "white";
    return cached == tasks ? "#c7e9c0" : "#fff3b0"; /* green: all cached; yellow: some */
}

static void node_text(char *buf, size_t size, const struct gp_plan_node *n,
                      const struct node_count *c, int have_store)
{
    size_t len = (size_t)snprintf(buf, size, "%s\n%s\n%zu task%s", n->name, n->stage, c->tasks,
                                  c->tasks == 1 ? "" : "s");
    for (size_t v = 0; v < n->n_vars && len < size; v++)
        len += (size_t)snprintf(buf + len, size - len, "%s%s", v ? " x " : " over ", n->vars[v]);
    if (have_store && len < size)
        snprintf(buf + len, size - len, "\n%zu cached, %zu to run", c->cached,
                 c->tasks - c->cached);
}

static void print_dot(const struct gp_plan *plan, const enum gp_exec_reason *why, int have_store,
                      int tasks, const struct node_count *cnt, const struct edges *e)
{
    size_t nn = gp_plan_node_count(plan), nt = gp_plan_task_count(plan);
    printf("digraph \"");
    dot_text(stdout, gp_plan_name(plan));
    printf("\" {\n  rankdir=TB;\n  node [shape=box, style=\"rounded,filled\", "
           "fillcolor=white, fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\", "
           "fontsize=10];\n  labelloc=t;\n  label=\"");
    dot_text(stdout, gp_plan_name(plan));
    printf(": %zu task%s in %zu node%s", nt, nt == 1 ? "" : "s", nn, nn == 1 ? "" : "s");
    printf("%s\";\n", have_store ? " (green: cached, yellow: partly cached, white: runs)"
                                 : " (no store yet: everything runs)");
    char buf[1024];
    if (!tasks) {
        for (size_t i = 0; i < nn; i++) {
            node_text(buf, sizeof buf, gp_plan_node(plan, i), &cnt[i], have_store);
            printf("  n%zu [label=\"", i);
            dot_text(stdout, buf);
            printf("\", fillcolor=\"%s\"];\n", fill(cnt[i].cached, cnt[i].tasks, have_store));
        }
        for (size_t i = 0; i < e->n; i++) {
            const struct edge *x = &e->v[i];
            printf("  n%zu -> n%zu [label=\"", x->from, x->to);
            dot_text(stdout, x->port);
            if (x->most > 1) printf(" (gathers %zu)", x->most);
            printf("\"%s];\n", x->most > 1 ? ", style=bold" : "");
        }
    } else {
        for (size_t i = 0; i < nn; i++) {
            const struct gp_plan_node *n = gp_plan_node(plan, i);
            printf("  subgraph cluster_%zu {\n    label=\"", i);
            dot_text(stdout, n->name);
            printf(" (");
            dot_text(stdout, n->stage);
            printf(")\";\n    style=dashed;\n");
            for (size_t k = 0; k < nt; k++) {
                const struct gp_plan_task *t = gp_plan_task(plan, k);
                if (t->node_index != i) continue;
                snprintf(buf, sizeof buf, "%s\n%.12s", t->label, t->key);
                printf("    t%zu [label=\"", k);
                dot_text(stdout, buf);
                printf("\", fillcolor=\"%s\"];\n",
                       fill(have_store && why[k] == GP_EXEC_CACHED, 1, have_store));
            }
            printf("  }\n");
        }
        for (size_t k = 0; k < nt; k++) {
            const struct gp_plan_task *t = gp_plan_task(plan, k);
            for (size_t p = 0; p < t->n_inputs; p++)
                for (size_t j = 0; j < t->inputs[p].n; j++) {
                    printf("  t%zu -> t%zu [label=\"", t->inputs[p].tasks[j], k);
                    dot_text(stdout, t->inputs[p].port);
                    printf("\"];\n");
                }
        }
    }
    printf("}\n");
}

static void print_text(const struct gp_plan *plan, const enum gp_exec_reason *why, int have_store,
                       int tasks, const struct node_count *cnt, const struct edges *e)
{
    size_t nn = gp_plan_node_count(plan), nt = gp_plan_task_count(plan);
    printf("pipeline '%s' (%s): %zu task%s in %zu node%s%s\n", gp_plan_name(plan),
           gp_plan_path(plan), nt, nt == 1 ? "" : "s", nn, nn == 1 ? "" : "s",
           have_store ? "" : " (no store yet: everything runs)");
    for (size_t i = 0; i < nn; i++) {
        const struct gp_plan_node *n = gp_plan_node(plan, i);
        printf("  %s (%s): %zu task%s", n->name, n->stage, cnt[i].tasks,
               cnt[i].tasks == 1 ? "" : "s");
        for (size_t v = 0; v < n->n_vars; v++) printf("%s%s", v ? " x " : " over ", n->vars[v]);
        if (have_store) printf(", %zu cached", cnt[i].cached);
        printf("\n");
        for (size_t k = 0; k < e->n; k++) {
            const struct edge *x = &e->v[k];
            if (x->to != i) continue;
            printf("      needs %s -> %s", gp_plan_node(plan, x->from)->name, x->port);
            if (x->most > 1) printf(" (gathers %zu)", x->most);
            printf("\n");
        }
        for (size_t k = 0; tasks && k < nt; k++) {
            const struct gp_plan_task *t = gp_plan_task(plan, k);
            if (t->node_index == i)
                printf("      %-7s %-40s %.12s\n",
                       have_store && why[k] == GP_EXEC_CACHED ? "cached" : "run", t->label, t->key);
        }
    }
}

static const char dag_text[] =
    "The planned DAG of FILE: one node per pipeline node with its stage, its number of tasks\n"
    "and the sweep variables it fans out over, and what the store has cached; one edge per\n"
    "needs: connection, labelled by the input port ('gathers N' where a task takes N\n"
    "inputs).\n\noptions:\n"
    "  --set K=V         as for 'granpipe run'\n"
    "  --dot             Graphviz DOT (granpipe dag FILE --dot | dot -Tsvg > dag.svg):\n"
    "                    green: cached, yellow: partly cached, white: runs\n"
    "  --tasks           one graph node per task instead of per pipeline node (without\n"
    "                    --dot: list every task under its node)\n";

int cmd_dag(int argc, char **argv)
{
    static const struct option opts[] = {
        {"set", required_argument, NULL, 's'}, {"dot", no_argument, NULL, 'd'},
        {"tasks", no_argument, NULL, 't'},     {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},      {NULL, 0, NULL, 0},
    };
    const char **sets = calloc((size_t)argc + 1, sizeof *sets);
    const char *dir = NULL;
    size_t n_sets = 0;
    int dot = 0, tasks = 0;
    if (!sets) return gp_cli_fail("out of memory");
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 's')
            sets[n_sets++] = optarg;
        else if (c == 'd')
            dot = 1;
        else if (c == 't')
            tasks = 1;
        else if (c == 'S')
            dir = optarg;
        else {
            free(sets);
            if (c == 'h') return gp_cli_usage(stdout, "dag", dag_text), 0;
            return gp_cli_usage(stderr, "dag", dag_text), 2;
        }
    }
    if (optind != argc - 1) {
        free(sets);
        return gp_cli_usage(stderr, "dag", dag_text), 2;
    }
    int rc = 2;
    struct gp_plugins *reg = gp_cli_registry();
    struct gp_plan *plan = reg ? gp_cli_plan(argv[optind], reg, sets) : NULL;
    struct gp_store *store = NULL;
    enum gp_exec_reason *why = NULL;
    struct node_count *cnt = NULL;
    struct edges e = {0};
    if (!plan) goto out;
    size_t nt = gp_plan_task_count(plan), nn = gp_plan_node_count(plan);
    why = calloc(nt + 1, sizeof *why);
    cnt = calloc(nn + 1, sizeof *cnt);
    if (!why || !cnt || node_edges(plan, &e) != 0) {
        rc = gp_cli_fail("out of memory");
        goto out;
    }
    struct gp_store_err err = {{0}};
    int have_store = gp_store_open(dir, GP_STORE_READ_ONLY, &store, &err) == GP_OK;
    if (have_store && gp_exec_classify(plan, store, 0, why, &err) != GP_OK) {
        rc = gp_cli_fail("%s", err.msg);
        goto out;
    }
    for (size_t i = 0; i < nt; i++) {
        const struct gp_plan_task *t = gp_plan_task(plan, i);
        cnt[t->node_index].tasks++;
        cnt[t->node_index].cached += have_store && why[i] == GP_EXEC_CACHED;
    }
    if (dot)
        print_dot(plan, why, have_store, tasks, cnt, &e);
    else
        print_text(plan, why, have_store, tasks, cnt, &e);
    rc = 0;
out:
    free(e.v);
    free(cnt);
    free(why);
    gp_store_close(store);
    gp_plan_destroy(plan);
    gp_plugins_close(reg);
    free(sets);
    return rc;
}
