# lib.sh: the Slurm executor tests' helpers, on top of the executor tests' (tests/exec/lib.sh):
# a fake Slurm on PATH with its state in $WS/fake, fast polling, and waiting helpers.
. "$GP_TEST_SRC/../exec/lib.sh"
export FAKE_SLURM_DIR=$WS/fake PATH=$GP_TEST_SRC/fake:$PATH
export GRANPIPE_SLURM_POLL=${GRANPIPE_SLURM_POLL:-0.1,0.3} GRANPIPE_SLURM_GRACE=${GRANPIPE_SLURM_GRACE:-1}
mkdir -p "$FAKE_SLURM_DIR"
F=$GP_TEST_SRC/fake/fakectl
# wait_for CMD...: retry for 20 s until CMD succeeds
wait_for() { for _ in $(seq 1 200); do "$@" && return 0; sleep 0.1; done; return 1; }
# the status of the task with this label
st() { q "SELECT status FROM tasks WHERE label = '$1'"; }
# one field of the last task_failed event of a label
failed_field() { q "SELECT json_extract(e.payload, '\$.$2') FROM events e JOIN tasks t ON t.key = e.task_key WHERE t.label = '$1' AND e.kind = 'task_failed' ORDER BY e.seq DESC LIMIT 1"; }
# is LABEL STATUS: the task has that status now
is() { [ "$(st "$1")" = "$2" ]; }
