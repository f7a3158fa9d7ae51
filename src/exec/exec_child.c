/* exec_child.c: process set-up of a forked task (see exec_child.h). */
#include "exec_child.h"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

_Noreturn void gp_exec_child_main(const struct gp_exec_task_spec *spec, const char *log_path,
                                  int attempt)
{
    pid_t parent = getppid();
    setpgid(0, 0); /* Ctrl-C reaches the coordinator only; it forwards SIGTERM */
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(1); /* the coordinator died before prctl */
    signal(SIGINT, SIG_IGN);
    signal(SIGHUP, SIG_IGN);

    /* the coordinator created the log inside the store (gp_store_open_file); O_NOFOLLOW: a
     * link put there since is not appended to */
    int fd = open(log_path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd >= 0) {
        dup2(fd, STDOUT_FILENO);
        dup2(fd, STDERR_FILENO);
        close(fd);
    }
    int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) {
        dup2(devnull, STDIN_FILENO);
        close(devnull);
    }
    char threads[16];
    snprintf(threads, sizeof threads, "%d", spec->threads > 0 ? spec->threads : 1);
    setenv("OMP_NUM_THREADS", threads, 1);

    time_t now = time(NULL);
    struct tm tm;
    char stamp[64];
    localtime_r(&now, &tm);
    strftime(stamp, sizeof stamp, "%Y-%m-%d %H:%M:%S", &tm);
    char host[256] = "?";
    gethostname(host, sizeof host - 1);
    fprintf(stderr, "=== %s attempt %d: %s (stage %s %s) pid %d on %s\n", stamp, attempt,
            spec->label, spec->desc->name, spec->desc->version, (int)getpid(), host);
    fflush(stderr);

    int rc = gp_exec_task_run(spec);
    fflush(NULL);
    _exit(rc == GP_OK ? 0 : 1);
}
