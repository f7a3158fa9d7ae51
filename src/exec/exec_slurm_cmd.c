/* exec_slurm_cmd.c: Slurm job states and running the Slurm commands (see exec_slurm.h). */
#include "exec_slurm.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static const struct {
    const char *name;
    enum gp_slurm_state st;
} states[] = {
    {"PENDING", GP_SLURM_PENDING},
    {"CONFIGURING", GP_SLURM_PENDING},
    {"REQUEUED", GP_SLURM_PENDING},
    {"REQUEUE_HOLD", GP_SLURM_PENDING},
    {"REQUEUE_FED", GP_SLURM_PENDING},
    {"SUSPENDED", GP_SLURM_PENDING},
    {"RESIZING", GP_SLURM_PENDING},
    {"RUNNING", GP_SLURM_RUNNING},
    {"COMPLETING", GP_SLURM_RUNNING},
    {"SIGNALING", GP_SLURM_RUNNING},
    {"STAGE_OUT", GP_SLURM_RUNNING},
    {"COMPLETED", GP_SLURM_COMPLETED},
    {"FAILED", GP_SLURM_FAILED},
    {"TIMEOUT", GP_SLURM_TIMEOUT},
    {"OUT_OF_MEMORY", GP_SLURM_OUT_OF_MEMORY},
    {"NODE_FAIL", GP_SLURM_NODE_FAIL},
    {"CANCELLED", GP_SLURM_CANCELLED},
    {"PREEMPTED", GP_SLURM_PREEMPTED},
    {"BOOT_FAIL", GP_SLURM_BOOT_FAIL},
    {"DEADLINE", GP_SLURM_DEADLINE},
    {"SPECIAL_EXIT", GP_SLURM_FAILED},
    {"REVOKED", GP_SLURM_CANCELLED},
};

enum gp_slurm_state gp_slurm_state_parse(const char *text)
{
    size_t len = strcspn(text, " +\t\r\n"); /* "CANCELLED by 0", "CANCELLED+" */
    for (size_t i = 0; i < sizeof states / sizeof states[0]; i++)
        if (strlen(states[i].name) == len && !strncmp(states[i].name, text, len))
            return states[i].st;
    return GP_SLURM_UNKNOWN;
}

const char *gp_slurm_state_name(enum gp_slurm_state st)
{
    switch (st) {
    case GP_SLURM_UNKNOWN:
        return "UNKNOWN";
    case GP_SLURM_PENDING:
        return "PENDING";
    case GP_SLURM_RUNNING:
        return "RUNNING";
    case GP_SLURM_COMPLETED:
        return "COMPLETED";
    case GP_SLURM_FAILED:
        return "FAILED";
    case GP_SLURM_TIMEOUT:
        return "TIMEOUT";
    case GP_SLURM_OUT_OF_MEMORY:
        return "OUT_OF_MEMORY";
    case GP_SLURM_NODE_FAIL:
        return "NODE_FAIL";
    case GP_SLURM_CANCELLED:
        return "CANCELLED";
    case GP_SLURM_PREEMPTED:
        return "PREEMPTED";
    case GP_SLURM_BOOT_FAIL:
        return "BOOT_FAIL";
    case GP_SLURM_DEADLINE:
        return "DEADLINE";
    case GP_SLURM_VANISHED:
        return "VANISHED";
    }
    return "UNKNOWN";
}

int gp_slurm_state_terminal(enum gp_slurm_state st)
{
    return st >= GP_SLURM_COMPLETED;
}

struct capture {
    int fd;
    char *buf;
    size_t len, cap;
};

