/*
 * dag.c: the node graph: resolves `needs` edges (nodes, output and input ports, port types,
 * single vs MANY inputs, required inputs), orders nodes topologically (naming the nodes of a
 * cycle), and computes each node's sweep variables (its ${var}s, plus its inputs', minus its
 * `over` axes, which must be varied by an input and feed MANY ports).
 */
#include "pipeline_int.h"

#include <stdlib.h>
#include <string.h>

static const struct gp_port_spec *port_find(const struct gp_stage_desc *d, const char *name)
{
    for (const struct gp_port_spec *p = d ? d->ports : NULL; p && p->name; p++)
        if (!strcmp(p->name, name)) return p;
    return NULL;
}

static void port_list(const struct gp_stage_desc *d, uint32_t dir, char *buf, size_t size,
                      const char **cands, size_t *n)
{
    size_t o = 0;
    *n = 0;
    buf[0] = 0;
    for (const struct gp_port_spec *p = d->ports; p && p->name; p++) {
        if (p->dir != dir) continue;
        if (*n < 64) cands[(*n)++] = p->name;
        int w = snprintf(buf + o, size - o, "%s'%s'", o ? ", " : "", p->name);
        if (w > 0 && (size_t)w < size - o) o += (size_t)w;
    }
    if (!o) snprintf(buf, size, "none");
}

static void resolve_edge(struct gp__spec *s, struct gp__node *n, struct gp__edge *e)
{
    char list[512], hint[600];
    const char *cands[64];
    size_t nc;
    size_t u = gp__node_index(s, e->from_node);
    if (u == (size_t)-1) {
        const char **names = gp__alloc(s->arena, (s->n_nodes + 1) * sizeof *names);
        for (size_t i = 0; i < s->n_nodes; i++) names[i] = s->nodes[i].name;
        const char *near = gp_plugins_nearest(e->from_node, names, s->n_nodes);
        if (near)
            gp__err(s, e->fsrc, e->fline, e->fcol, NULL,
                    "unknown node '%s' in needs of node '%s'; did you mean '%s'?", e->from_node,
                    n->name, near);
        else
            gp__err(s, e->fsrc, e->fline, e->fcol, "needs names outputs as 'node.port'",
                    "unknown node '%s' in needs of node '%s'", e->from_node, n->name);
        e->ok = 0;
        return;
    }
    e->from = u;
    const struct gp__node *up = &s->nodes[u];
    if (!up->desc) return; /* already reported */
    port_list(up->desc, GP_PORT_OUT, list, sizeof list, cands, &nc);
    if (!e->from_port) {
        if (nc == 1) {
            e->from_port = cands[0];
        } else {
            snprintf(hint, sizeof hint, "outputs of stage '%s': %s", up->desc->name, list);
            gp__err(s, e->fsrc, e->fline, e->fcol, hint,
                    "'%s' names a node with %zu output ports; write '%s.PORT'", e->from_node, nc,
                    e->from_node);
            e->ok = 0;
            return;
        }
    }
    const struct gp_port_spec *op = port_find(up->desc, e->from_port);
    if (!op || op->dir != GP_PORT_OUT) {
        const char *near = gp_plugins_nearest(e->from_port, cands, nc);
        snprintf(hint, sizeof hint, "outputs of stage '%s': %s", up->desc->name, list);
        if (op)
            gp__err(s, e->fsrc, e->fline, e->fcol, hint,
                    "'%s.%s' is an input port of stage '%s'; needs takes an output port",
                    e->from_node, e->from_port, up->desc->name);
        else if (near)
            gp__err(s, e->fsrc, e->fline, e->fcol, hint,
                    "unknown output port '%s' of node '%s' (stage '%s'); did you mean '%s'?",
                    e->from_port, e->from_node, up->desc->name, near);
        else
            gp__err(s, e->fsrc, e->fline, e->fcol, hint,
                    "unknown output port '%s' of node '%s' (stage '%s')", e->from_port,
                    e->from_node, up->desc->name);
        e->ok = 0;
        return;
    }
    if (!n->desc) return;
    port_list(n->desc, GP_PORT_IN, list, sizeof list, cands, &nc);
    const struct gp_port_spec *ip = port_find(n->desc, e->port);
    if (!ip || ip->dir != GP_PORT_IN) {
        const char *near = gp_plugins_nearest(e->port, cands, nc);
        snprintf(hint, sizeof hint, "inputs of stage '%s': %s", n->desc->name, list);
        if (ip)
            gp__err(s, e->src, e->line, e->col, hint,
                    "'%s' is an output port of stage '%s'; needs connects input ports", e->port,
                    n->desc->name);
        else if (near)
            gp__err(s, e->src, e->line, e->col, hint,
                    "unknown input port '%s' of stage '%s'; did you mean '%s'?", e->port,
                    n->desc->name, near);
        else
            gp__err(s, e->src, e->line, e->col, hint, "unknown input port '%s' of stage '%s'",
                    e->port, n->desc->name);
        e->ok = 0;
        return;
    }
    if (strcmp(ip->type, op->type)) {
        gp__err(s, e->fsrc, e->fline, e->fcol, NULL,
                "port type mismatch: '%s.%s' gives '%s' but input '%s' of stage '%s' takes '%s'",
                e->from_node, e->from_port, op->type, e->port, n->desc->name, ip->type);
        e->ok = 0;
    }
}

