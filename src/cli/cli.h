/*
 * cli.h: what the `granpipe` subcommands share: the command table, option parsing helpers,
 * opening the registry, the plan and the store with user-facing messages.
 *
 * Every command is `int cmd_<name>(int argc, char **argv)` with argv[0] the command name; it
 * returns the process exit status (0 ok, 1 the work found problems, 2 usage or system error).
 */
#ifndef GP_CLI_H
#define GP_CLI_H

#include "gp_pipeline.h"
#include "gp_plugins.h"
#include "gp_store.h"

#include <stdio.h>

struct gp_cli_command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *usage;   /* "FILE [-j N] ..." */
    const char *summary; /* one line */
};

/* Options every command accepts. */
struct gp_cli_common {
    const char *store_dir; /* --store DIR (NULL: GRANPIPE_STORE or .granpipe) */
};

/* Print "granpipe: error: ..." to stderr and return 2 (usage and system errors). */
int gp_cli_fail(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* Print the usage of `cmd` (its table entry plus the text) to out. */
void gp_cli_usage(FILE *out, const char *cmd, const char *options_text);

/* `granpipe run` only: re-execute the binary once with start-up settings that make forking
 * thousands of tasks cheaper (cli_tune.c); returns in the re-executed process, or at once when
 * they are applied already, turned off (GRANPIPE_NO_TUNE=1) or cannot be. Not thread-safe: call
 * it first thing in main(). */
void gp_cli_tune_process(char **argv);

/* Open the stage registry, lazily (libraries load as stages are looked up), and print its
 * warnings to stderr (quiet: only with GRANPIPE_VERBOSE or when a stage is missing). NULL only
 * when out of memory. */
struct gp_plugins *gp_cli_registry(void);

/* Load a plan: on errors, print every diagnostic (with carets) to stderr and return NULL. */
struct gp_plan *gp_cli_plan(const char *path, const struct gp_plugins *reg,
                            const char *const *sets);

/* Open the store (READ_ONLY or WRITE|WAIT flags); on failure print the message, return NULL. */
struct gp_store *gp_cli_store(const char *dir, unsigned mode);

/* 0 if `rel` (an artifact path such as objects/xx/<hex>) is a regular file reached inside the
 * store without following a link; else prints the store's message and returns -1. */
int gp_cli_object_ok(struct gp_store *s, const char *rel);

/* Resolve a task argument: a full key, a unique key prefix (>= 4 hex digits) or a label that
 * names exactly one task (the `labels` view: other nodes' labels of a shared task too). Writes
 * the key to out (65 bytes). Prints a message to stderr and returns -1 when nothing matches
 * (listing the labels of a node of that name, or that start with it), when a prefix or a label
 * is ambiguous (listing the tasks: key, status, time, stage) or on a store error. */
int gp_cli_resolve_task(struct gp_store *s, const char *arg, char out[65]);

/* `text` as an SQL string literal ('...' with every ' doubled), malloc'd; NULL when out of
 * memory. For the SQL of gp_store_query_rows, which takes no bound parameters. */
char *gp_cli_sql_quote(const char *text);

/* Is stderr a terminal (and not disabled by GRANPIPE_NO_TTY)? */
int gp_cli_tty(void);

/* The commands. */
int cmd_run(int argc, char **argv);
int cmd_plan(int argc, char **argv);
int cmd_dag(int argc, char **argv);
int cmd_status(int argc, char **argv);
int cmd_log(int argc, char **argv);
int cmd_show(int argc, char **argv);
int cmd_lineage(int argc, char **argv);
int cmd_results(int argc, char **argv);
int cmd_query(int argc, char **argv);
int cmd_stages(int argc, char **argv);
int cmd_describe(int argc, char **argv);
int cmd_verify(int argc, char **argv);
int cmd_gc(int argc, char **argv);
int cmd_store(int argc, char **argv);
int cmd_design(int argc, char **argv);
int cmd_export(int argc, char **argv);
int cmd_path(int argc, char **argv);
int cmd_report(int argc, char **argv);
int cmd_worker(int argc, char **argv);
int cmd_archive(int argc, char **argv);
int cmd_init(int argc, char **argv);

extern const struct gp_cli_command gp_cli_commands[];

#endif /* GP_CLI_H */
