/*
 * exec_spawner.c: the spawner process (see exec_spawner.h): request decoding, building the task
 * spec from the shared plan, forking tasks, reaping them and reporting back.
 */
#define _GNU_SOURCE /* signalfd */
#include "exec_spawner.h"
#include "exec_child.h"

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#define GP_SPAWN_MAX_MSG (1u << 20) /* a fan-in of several thousand inputs still fits */

struct gp_spawner {
    pid_t pid;
    int fd;
};

/* Request wire format: struct req_hdr, then NUL-terminated strings: attempt_dir, scratch_dir,
 * log_path, input paths. */
struct req_hdr {
    uint32_t task;
    int32_t attempt;
    uint32_t n_paths;
    uint32_t pad;
};

/* --- the coordinator's side ----------------------------------------------------------------- */

int gp_spawner_fd(const struct gp_spawner *sp)
{
    return sp->fd;
}

int gp_spawner_request(struct gp_spawner *sp, const struct gp_spawn_request *req)
{
    size_t len = sizeof(struct req_hdr) + strlen(req->attempt_dir) + strlen(req->scratch_dir) +
                 strlen(req->log_path) + 3;
    for (size_t i = 0; i < req->n_input_paths; i++) len += strlen(req->input_paths[i]) + 1;
    if (len > GP_SPAWN_MAX_MSG) {
        errno = EMSGSIZE;
        return -1;
    }
    char *buf = malloc(len), *p = buf + sizeof(struct req_hdr);
    if (!buf) return -1;
    struct req_hdr h = {(uint32_t)req->task, req->attempt, (uint32_t)req->n_input_paths, 0};
    memcpy(buf, &h, sizeof h);
    p = stpcpy(p, req->attempt_dir) + 1;
    p = stpcpy(p, req->scratch_dir) + 1;
    p = stpcpy(p, req->log_path) + 1;
    for (size_t i = 0; i < req->n_input_paths; i++) p = stpcpy(p, req->input_paths[i]) + 1;

    char control[CMSG_SPACE(sizeof(int))] = {0};
    struct iovec iov = {buf, len};
    struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1};
    m.msg_control = control;
    m.msg_controllen = sizeof control;
    struct cmsghdr *cm = CMSG_FIRSTHDR(&m);
    cm->cmsg_level = SOL_SOCKET;
    cm->cmsg_type = SCM_RIGHTS;
    cm->cmsg_len = CMSG_LEN(sizeof(int));
    memcpy(CMSG_DATA(cm), &req->progress_fd, sizeof(int));
    ssize_t sent;
    do sent = sendmsg(sp->fd, &m, MSG_NOSIGNAL);
    while (sent < 0 && errno == EINTR);
    free(buf);
    return sent == (ssize_t)len ? 0 : -1;
}

int gp_spawner_read(struct gp_spawner *sp, struct gp_spawn_reply *out)
{
    ssize_t got = recv(sp->fd, out, sizeof *out, MSG_DONTWAIT);
    if (got == (ssize_t)sizeof *out) return 1;
    if (got < 0 && (errno == EAGAIN || errno == EINTR)) return 0;
    return -1;
}

void gp_spawner_stop(struct gp_spawner *sp)
{
    if (!sp) return;
    close(sp->fd);
    int ws;
    while (waitpid(sp->pid, &ws, 0) < 0 && errno == EINTR) continue;
    free(sp);
}

/* --- the spawner's side --------------------------------------------------------------------- */

/* The task spec of one request: every pointer points into the request buffer or the plan. */
struct launch {
    struct gp_exec_task_spec spec;
    struct gp_exec_input *inputs;
    struct gp_exec_output *outputs;
    char **paths; /* output and outcome paths */
    size_t n_paths;
    const char **in_paths;
    const struct gp_exec_sweepval **sweep;
    size_t *n_sweep;
    struct gp_exec_sweepval *values;
    struct gp_plugins_cfg *cfg; /* filled from the task's canonical params */
};

static void launch_free(struct launch *l)
{
    for (size_t i = 0; i < l->n_paths; i++) free(l->paths[i]);
    free(l->paths);
    free(l->inputs);
    free(l->outputs);
    free(l->in_paths);
    free(l->sweep);
    free(l->n_sweep);
    free(l->values);
    gp_plugins_cfg_destroy(l->cfg);
}

static char *path_join(const char *dir, const char *name, const char *ext)
{
    size_t n = strlen(dir) + strlen(name) + strlen(ext) + 3;
    char *p = malloc(n);
    if (p) snprintf(p, n, "%s/%s.%s", dir, name, ext);
    return p;
}