static void capture_read(struct capture *c)
{
    if (c->len + 4096 > c->cap && c->cap < (4u << 20)) {
        size_t cap = c->cap ? 2 * c->cap : 8192;
        char *b = realloc(c->buf, cap + 1);
        if (b) c->buf = b, c->cap = cap;
    }
    char sink[4096];
    char *dst = c->len + 4096 <= c->cap ? c->buf + c->len : sink;
    ssize_t got = read(c->fd, dst, 4096);
    if (got > 0 && dst != sink) c->len += (size_t)got;
    if (got == 0 || (got < 0 && errno != EINTR && errno != EAGAIN)) {
        close(c->fd);
        c->fd = -1;
    }
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int gp_slurm_command(char *const *argv, double timeout_s, char **out, char **err)
{
    int po[2], pe[2];
    if (pipe(po) != 0) return -1;
    if (pipe(pe) != 0) {
        close(po[0]), close(po[1]);
        return -1;
    }
    int ready[2];
    if (pipe(ready) != 0) {
        close(po[0]), close(po[1]), close(pe[0]), close(pe[1]);
        return -1;
    }
    fcntl(ready[1], F_SETFD, FD_CLOEXEC);
    pid_t pid = fork();
    if (pid == 0) {
        int devnull = open("/dev/null", O_RDONLY);
        if (devnull >= 0) dup2(devnull, STDIN_FILENO);
        dup2(po[1], STDOUT_FILENO);
        dup2(pe[1], STDERR_FILENO);
        close(po[0]), close(pe[0]), close(po[1]), close(pe[1]), close(ready[0]);
        signal(SIGPIPE, SIG_DFL);
        execvp(argv[0], argv);
        int e = errno;
        if (write(ready[1], &e, sizeof e) < 0) _exit(127);
        _exit(127);
    }
    close(po[1]), close(pe[1]), close(ready[1]);
    if (pid < 0) {
        close(po[0]), close(pe[0]), close(ready[0]);
        return -1;
    }
    struct capture c[2] = {{po[0], NULL, 0, 0}, {pe[0], NULL, 0, 0}};
    double deadline = now_s() + timeout_s;
    int killed = 0;
    while (c[0].fd >= 0 || c[1].fd >= 0) {
        struct pollfd pf[2];
        nfds_t n = 0;
        int idx[2];
        for (int i = 0; i < 2; i++)
            if (c[i].fd >= 0) pf[n].fd = c[i].fd, pf[n].events = POLLIN, idx[n++] = i;
        double left = deadline - now_s();
        if (left <= 0) {
            kill(pid, SIGKILL);
            killed = 1;
            break;
        }
        int rc = poll(pf, n, (int)(left * 1000) + 1);
        for (nfds_t k = 0; rc > 0 && k < n; k++)
            if (pf[k].revents) capture_read(&c[idx[k]]);
    }
    for (int i = 0; i < 2; i++)
        if (c[i].fd >= 0) close(c[i].fd);
    int ws = 0;
    while (waitpid(pid, &ws, 0) < 0 && errno == EINTR) continue;
    int exec_errno = 0;
    ssize_t got = read(ready[0], &exec_errno, sizeof exec_errno);
    close(ready[0]);
    for (int i = 0; i < 2; i++) {
        if (!c[i].buf) c[i].buf = malloc(1);
        if (c[i].buf) c[i].buf[c[i].len] = '\0';
    }
    if (out)
        *out = c[0].buf;
    else
        free(c[0].buf);
    if (err)
        *err = c[1].buf;
    else
        free(c[1].buf);
    if (got == (ssize_t)sizeof exec_errno) {
        errno = exec_errno;
        return -1;
    }
    if (killed) {
        errno = ETIMEDOUT;
        return -1;
    }
    return WIFEXITED(ws) ? WEXITSTATUS(ws) : 128 + WTERMSIG(ws);
}

int gp_slurm_shell_quote(const char *s, char *buf, size_t size)
{
    size_t o = 0;
    if (size < 3) return -1;
    buf[o++] = '\'';
    for (; *s; s++) {
        const char *piece = *s == '\'' ? "'\\''" : NULL;
        size_t n = piece ? 4 : 1;
        if (o + n + 2 > size) return -1;
        if (piece)
            memcpy(buf + o, piece, n);
        else
            buf[o] = *s;
        o += n;
    }
    buf[o++] = '\'';
    buf[o] = '\0';
    return 0;
}