static size_t find_cycle(struct gp__spec *s, const unsigned char *left, size_t start, size_t *path)
{
    /* walk upstream from start through unsorted nodes until a node repeats */
    size_t len = 0, cur = start;
    size_t *pos = gp__alloc(s->arena, s->n_nodes * sizeof *pos);
    for (size_t i = 0; i < s->n_nodes; i++) pos[i] = (size_t)-1;
    while (pos[cur] == (size_t)-1) {
        pos[cur] = len;
        path[len++] = cur;
        const struct gp__node *n = &s->nodes[cur];
        size_t next = (size_t)-1;
        for (size_t k = 0; k < n->n_edges && next == (size_t)-1; k++)
            if (n->edges[k].ok && left[n->edges[k].from]) next = n->edges[k].from;
        if (next == (size_t)-1) return 0;
        cur = next;
    }
    /* the cycle is path[pos[cur] .. len-1] */
    size_t first = pos[cur], m = len - first;
    memmove(path, path + first, m * sizeof *path);
    return m;
}

/* Step 1 of gp__dag_build: resolve n's edges, then check that each required input port is fed
 * and that only MANY ports are fed more than once. */
static void check_ports(struct gp__spec *s, struct gp__node *n)
{
    for (size_t k = 0; k < n->n_edges; k++) resolve_edge(s, n, &n->edges[k]);
    if (!n->desc) return;
    for (const struct gp_port_spec *p = n->desc->ports; p && p->name; p++) {
        if (p->dir != GP_PORT_IN) continue;
        size_t fed = 0;
        const struct gp__edge *second = NULL;
        for (size_t k = 0; k < n->n_edges; k++)
            if (!strcmp(n->edges[k].port, p->name) && ++fed == 2) second = &n->edges[k];
        if (!fed && !(p->flags & GP_PORT_OPTIONAL)) {
            char hint[256];
            snprintf(hint, sizeof hint, "add `needs: { %s: NODE.PORT }` (a '%s' output)", p->name,
                     p->type);
            gp__err(s, n->src, n->line, n->col, hint,
                    "required input port '%s' of stage '%s' (node '%s') is not connected", p->name,
                    n->desc->name, n->name);
            n->ok = 0;
        }
        if (second && !(p->flags & GP_PORT_MANY)) {
            gp__err(s, second->fsrc, second->fline, second->fcol,
                    "only MANY ports take several artifacts",
                    "input port '%s' of stage '%s' takes one artifact but is given %zu", p->name,
                    n->desc->name, fed);
            n->ok = 0;
        }
    }
}

/* Step 2: s->order, the topological order (declaration order among independent nodes), and
 * each node's topo. Returns 0 after reporting a cycle. */
static int order_nodes(struct gp__spec *s)
{
    unsigned char *left = gp__alloc(s->arena, s->n_nodes + 1);
    s->order = gp__alloc(s->arena, (s->n_nodes + 1) * sizeof *s->order);
    for (size_t i = 0; i < s->n_nodes; i++) left[i] = 1;
    for (int progress = 1; progress;) {
        progress = 0;
        for (size_t i = 0; i < s->n_nodes; i++) {
            if (!left[i]) continue;
            const struct gp__node *n = &s->nodes[i];
            int ready = 1;
            for (size_t k = 0; k < n->n_edges && ready; k++)
                if (n->edges[k].ok && left[n->edges[k].from]) ready = 0;
            if (!ready) continue;
            left[i] = 0;
            s->nodes[i].topo = s->n_order;
            s->order[s->n_order++] = i;
            progress = 1;
            break; /* restart so declaration order wins among ready nodes */
        }
    }
    if (s->n_order == s->n_nodes) return 1;
    size_t *path = gp__alloc(s->arena, (s->n_nodes + 1) * sizeof *path);
    size_t start = 0;
    while (!left[start]) start++;
    size_t m = find_cycle(s, left, start, path);
    char buf[1024];
    size_t o = 0;
    for (size_t i = 0; i < m && o < sizeof buf; i++)
        o += (size_t)snprintf(buf + o, sizeof buf - o, "'%s' needs ", s->nodes[path[i]].name);
    if (m && o < sizeof buf) snprintf(buf + o, sizeof buf - o, "'%s'", s->nodes[path[0]].name);
    const struct gp__node *at = m ? &s->nodes[path[0]] : &s->nodes[start];
    gp__err(s, at->src, at->line, at->col,
            "a node cannot need its own output, directly or through other nodes",
            "cycle in the pipeline: %s", m ? buf : "(unknown)");
    return 0;
}

