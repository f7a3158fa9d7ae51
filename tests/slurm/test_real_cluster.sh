# A real one-node Slurm (slurmctld, slurmd, munge from Debian; docs/slurm.md):
# start the daemons with a generated config, run a 20-task sweep on them (one task segfaults,
# one exceeds its time limit, one is cancelled with scancel, the coordinator is killed with -9
# and restarted mid-sweep), check the store, stop the daemons. Skips (exit 77) with a message
# where the daemons are not installed or cannot start. GP_SLURM_INSTALL=1 (as root) installs
# the packages first when they are missing.
. "$GP_TEST_SRC/../exec/lib.sh"
skip() { echo "SKIP: $*"; echo "0 passed, 0 failed, 1 skipped"; exit 77; }
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  if [ "${GP_SLURM_INSTALL:-0}" = 1 ] && [ "$(id -u)" = 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends slurmctld slurmd slurm-client munge >apt.log 2>&1 || skip "apt-get install of slurm failed: $(tail -2 apt.log)"
  else
    skip "slurmctld, slurmd or munged is not installed (apt-get install slurmctld slurmd slurm-client munge)"
  fi
fi
[ "$(id -u)" = 0 ] || skip "the one-node cluster needs root (SlurmUser=root)"
S=$WS/slurm
mkdir -p "$S/state" "$S/spool" "$S/log"
export SLURM_CONF=$S/slurm.conf
cat > "$SLURM_CONF" <<C
ClusterName=granpipe-ci
SlurmctldHost=localhost
AuthType=auth/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$S/state
SlurmdSpoolDir=$S/spool
SlurmctldPidFile=$S/slurmctld.pid
SlurmdPidFile=$S/slurmd.pid
SlurmctldLogFile=$S/log/slurmctld.log
SlurmdLogFile=$S/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MinJobAge=300
KillWait=5
MaxArraySize=1001
NodeName=localhost CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
C
started_munge=0
stop_daemons() {
  for f in "$S/slurmd.pid" "$S/slurmctld.pid"; do [ -s "$f" ] && kill "$(cat "$f")" 2>/dev/null; done
  [ $started_munge = 1 ] && [ -s /run/munge/munged.pid ] && kill "$(cat /run/munge/munged.pid)" 2>/dev/null
  sleep 1
}
trap 'stop_daemons; rm -rf "$WS"' EXIT
eval "orig_$(declare -f fail)"
fail() { stop_daemons; orig_fail "$@"; }
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  mkdir -p /run/munge && chown munge:munge /run/munge 2>/dev/null
  [ -f /etc/munge/munge.key ] || skip "no /etc/munge/munge.key"
  runuser -u munge -- munged >/dev/null 2>&1 || skip "munged does not start"
  started_munge=1
fi
# wait_for 'CONDITION' N: retry for N half seconds
wait_for() { for _ in $(seq 1 "$2"); do eval "$1" && return 0; sleep 0.5; done; return 1; }
wait_for 'munge -n | unmunge >/dev/null 2>&1' 20 || skip "munge does not work"
slurmctld -f "$SLURM_CONF" >"$S/log/ctld.out" 2>&1 || skip "slurmctld does not start: $(tail -3 "$S/log/slurmctld.log")"
slurmd -f "$SLURM_CONF" -N localhost >"$S/log/d.out" 2>&1 || skip "slurmd does not start: $(tail -3 "$S/log/slurmd.log")"
wait_for 'sinfo -h -o %T 2>/dev/null | grep -qx idle' 60 || skip "the node never became idle: $(sinfo 2>&1; tail -3 "$S/log/slurmd.log")"
ok "one-node Slurm up: $(sinfo -h -o '%P %a %D %T' | head -1)"

export GRANPIPE_SLURM_POLL=0.5,2 GRANPIPE_SLURM_GRACE=10
{
  echo "name: real"
  echo "sweep:"
  echo "  i: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17]"
  echo "stages:"
  echo "  nap:"
  echo "    use: test.sleep"
  echo '    with: { seconds: 1, tag: ${i} }'
  echo "  boom:"
  echo "    use: test.segfault"
  echo "  slow:"
  echo "    use: test.sleep"
  echo "    with: { seconds: 120, tag: 100 }"
  echo "    resources: { timeout: 3 }"
  echo "  victim:"
  echo "    use: test.sleep"
  echo "    with: { seconds: 120, tag: 200 }"
} > p.yaml
t0=$(date +%s)
"$GP" run p.yaml --executor slurm --keep-going --throttle 4 >run1.log 2>&1 &
pid=$!
jobof() { q "SELECT json_extract(e.payload, '\$.slurm_job') FROM events e JOIN tasks t ON t.key = e.task_key WHERE t.label = '$1' AND e.kind = 'task_started' ORDER BY e.seq DESC LIMIT 1" 2>/dev/null; }
wait_for '[ -n "$(jobof victim)" ]' 60 || fail "victim never submitted: $(cat run1.log)"
wait_for 'squeue -h -j "$(jobof victim)" -o %T 2>/dev/null | grep -q RUNNING' 120 || fail "victim never ran: $(squeue 2>&1 | head)"
scancel "$(jobof victim)" >scancel.log 2>&1 || fail "scancel $(jobof victim): $(cat scancel.log)"
wait_for 'squeue -h --states=all -j "$(jobof victim)" -o %T 2>/dev/null | grep -q CANCELLED' 60 || fail "scancel did not cancel: $(squeue -h --states=all -j "$(jobof victim)" 2>&1)"
wait_for '[ "$(q "SELECT count(*) FROM tasks WHERE stage = '"'"'test.sleep'"'"' AND status = '"'"'succeeded'"'"'")" -ge 3 ]' 120 || fail "no progress: $(cat run1.log)"
kill -9 $pid; wait $pid 2>/dev/null
check_store "after kill -9 of the coordinator"
ok "mid-sweep: victim cancelled with scancel, coordinator killed with -9"
"$GP" run p.yaml --executor slurm --keep-going --throttle 4 >run2.log 2>&1; rc=$?
[ $rc = 1 ] || fail "restarted run exit status $rc: $(cat run2.log)"
grep -q "adopted" run2.log || fail "the restarted run adopted nothing: $(cat run2.log)"
[ "$(q "SELECT count(*) FROM tasks WHERE node = 'nap' AND status = 'succeeded'")" = 17 ] || fail "naps: $(q "SELECT label, status FROM tasks")"
[ "$(q "SELECT count(*) FROM tasks WHERE status = 'succeeded' AND attempts = 1")" = 17 ] || fail "a nap ran twice: $(q "SELECT label, attempts FROM tasks")"
ok "restart adopts the jobs in flight; the 17 naps each ran exactly once"
[ "$(q "SELECT signal FROM tasks WHERE label = 'boom'")" = SIGSEGV ] || fail "boom: $(q "SELECT error FROM tasks WHERE label = 'boom'")"
[ "$(q "SELECT timeout FROM tasks WHERE label = 'slow'")" = 1 ] || fail "slow: $(q "SELECT error FROM tasks WHERE label = 'slow'")"
# (a failed task runs again on the next run, so the restart resubmitted the victim: look at
# its first failure)
[ "$(q "SELECT json_extract(e.payload, '\$.status') || ' ' || json_extract(e.payload, '\$.slurm_state') FROM events e JOIN tasks t ON t.key = e.task_key WHERE t.label = 'victim' AND e.kind = 'task_failed' ORDER BY e.seq LIMIT 1")" = "ECANCELED CANCELLED" ] || fail "victim: $(q "SELECT status, error_status, error FROM tasks WHERE label = 'victim'") $(cat scancel.log; cat .granpipe/logs/*.log | grep -i -B2 -A2 cancel | head -20)"
ok "segfault (SIGSEGV), time limit (timeout) and scancel (CANCELLED) fail their tasks"
"$GP" status | grep -q "Slurm jobs" || fail "status shows no Slurm jobs"
check_store "after the sweep"
ok "store consistent; sweep took $(( $(date +%s) - t0 )) s"
done_tests
