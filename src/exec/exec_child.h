/*
 * exec_child.h: the first code a forked task process runs. It detaches from the coordinator's
 * terminal signals (own process group), dies with the coordinator (PR_SET_PDEATHSIG), sends its
 * output to the task log, sizes OpenMP, runs the task and exits with _exit().
 */
#ifndef GP_EXEC_CHILD_H
#define GP_EXEC_CHILD_H

#include "exec_task.h"

/* Never returns: exits 0 when the task succeeded, 1 otherwise. */
_Noreturn void gp_exec_child_main(const struct gp_exec_task_spec *spec, const char *log_path,
                                  int attempt);

#endif /* GP_EXEC_CHILD_H */