/* Step 3, for one `over:` entry j of node n (upv: the variables n's inputs vary along): check it
 * names a sweep variable an input varies along and n does not use, that every input varying
 * along it is a MANY port, and take it out of n's variables. */
static void gather_over(struct gp__spec *s, struct gp__node *n, size_t j, const unsigned char *upv)
{
    size_t v = gp__var_index(s, n->over[j]);
    if (v == (size_t)-1) {
        const char **names = gp__alloc(s->arena, (s->n_vars + 1) * sizeof *names);
        for (size_t i = 0; i < s->n_vars; i++) names[i] = s->vars[i].name;
        const char *near = gp_plugins_nearest(n->over[j], names, s->n_vars);
        if (near)
            gp__err(s, n->over_src[j], n->over_line[j], n->over_col[j], NULL,
                    "over: '%s' is not a sweep variable; did you mean '%s'?", n->over[j], near);
        else
            gp__err(s, n->over_src[j], n->over_line[j], n->over_col[j],
                    "over names sweep variables (under `sweep:`) to gather along",
                    "over: '%s' is not a sweep variable", n->over[j]);
        n->ok = 0;
        return;
    }
    if (n->refs[v]) {
        gp__err(s, n->over_src[j], n->over_line[j], n->over_col[j],
                "a node either varies along a variable or gathers along it",
                "node '%s' gathers along '%s' (over) but also uses ${%s} in with", n->name,
                n->over[j], n->over[j]);
        n->ok = 0;
        return;
    }
    if (!upv[v]) {
        gp__err(s, n->over_src[j], n->over_line[j], n->over_col[j],
                "over gathers the tasks of an input along a variable that input varies over",
                "over: none of the inputs of node '%s' varies along '%s'", n->name, n->over[j]);
        n->ok = 0;
        return;
    }
    n->vars[v] = 0;
    /* every input that varies along it must be a MANY port */
    for (size_t k = 0; k < n->n_edges; k++) {
        const struct gp__edge *e = &n->edges[k];
        if (!e->ok || !s->nodes[e->from].vars[v] || !n->desc) continue;
        const struct gp_port_spec *ip = port_find(n->desc, e->port);
        if (ip && !(ip->flags & GP_PORT_MANY)) {
            gp__err(s, e->src, e->line, e->col,
                    "fan-in (over) needs an input port declared GP_PORT_MANY",
                    "input port '%s' of stage '%s' takes one artifact, but over: [%s] "
                    "gathers several '%s' tasks into it",
                    e->port, n->desc->name, n->over[j], e->from_node);
            n->ok = 0;
        }
    }
}

/* Step 3: each node's variables, in topological order: those its `with` uses and those its
 * inputs vary along, less the ones it gathers over. */
static void assign_vars(struct gp__spec *s)
{
    for (size_t oi = 0; oi < s->n_order; oi++) {
        struct gp__node *n = &s->nodes[s->order[oi]];
        unsigned char *upv = gp__alloc(s->arena, s->n_vars + 1);
        for (size_t k = 0; k < n->n_edges; k++)
            if (n->edges[k].ok)
                for (size_t v = 0; v < s->n_vars; v++)
                    if (s->nodes[n->edges[k].from].vars[v]) upv[v] = 1;
        for (size_t v = 0; v < s->n_vars; v++) n->vars[v] = n->refs[v] || upv[v];
        for (size_t j = 0; j < n->n_over; j++) gather_over(s, n, j, upv);
    }
}

void gp__dag_build(struct gp__spec *s)
{
    for (size_t i = 0; i < s->n_nodes; i++) check_ports(s, &s->nodes[i]);
    if (!order_nodes(s)) return;
    assign_vars(s);
}
