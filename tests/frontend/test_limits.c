/*
 * test_limits.c: the front end's limits on small hostile files, asserted on what is reported (not
 * on time): an alias bomb is refused at its budget, 100k levels of nesting at the depth limit, an
 * allocation failure says "out of memory", an unused sweep variable is a warning at its
 * declaration, and diagnostics print terminal controls escaped. The time bounds of the same
 * cases are in test_limits_perf.c (label perf).
 */
#include "gp_pipeline.h"
#include "gp_plugins.h"
#include "gp_test.h"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#if defined(__SANITIZE_ADDRESS__)
#define GP_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define GP_ASAN 1
#endif
#endif

static struct gp_plugins *reg;

/* The plan of text (NULL on errors); *d gets the diagnostics. */
static struct gp_plan *load(const char *text, struct gp_diags **d)
{
    *d = gp_diags_create(0);
    return gp_plan_load_text("/tmp/gp-fe-limits/p.yaml", text, strlen(text), reg, NULL, *d);
}

/* The first diagnostic of severity sev whose message contains want, or NULL. */
static const struct gp_diag *find(const struct gp_diags *d, int sev, const char *want)
{
    for (size_t i = 0; i < gp_diags_count(d); i++) {
        const struct gp_diag *x = gp_diags_get(d, i);
        if (x->severity == sev && strstr(x->msg, want)) return x;
    }
    return NULL;
}

/* levels lines `xK: &aK [*aK-1 x10]` under a first line of ten scalars: 10^levels nodes. */
static char *alias_bomb(int levels)
{
    size_t t_cap = 256 + (size_t)levels * 128;
    char *t = malloc(t_cap);
    size_t o = 0;
    gp_test_appendf(t, t_cap, &o, "name: bomb\nx0: &a0 [1,1,1,1,1,1,1,1,1,1]\n");
    for (int i = 1; i < levels; i++) {
        gp_test_appendf(t, t_cap, &o, "x%d: &a%d [", i, i);
        for (int k = 0; k < 10; k++) gp_test_appendf(t, t_cap, &o, "%s*a%d", k ? "," : "", i - 1);
        gp_test_appendf(t, t_cap, &o, "]\n");
    }
    gp_test_appendf(t, t_cap, &o, "stages: { m: { use: test.toy } }\n");
    return t;
}

GP_TEST(open_registry)
{
    reg = gp_plugins_open(NULL);
    GP_ASSERT(gp_plugins_find(reg, "test.toy"));
}

/* Six levels expand to 10^6 nodes (1.4 s and 170 MB before the budget): refused at the first
 * alias past 100000 copied nodes, line 6 (x4 copies its 10^4-node anchor ten times). */
GP_TEST(alias_budget)
{
    char *text = alias_bomb(6);
    struct gp_diags *d;
    struct gp_plan *p = load(text, &d);
    free(text);
    const struct gp_diag *x = find(d, GP_DIAG_ERROR, "alias expansion exceeds 100000 nodes");
    if (!x) gp_diags_print(d, stderr, 0);
    GP_ASSERT(!p);
    GP_ASSERT(x);
    GP_ASSERT_EQ_INT(x->line, 6);
    GP_ASSERT_EQ_INT(x->col, 38);
    GP_ASSERT_EQ_INT(gp_diags_error_count(d), 1);
    gp_diags_destroy(d);
}

/* 100k nested lists: stopped at the 65th level while reading (the old check ran on the finished
 * tree), one positioned error. */
GP_TEST(depth_limit_while_reading)
{
    size_t n = 100000;
    size_t text_cap = 2 * n + 64;
    char *text = malloc(text_cap);
    size_t o = 0;
    gp_test_appendf(text, text_cap, &o, "name: d\nstages:\n  a: ");
    memset(text + o, '[', n);
    memset(text + o + n, ']', n);
    strcpy(text + o + 2 * n, "\n");
    struct gp_diags *d;
    struct gp_plan *p = load(text, &d);
    free(text);
    const struct gp_diag *x = find(d, GP_DIAG_ERROR, "YAML nesting is deeper than 64 levels");
    if (!x) gp_diags_print(d, stderr, 0);
    GP_ASSERT(!p);
    GP_ASSERT(x);
    GP_ASSERT_EQ_INT(x->line, 3);
    GP_ASSERT_EQ_INT(x->col, 69);
    GP_ASSERT_EQ_INT(gp_diags_error_count(d), 1);
    gp_diags_destroy(d);
}

#ifndef GP_ASAN /* only the address-space test uses it, and it does not run under ASan */
static long vm_bytes(void)
{
    FILE *f = fopen("/proc/self/statm", "r");
    long pages = 0;
    if (f) {
        if (fscanf(f, "%ld", &pages) != 1) pages = 0;
        fclose(f);
    }
    return pages * sysconf(_SC_PAGESIZE);
}
#endif

/* A 2M-value sweep list read with 64 MB of address space to spare: the loader runs out of
 * memory and must say so (not "YAML syntax error: malformed input", not no error at all). */
