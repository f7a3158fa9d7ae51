/* cli_main.c: `granpipe COMMAND ...`: the command table, --help and --version. */
#include "cli.h"
#include "gp_exec.h"

#include <string.h>

const struct gp_cli_command gp_cli_commands[] = {
    {"run", cmd_run, "FILE [-j N] [--set K=V]... [--keep-going] [--wait] [--executor local|slurm]",
     "run or resume a pipeline; only what is not cached runs"},
    {"plan", cmd_plan, "FILE [--set K=V]...", "what would run, what is cached, and why"},
    {"dag", cmd_dag, "FILE [--set K=V]... [--dot] [--tasks]",
     "the planned DAG: nodes, task counts, sweep fan-out, what is cached (Graphviz with --dot)"},
    {"status", cmd_status, "", "recent runs and the tasks running, failed or interrupted"},
    {"log", cmd_log, "[-f] [-n N] [--kind KIND]", "the event stream of the store"},
    {"show", cmd_show, "TASK", "one task: parameters, inputs, artifacts, metrics, why it ran"},
    {"lineage", cmd_lineage, "TASK [--dot]", "what a task came from (Graphviz with --dot)"},
    {"results", cmd_results, "FILE [--set K=V]... [--csv|--json] [--units] [--columns LIST]",
     "one row per sweep point: sweep variables and every metric"},
    {"query", cmd_query, "SQL [--csv|--json]", "read-only SQL over the documented views"},
    {"stages", cmd_stages, "", "the stages found on the search path"},
    {"describe", cmd_describe, "STAGE", "a stage's parameters, presets and ports as YAML"},
    {"verify", cmd_verify, "[--quick] [--repair]", "check the database and every stored artifact"},
    {"gc", cmd_gc, "[--keep FILE...] [--older-than D] [--keep-runs N] [--dry-run] [--yes]",
     "remove artifacts no kept task uses (default: keep every succeeded task)"},
    {"store", cmd_store, "rebuild | init [--force]",
     "replay the event log into the projection tables; create a store"},
    {"design", cmd_design, "--R-rho Y --c C | --R-d X --R-rho Y | --min-seg --R-rho Y",
     "design queries over the stored c_eq contours (the R_d of a non-segregating mixture)"},
    {"export", cmd_export, "TASK [--h5 FILE] [--xdmf [-o FILE]]",
     "a task's H5MD trajectory: a standalone copy, XDMF for ParaView, VisIt, meshio"},
    {"path", cmd_path, "TASK [PORT]", "the absolute path of a task's artifact in the store"},
    {"report", cmd_report, "PIPELINE [-o FILE] [--node NAME]",
     "the HTML page of a pipeline's report stage"},
    {"archive", cmd_archive,
     "export FILE.tar [TASK|PIPELINE...] [--without-large[=SIZE]] | import FILE.tar",
     "results that travel: tasks, their lineage, events and artifacts in a tar file"},
    {"init", cmd_init, "[FILE] [--force]",
     "write a commented starter pipeline (default pipeline.yaml)"},
    {"worker", cmd_worker, "TASK|SPEC", "run one task of a Slurm job (used by --executor slurm)"},
    {NULL, NULL, NULL, NULL},
};

static void usage(FILE *out)
{
    fprintf(out, "usage: granpipe [--version] [--help] COMMAND [ARGS]\n\n"
                 "granpipe runs granular-segregation studies as reproducible, resumable\n"
                 "pipelines of stages, caching every result in a provenance store.\n\n"
                 "commands:\n");
    for (const struct gp_cli_command *c = gp_cli_commands; c->name; c++)
        fprintf(out, "  %-9s %s\n", c->name, c->summary);
    fprintf(out, "\nEvery command takes --store DIR (default $GRANPIPE_STORE or .granpipe) and "
                 "--help.\nSee 'granpipe COMMAND --help' and docs/ in the source tree.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        if (argc > 2 && strcmp(argv[1], "help") == 0) {
            char *sub[] = {argv[2], "--help", NULL};
            for (const struct gp_cli_command *c = gp_cli_commands; c->name; c++)
                if (!strcmp(c->name, argv[2])) return c->run(2, sub);
        }
        usage(stdout);
        return 0;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("granpipe %s (stage ABI %d.%d)\n", gp_exec_version(), GP_STAGE_ABI_MAJOR,
               GP_STAGE_ABI_MINOR);
        return 0;
    }
    if (!strcmp(argv[1], "run")) gp_cli_tune_process(argv);
    for (const struct gp_cli_command *c = gp_cli_commands; c->name; c++)
        if (!strcmp(c->name, argv[1])) return c->run(argc - 1, argv + 1);
    const char *names[64];
    size_t n = 0;
    for (const struct gp_cli_command *c = gp_cli_commands; c->name && n < 64; c++)
        names[n++] = c->name;
    const char *near = gp_plugins_nearest(argv[1], names, n);
    fprintf(stderr, "granpipe: '%s' is not a command", argv[1]);
    if (near) fprintf(stderr, "; did you mean '%s'?", near);
    fprintf(stderr, "\nsee 'granpipe --help'\n");
    return 2;
}
