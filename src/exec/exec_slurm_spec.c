/* exec_slurm_spec.c: writing the task spec file a Slurm job's `granpipe worker` reads (see
 * exec_slurm.h for the layout and exec_worker.c for the reader). */
#include "exec_coord.h"
#include "exec_slurm.h"

#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int gp_slurm_spec_write(const struct gp_plan *plan, const struct gp_plan_task *t, const char *path,
                        const char *attempt_dir, const char *scratch_dir, const char *log_path,
                        const char *const *input_paths, int attempt)
{
    const struct gp_stage_desc *d = t->desc;
    json_t *inputs = json_array(), *outputs = json_array();
    size_t a = 0;
    for (size_t i = 0; i < t->n_inputs; i++) {
        const struct gp_plan_input *in = &t->inputs[i];
        json_t *paths = json_array(), *sweeps = json_array();
        for (size_t k = 0; k < in->n; k++, a++) {
            const struct gp_plan_point *up = in->from[k];
            json_array_append_new(paths, json_string(input_paths[a]));
            json_t *vals = json_array();
            for (size_t s = 0; s < up->n_values; s++)
                json_array_append_new(vals, json_pack("{s:s,s:f,s:b}", "name", up->values[s]->name,
                                                      "value", up->values[s]->number, "is_number",
                                                      up->values[s]->is_number));
            json_array_append_new(sweeps, vals);
        }
        json_array_append_new(
            inputs, json_pack("{s:s,s:o,s:o}", "port", in->port, "paths", paths, "sweep", sweeps));
    }
    for (const struct gp_port_spec *p = d->ports; p->name; p++) {
        if (p->dir != GP_PORT_OUT) continue;
        char *out = gp_coord_path_join(attempt_dir, p->name, p->format);
        json_array_append_new(outputs,
                              json_pack("{s:s,s:s}", "port", p->name, "path", out ? out : ""));
        free(out);
    }
    char outcome[4200], exitp[4200];
    snprintf(outcome, sizeof outcome, "%s/outcome.json", attempt_dir);
    snprintf(exitp, sizeof exitp, "%s/exit.json", attempt_dir);
    char *ptext = gp_plan_task_params(t);
    json_t *params = ptext ? json_loads(ptext, 0, NULL) : NULL;
    free(ptext);
    json_t *root = json_pack(
        "{s:i,s:s,s:s,s:s,s:s,s:s,s:o,s:o,s:o,s:s,s:s,s:s,s:s,s:s,s:i,s:f,s:i}", "spec_version", 1,
        "key", t->key, "label", t->label, "stage", d->name, "stage_version", d->version, "library",
        t->library ? t->library : "", "params", params ? params : json_object(), "inputs", inputs,
        "outputs", outputs, "attempt_dir", attempt_dir, "scratch_dir", scratch_dir, "outcome",
        outcome, "exit", exitp, "log", log_path, "threads", t->threads > 0 ? t->threads : 1,
        "timeout", t->timeout, "attempt", attempt);
    if (!root) return -1;
    char tmp[4300];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    int rc = json_dump_file(root, tmp, JSON_INDENT(1) | JSON_REAL_PRECISION(17));
    json_decref(root);
    if (rc != 0) return -1;
    int fd = open(tmp, O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
    return rename(tmp, path) == 0 ? 0 : -1;
}