/* Build l for plan task t from the decoded request; 0 or -1 (out of memory, bad request). */
static int launch_build(const struct gp_plan *plan, const struct gp_plan_task *t,
                        const char *attempt_dir, const char *scratch_dir, const char *const *in,
                        size_t n_in, struct launch *l)
{
    const struct gp_stage_desc *d = t->desc;
    size_t n_out = 0, n_art = 0, n_vals = 0;
    for (const struct gp_port_spec *p = d->ports; p->name; p++) n_out += p->dir == GP_PORT_OUT;
    for (size_t i = 0; i < t->n_inputs; i++) {
        n_art += t->inputs[i].n;
        for (size_t k = 0; k < t->inputs[i].n; k++) n_vals += t->inputs[i].from[k]->n_values;
    }
    if (n_art != n_in) return -1;
    l->paths = calloc(n_out + 1, sizeof *l->paths);
    l->outputs = calloc(n_out + 1, sizeof *l->outputs);
    l->inputs = calloc(t->n_inputs + 1, sizeof *l->inputs);
    l->in_paths = calloc(n_art + 1, sizeof *l->in_paths);
    l->sweep = calloc(n_art + 1, sizeof *l->sweep);
    l->n_sweep = calloc(n_art + 1, sizeof *l->n_sweep);
    l->values = calloc(n_vals + 1, sizeof *l->values);
    if (!l->paths || !l->outputs || !l->inputs || !l->in_paths || !l->sweep || !l->n_sweep ||
        !l->values)
        return -1;
    size_t o = 0;
    for (const struct gp_port_spec *p = d->ports; p->name; p++) {
        if (p->dir != GP_PORT_OUT) continue;
        l->outputs[o].port = p->name;
        if (!(l->outputs[o].path = l->paths[l->n_paths++] =
                  path_join(attempt_dir, p->name, p->format)))
            return -1;
        o++;
    }
    size_t a = 0, v = 0;
    for (size_t i = 0; i < t->n_inputs; i++) {
        const struct gp_plan_input *inp = &t->inputs[i];
        l->inputs[i].port = inp->port;
        l->inputs[i].n = inp->n;
        l->inputs[i].paths = &l->in_paths[a];
        l->inputs[i].sweep = &l->sweep[a];
        l->inputs[i].n_sweep = &l->n_sweep[a];
        for (size_t k = 0; k < inp->n; k++, a++) {
            const struct gp_plan_point *up = inp->from[k];
            l->in_paths[a] = in[a];
            l->sweep[a] = &l->values[v];
            l->n_sweep[a] = up->n_values;
            for (size_t s = 0; s < up->n_values; s++, v++) {
                l->values[v].name = up->values[s]->name;
                l->values[v].is_number = up->values[s]->is_number;
                l->values[v].value = up->values[s]->number;
            }
        }
    }
    char *outcome = path_join(attempt_dir, "outcome", "json");
    if (!outcome) return -1;
    l->paths[l->n_paths++] = outcome; /* calloc'd with room for the outputs and this */
    l->spec.key = t->key;
    l->spec.label = t->label;
    l->spec.desc = d;
    char err[512];
    char *params = gp_plan_task_params(t);
    enum gp_status st =
        params ? gp_plugins_cfg_from_json(d, params, &l->cfg, err, sizeof err) : GP_ENOMEM;
    free(params);
    if (st != GP_OK) return -1;
    l->spec.cfg = gp_plugins_cfg_data(l->cfg);
    l->spec.inputs = l->inputs;
    l->spec.n_inputs = t->n_inputs;
    l->spec.outputs = l->outputs;
    l->spec.n_outputs = n_out;
    l->spec.scratch_dir = scratch_dir;
    l->spec.outcome_path = outcome;
    l->spec.threads = t->threads > 0 ? t->threads : 1;
    l->spec.progress_fd = -1;
    l->spec.host_version = GP_VERSION;
    return 0;
}

struct child {
    pid_t pid;
    uint32_t task;
};

static void reply(int fd, uint32_t kind, uint32_t task, int32_t pid, int32_t status)
{
    struct gp_spawn_reply r = {kind, task, pid, status};
    ssize_t w;
    do w = send(fd, &r, sizeof r, MSG_NOSIGNAL);
    while (w < 0 && errno == EINTR);
}

