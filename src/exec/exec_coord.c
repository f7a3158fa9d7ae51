/* exec_coord.c: helpers shared by the local and the Slurm coordinators (see exec_coord.h). */
#include "exec_coord.h"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

double gp_coord_mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void gp_coord_run_id(char *buf, size_t size)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    struct tm tm;
    gmtime_r(&ts.tv_sec, &tm);
    char stamp[32];
    strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
    snprintf(buf, size, "%s-%05ld-%04lx", stamp, (long)getpid() % 100000,
             (long)(ts.tv_nsec >> 10) & 0xffff);
}

void gp_coord_host(char *buf, size_t size)
{
    if (gethostname(buf, size) != 0) snprintf(buf, size, "localhost");
    buf[size - 1] = '\0';
}

json_t *gp_coord_argv_json(int argc, char **argv)
{
    json_t *a = json_array();
    for (int i = 0; i < argc; i++) json_array_append_new(a, json_string(argv[i]));
    return a;
}

static json_t *sweep_json(const struct gp_plan_task *t)
{
    json_t *o = json_object();
    for (size_t i = 0; i < t->n_values; i++)
        json_object_set(o, t->values[i].name, t->values[i].json);
    return o;
}

json_t *gp_coord_planned_payload(const struct gp_plan *plan, const struct gp_plan_task *t)
{
    json_t *inputs = json_object();
    for (size_t i = 0; i < t->n_inputs; i++) {
        json_t *keys = json_array();
        for (size_t j = 0; j < t->inputs[i].n; j++)
            json_array_append_new(keys,
                                  json_string(gp_plan_task(plan, t->inputs[i].tasks[j])->key));
        json_object_set_new(inputs, t->inputs[i].port, keys);
    }
    return json_pack("{s:s,s:s,s:s,s:s,s:o,s:o,s:o,s:o,s:s}", "stage", t->desc->name,
                     "stage_version", t->desc->version, "node", t->node, "label", t->label,
                     "preimage", json_loads(t->preimage_json, 0, NULL), "params",
                     json_loads(t->params_json, 0, NULL), "sweep", sweep_json(t), "inputs", inputs,
                     "library", t->library ? t->library : "");
}

char *gp_coord_log_tail(const char *path, size_t max_lines)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) return strdup("");
    char buf[4096];
    off_t end = lseek(fd, 0, SEEK_END);
    off_t start = end > (off_t)sizeof buf - 1 ? end - (off_t)sizeof buf + 1 : 0;
    ssize_t got = pread(fd, buf, sizeof buf - 1, start);
    close(fd);
    if (got < 0) got = 0;
    buf[got] = '\0';
    size_t lines = 0;
    char *p = buf + got;
    while (p > buf) {
        p--;
        if (*p == '\n' && p != buf + got - 1 && ++lines == max_lines) {
            p++;
            break;
        }
    }
    return strdup(p);
}

void gp_coord_rm_tree_shallow(const char *dir)
{
    char path[4200];
    DIR *d = opendir(dir);
    if (d) {
        struct dirent *e;
        while ((e = readdir(d)))
            if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
                snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
                unlink(path);
            }
        closedir(d);
    }
    rmdir(dir);
}

const char *gp_coord_signal_name(int sig)
{
    switch (sig) {
    case SIGSEGV:
        return "SIGSEGV";
    case SIGABRT:
        return "SIGABRT";
    case SIGBUS:
        return "SIGBUS";
    case SIGFPE:
        return "SIGFPE";
    case SIGILL:
        return "SIGILL";
    case SIGKILL:
        return "SIGKILL";
    case SIGTERM:
        return "SIGTERM";
    case SIGINT:
        return "SIGINT";
    }
    return "signal";
}

char *gp_coord_path_join(const char *dir, const char *name, const char *ext)
{
    size_t n = strlen(dir) + strlen(name) + strlen(ext) + 3;
    char *p = malloc(n);
    if (p) snprintf(p, n, "%s/%s.%s", dir, name, ext);
    return p;
}

int gp_coord_collect_outputs(struct gp_store *store, const struct gp_stage_desc *desc,
                             const char *attempt_dir, struct gp_store_artifact **arts_out,
                             size_t *n_arts, json_t **arts_json, const char **status, char *msg,
                             size_t msg_size)
{
    size_t n_out = 0;
    for (const struct gp_port_spec *p = desc->ports; p->name; p++) n_out += p->dir == GP_PORT_OUT;
    struct gp_store_artifact *arts = calloc(n_out ? n_out : 1, sizeof *arts);
    json_t *list = json_array();
    size_t n = 0;
    if (!arts || !list) {
        free(arts);
        json_decref(list);
        *status = "ENOMEM";
        snprintf(msg, msg_size, "out of memory");
        return -1;
    }
    for (const struct gp_port_spec *p = desc->ports; p->name; p++) {
        if (p->dir != GP_PORT_OUT) continue;
        char *path = gp_coord_path_join(attempt_dir, p->name, p->format);
        struct stat st;
        if (!path || stat(path, &st) != 0) {
            free(path);
            if (p->flags & GP_PORT_OPTIONAL) continue;
            snprintf(msg, msg_size, "the stage did not write its output '%s'", p->name);
            *status = "EFORMAT";
            goto fail;
        }
        struct gp_store_artifact *a = &arts[n];
        struct gp_store_err err = {{0}};
        int rc = gp_store_object_put(store, path, p->format, a->sha256, &a->size, &err);
        free(path);
        if (rc != GP_OK) {
            snprintf(msg, msg_size, "output '%s': %s", p->name, err.msg);
            *status = rc == GP_EFORMAT ? "EFORMAT" : "EIO";
            goto fail;
        }
        snprintf(a->port, sizeof a->port, "%s", p->name);
        snprintf(a->format, sizeof a->format, "%s", p->format);
        n++;
        json_array_append_new(list,
                              json_pack("{s:s,s:s,s:I,s:s}", "port", a->port, "sha256", a->sha256,
                                        "size", (json_int_t)a->size, "format", a->format));
    }
    *arts_out = arts;
    *n_arts = n;
    *arts_json = list;
    return 0;
fail:
    free(arts);
    json_decref(list);
    return -1;
}
