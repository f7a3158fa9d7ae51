/* cmd_stages.c: `granpipe stages` (what the search path provides) and `granpipe describe`. */
#include "cli.h"

#include <getopt.h>
#include <string.h>

static int parse_help(int argc, char **argv, const char *text, int n_args)
{
    static const struct option opts[] = {{"help", no_argument, NULL, 'h'}, {NULL, 0, NULL, 0}};
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'h') return gp_cli_usage(stdout, argv[0], text), 0;
        return gp_cli_usage(stderr, argv[0], text), 2;
    }
    if (argc - optind != n_args) return gp_cli_usage(stderr, argv[0], text), 2;
    return -1;
}

static const char stages_text[] =
    "Stage libraries are searched in $GRANPIPE_STAGE_PATH (colon-separated), the build tree\n"
    "and the install directory, never in the current directory. Libraries that cannot be used\n"
    "are listed with the reason.\n\n";

int cmd_stages(int argc, char **argv)
{
    int rc = parse_help(argc, argv, stages_text, 0);
    if (rc >= 0) return rc;
    struct gp_plugins *reg = gp_plugins_open(NULL);
    if (!reg) return gp_cli_fail("out of memory");
    gp_plugins_list(reg, stdout);
    printf("\nsearched:");
    for (size_t i = 0; i < gp_plugins_dir_count(reg); i++) printf(" %s", gp_plugins_dir(reg, i));
    printf("\n");
    gp_plugins_print_warnings(reg, stderr);
    gp_plugins_close(reg);
    return 0;
}

int cmd_describe(int argc, char **argv)
{
    int rc = parse_help(argc, argv, "Prints the stage's descriptor as YAML.\n\n", 1);
    if (rc >= 0) return rc;
    const char *name = argv[optind];
    struct gp_plugins *reg = gp_plugins_open(NULL);
    if (!reg) return gp_cli_fail("out of memory");
    const struct gp_stage_desc *d = gp_plugins_find(reg, name);
    if (d) {
        gp_plugins_describe(d, gp_plugins_library(reg, d), stdout);
        rc = 0;
    } else {
        const char *near = gp_plugins_suggest(reg, name);
        fprintf(stderr, "granpipe: error: no stage '%s'", name);
        if (near) fprintf(stderr, "; did you mean '%s'?", near);
        fprintf(stderr, "\n(see 'granpipe stages')\n");
        rc = 2;
    }
    gp_plugins_close(reg);
    return rc;
}
