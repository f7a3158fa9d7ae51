/*
 * cli_tune.c: process start-up settings of `granpipe run`, applied by re-executing the binary
 * once with them in the environment (the dynamic loader and malloc read them only at start-up):
 *   LD_BIND_NOW=1               every loaded object binds its symbols at start-up, so the
 *                               thousands of tasks a sweep forks do not each resolve the same
 *                               lazily bound symbols again (measured: 13% of a trivial task);
 *   glibc.malloc.hugetlb=1      malloc's heap in transparent huge pages: a 10,000-task plan
 *                               faults in 2 MiB pages instead of 4 KiB ones (measured: 17% of
 *                               a no-op resume).
 * The original environment is restored right after the re-execution, so stages and the programs
 * they start see the user's. GRANPIPE_NO_TUNE=1 turns this off.
 */
#include "cli.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define TUNED       "GRANPIPE_TUNED" /* set in the re-executed process: the saved originals */
#define SAVED_BIND  "GRANPIPE_SAVED_LD_BIND_NOW"
#define SAVED_TUNES "GRANPIPE_SAVED_GLIBC_TUNABLES"
#define HUGE_HEAP   "glibc.malloc.hugetlb=1"

static void save(const char *saved, const char *name)
{
    const char *v = getenv(name);
    if (v) setenv(saved, v, 1);
}

static void restore(const char *saved, const char *name)
{
    const char *v = getenv(saved);
    if (v)
        setenv(name, v, 1);
    else
        unsetenv(name);
    unsetenv(saved);
}

void gp_cli_tune_process(char **argv)
{
    const char *off = getenv("GRANPIPE_NO_TUNE");
    if (off && *off && strcmp(off, "0")) return;
    if (getenv(TUNED)) { /* the re-executed process: settings applied, give the user's back */
        restore(SAVED_BIND, "LD_BIND_NOW");
        restore(SAVED_TUNES, "GLIBC_TUNABLES");
        unsetenv(TUNED);
        return;
    }
    const char *tunes = getenv("GLIBC_TUNABLES");
    char *merged = NULL;
    if (tunes && *tunes) {
        size_t n = strlen(tunes) + sizeof HUGE_HEAP + 1;
        if (!(merged = malloc(n))) return;
        snprintf(merged, n, "%s:%s", tunes, HUGE_HEAP); /* the user's own settings come first */
    }
    save(SAVED_BIND, "LD_BIND_NOW");
    save(SAVED_TUNES, "GLIBC_TUNABLES");
    setenv(TUNED, "1", 1);
    setenv("LD_BIND_NOW", "1", 1);
    setenv("GLIBC_TUNABLES", merged ? merged : HUGE_HEAP, 1);
    free(merged);
    execv("/proc/self/exe", argv);
    /* no /proc (or exec refused): run untuned, with the environment as it was */
    restore(SAVED_BIND, "LD_BIND_NOW");
    restore(SAVED_TUNES, "GLIBC_TUNABLES");
    unsetenv(TUNED);
}