GP_TEST(out_of_memory_reported)
{
#ifdef GP_ASAN
    fprintf(stderr, "skipped: an address-space limit does not work under AddressSanitizer\n");
#else
    size_t n = 2000000;
    size_t text_cap = n * 8 + 256;
    char *text = malloc(text_cap);
    GP_ASSERT(text);
    size_t o = 0;
    gp_test_appendf(text, text_cap, &o, "name: big\nsweep:\n  x: [");
    for (size_t i = 0; i < n; i++) gp_test_appendf(text, text_cap, &o, "%s%zu", i ? "," : "", i);
    gp_test_appendf(text, text_cap, &o, "]\nstages:\n  a: { use: test.toy, with: { n: ${x} } }\n");
    fflush(stderr);
    pid_t pid = fork();
    GP_ASSERT(pid >= 0);
    if (pid == 0) {
        struct gp_diags *d = gp_diags_create(0);
        struct rlimit rl = {(rlim_t)(vm_bytes() + (64L << 20)), RLIM_INFINITY};
        setrlimit(RLIMIT_AS, &rl);
        struct gp_plan *p = gp_plan_load_text("/tmp/gp-fe-limits/big.yaml", text, o, reg, NULL, d);
        const struct gp_diag *x = find(d, GP_DIAG_ERROR, "out of memory");
        if (p || !x) gp_diags_print(d, stderr, 0);
        _exit(!p && x && !find(d, GP_DIAG_ERROR, "syntax error") ? 0 : 1);
    }
    int st = 0;
    waitpid(pid, &st, 0);
    free(text);
    GP_ASSERT_MSG(WIFEXITED(st) && WEXITSTATUS(st) == 0,
                  "the child did not report out of memory (status %d)", st);
#endif
}

GP_TEST(unused_sweep_variable_warns)
{
    const char *text = "name: u\n"
                       "sweep:\n"
                       "  used: [1, 2]\n"
                       "  spare: [3, 4]\n"
                       "stages:\n"
                       "  a: { use: test.toy, with: { n: ${used} } }\n";
    struct gp_diags *d;
    struct gp_plan *p = load(text, &d);
    const struct gp_diag *x = find(d, GP_DIAG_WARNING, "sweep variable 'spare' is not used");
    if (!p || !x) gp_diags_print(d, stderr, 0);
    GP_ASSERT(p);
    GP_ASSERT(x);
    GP_ASSERT_EQ_INT(x->line, 4);
    GP_ASSERT_EQ_INT(x->col, 3);
    GP_ASSERT_EQ_INT(gp_diags_warning_count(d), 1);
    GP_ASSERT_EQ_INT(gp_plan_task_count(p), 2);
    gp_plan_destroy(p);
    gp_diags_destroy(d);
}

/* An escape sequence, a C1 CSI and a right-to-left override in a stage name, and a raw ESC in a
 * --set value's source line: printed as \xNN, the caret still under its column. */
GP_TEST(diagnostics_escape_controls)
{
    const char *text = "name: e\n"
                       "stages:\n"
                       "  a: { use: \"x\\e[2J\\u009b\\u202ey\" }\n";
    struct gp_diags *d;
    struct gp_plan *p = load(text, &d);
    GP_ASSERT(!p);
    gp_diags_add(d, GP_DIAG_ERROR, "f\033]0;title\007.yaml", 0, 0, "hint \033[5m", "msg \377");
    char *out = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&out, &len);
    gp_diags_print(d, f, 0);
    fclose(f);
    GP_ASSERT_CONTAINS(out, "unknown stage 'x\\x1b[2J\\xc2\\x9b\\xe2\\x80\\xaey'");
    GP_ASSERT_CONTAINS(out, "f\\x1b]0;title\\x07.yaml: error: msg \\xff");
    GP_ASSERT_CONTAINS(out, "hint: hint \\x1b[5m");
    for (size_t i = 0; i < len; i++)
        GP_ASSERT_MSG((unsigned char)out[i] >= 0x20 || out[i] == '\n',
                      "control byte 0x%02x at %zu of the output", (unsigned char)out[i], i);
    free(out);

    /* a source line with a raw control character: the caret moves by the escape's width */
    struct gp_diags *d2 = gp_diags_create(0);
    gp_diags_set_source(d2, "s.yaml", "k: \033v\n", 6);
    gp_diags_add(d2, GP_DIAG_ERROR, "s.yaml", 1, 5, NULL, "here");
    f = open_memstream(&out, &len);
    gp_diags_print(d2, f, 0);
    fclose(f);
    GP_ASSERT_CONTAINS(out, "    k: \\x1bv\n           ^\n");
    free(out);
    gp_diags_destroy(d2);
    gp_diags_destroy(d);
}

/* The declared-twice checks of a stage's tables name the second of a pair, as before. */
GP_TEST(declared_twice_messages)
{
    struct gp_stage_desc d = *gp_plugins_find(reg, "test.toy");
    struct gp_param_spec ps[4] = {
        {"a", GP_PARAM_DOUBLE, 0, NULL, 0, 1, "", NULL, 0, ""},
        {"b", GP_PARAM_DOUBLE, 0, NULL, 0, 1, "", NULL, 0, ""},
        {"a", GP_PARAM_DOUBLE, 0, NULL, 0, 1, "", NULL, 0, ""},
        {0},
    };
    d.params = ps;
    d.presets = NULL;
    char err[2048];
    GP_ASSERT(gp_plugins_check_desc(&d, NULL, err, sizeof err) != GP_OK);
    GP_ASSERT_CONTAINS(err, "parameter 'a' is declared twice");
    ps[2].name = "c";
    GP_ASSERT_MSG(gp_plugins_check_desc(&d, NULL, err, sizeof err) == GP_OK, "%s", err);
    struct gp_port_spec ports[3] = {d.ports[0], d.ports[0], {0}};
    d.ports = ports;
    GP_ASSERT(gp_plugins_check_desc(&d, NULL, err, sizeof err) != GP_OK);
    GP_ASSERT_CONTAINS(err, "is declared twice");
}

GP_TEST(close_registry)
{
    gp_plugins_close(reg);
}

GP_TEST_MAIN(open_registry, alias_budget, depth_limit_while_reading, out_of_memory_reported,
             unused_sweep_variable_warns, diagnostics_escape_controls, declared_twice_messages,
             close_registry)