static void handle_request(const struct gp_plan *plan, int sock, int sfd, char *buf, size_t len,
                           int progress_fd, struct child **kids, size_t *n_kids, size_t *cap)
{
    struct req_hdr h;
    if (len < sizeof h) return;
    memcpy(&h, buf, sizeof h);
    const char *strs[3];
    const char **in = calloc((size_t)h.n_paths + 1, sizeof *in);
    char *p = buf + sizeof h, *end = buf + len;
    int ok = in != NULL && h.task < gp_plan_task_count(plan);
    for (size_t i = 0; ok && i < 3 + (size_t)h.n_paths; i++) {
        char *z = memchr(p, '\0', (size_t)(end - p));
        if (!z) {
            ok = 0;
            break;
        }
        if (i < 3)
            strs[i] = p;
        else
            in[i - 3] = p;
        p = z + 1;
    }
    struct launch l = {0};
    const struct gp_plan_task *t = ok ? gp_plan_task(plan, h.task) : NULL;
    if (!ok || launch_build(plan, t, strs[0], strs[1], in, h.n_paths, &l) != 0) {
        reply(sock, GP_SPAWN_FAILED, h.task, 0, EINVAL);
    } else if (*n_kids == *cap &&
               !(*kids = realloc(*kids, (*cap = *cap ? 2 * *cap : 16) * sizeof **kids))) {
        reply(sock, GP_SPAWN_FAILED, h.task, 0, ENOMEM);
    } else {
        l.spec.progress_fd = progress_fd;
        pid_t pid = fork();
        if (pid == 0) {
            close(sock);
            close(sfd);
            sigset_t all;
            sigemptyset(&all);
            sigprocmask(SIG_SETMASK, &all, NULL);
            signal(SIGCHLD, SIG_DFL);
            gp_exec_child_main(&l.spec, strs[2], h.attempt); /* never returns */
        }
        if (pid < 0) {
            reply(sock, GP_SPAWN_FAILED, h.task, 0, errno);
        } else {
            (*kids)[(*n_kids)++] = (struct child){pid, h.task};
            reply(sock, GP_SPAWN_STARTED, h.task, pid, 0);
        }
    }
    launch_free(&l);
    free(in);
}

static void reap(int sock, struct child *kids, size_t *n_kids)
{
    int ws;
    pid_t pid;
    while ((pid = waitpid(-1, &ws, WNOHANG)) > 0)
        for (size_t i = 0; i < *n_kids; i++)
            if (kids[i].pid == pid) {
                reply(sock, GP_SPAWN_EXITED, kids[i].task, pid, ws);
                kids[i] = kids[--*n_kids];
                break;
            }
}

static _Noreturn void spawner_main(const struct gp_plan *plan, int sock)
{
    sigset_t chld;
    sigemptyset(&chld);
    sigaddset(&chld, SIGCHLD);
    sigprocmask(SIG_BLOCK, &chld, NULL);
    int sfd = signalfd(-1, &chld, SFD_CLOEXEC | SFD_NONBLOCK);
    signal(SIGINT, SIG_IGN); /* Ctrl-C is the coordinator's to handle */
    signal(SIGHUP, SIG_IGN);
    signal(SIGTERM, SIG_DFL);
    char *buf = malloc(GP_SPAWN_MAX_MSG);
    struct child *kids = NULL;
    size_t n_kids = 0, cap = 0;
    int open_sock = 1;
    while (buf && sfd >= 0 && (open_sock || n_kids)) {
        struct pollfd fds[2] = {{sfd, POLLIN, 0}, {open_sock ? sock : -1, POLLIN, 0}};
        if (poll(fds, 2, -1) < 0 && errno != EINTR) break;
        if (fds[0].revents) {
            struct signalfd_siginfo si;
            while (read(sfd, &si, sizeof si) > 0) continue;
            reap(sock, kids, &n_kids);
        }
        if (!(fds[1].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        char control[CMSG_SPACE(sizeof(int))];
        struct iovec iov = {buf, GP_SPAWN_MAX_MSG};
        struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1};
        m.msg_control = control;
        m.msg_controllen = sizeof control;
        ssize_t got = recvmsg(sock, &m, MSG_CMSG_CLOEXEC);
        if (got <= 0) {
            if (got < 0 && errno == EINTR) continue;
            open_sock = 0; /* the coordinator is done: finish reaping, then exit */
            continue;
        }
        int pfd = -1;
        struct cmsghdr *cm = CMSG_FIRSTHDR(&m);
        if (cm && cm->cmsg_type == SCM_RIGHTS) memcpy(&pfd, CMSG_DATA(cm), sizeof pfd);
        handle_request(plan, sock, sfd, buf, (size_t)got, pfd, &kids, &n_kids, &cap);
        if (pfd >= 0) close(pfd);
    }
    _exit(0);
}

struct gp_spawner *gp_spawner_start(const struct gp_plan *plan)
{
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) != 0) return NULL;
    struct gp_spawner *sp = calloc(1, sizeof *sp);
    if (!sp) {
        close(sv[0]);
        close(sv[1]);
        return NULL;
    }
    pid_t parent = getpid();
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        close(sv[0]);
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (getppid() != parent) _exit(1);
        spawner_main(plan, sv[1]);
    }
    close(sv[1]);
    if (pid < 0) {
        close(sv[0]);
        free(sp);
        return NULL;
    }
    int bufsize = 4 << 20; /* replies of thousands of quick tasks without blocking the spawner */
    setsockopt(sv[0], SOL_SOCKET, SO_RCVBUF, &bufsize, sizeof bufsize);
    sp->pid = pid;
    sp->fd = sv[0];
    return sp;
}
