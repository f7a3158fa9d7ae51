# Per-node Slurm resources from the YAML (partition, account, memory, time, cpus) and the file's
# `executor:`: the sbatch arguments of each node's array, their precedence (command line > node
# resources > the file's executor defaults > none) and the executor chosen without --executor.
. "$GP_TEST_SRC/lib.sh"
export FAKE_SLURM_AUTO=1
unset GRANPIPE_EXECUTOR
cat > p.yaml <<'Y'
name: res
executor: { type: slurm, partition: batch, account: proj, throttle: 3 }
sweep:
  v: [1.5, 2.5]
stages:
  src:
    use: test.source
    with: { value: "${v}" }
    resources: { threads: 2, timeout: 30, partition: short, memory: 500m, time: "90" }
  sink:
    use: test.sink
    needs: { items: src.item }
    resources: { cpus: 4, memory: 4G, account: other, timeout: 120 }
  plain:
    use: test.toy
Y
# the sbatch line of node $1
line() { grep -- "--job-name=gp-$1 " fake/sbatch.log || fail "no sbatch for $1: $(cat fake/sbatch.log)"; }
has() { line "$1" | grep -q -- " $2\( \|$\)" || fail "$1: no '$2' in: $(line "$1")"; }
hasnt() { ! line "$1" | grep -q -- "$2" || fail "$1: unexpected '$2' in: $(line "$1")"; }

"$GP" run p.yaml >run.log 2>&1 || fail "run without --executor: $(cat run.log)"
[ -s fake/sbatch.log ] || fail "executor: slurm in the file did not select Slurm: $(cat run.log)"
is "src[v=1.5]" succeeded && is "sink[v=2.5]" succeeded && is plain succeeded || fail "tasks: $(cat run.log)"
# src and plain are ready at once: one array each; the two sink tasks become ready as their src
# tasks finish, in one poll or in two (timing): one or two arrays, never mixed with another node
[ "$(grep -c -- "--job-name=gp-src " fake/sbatch.log)" = 1 ] || fail "one array for src: $(cat fake/sbatch.log)"
[ "$(grep -c -- "--job-name=gp-plain " fake/sbatch.log)" = 1 ] || fail "one array for plain: $(cat fake/sbatch.log)"
n_sink=$(grep -c -- "--job-name=gp-sink " fake/sbatch.log)
[ "$n_sink" -ge 1 ] && [ "$n_sink" -le 2 ] || fail "sink arrays: $(cat fake/sbatch.log)"
[ "$(grep -c . fake/sbatch.log)" = $((2 + n_sink)) ] || fail "an array of no known node: $(cat fake/sbatch.log)"
ok "executor: slurm in the file selects Slurm without --executor"
has src --array=0-1%3; has src --cpus-per-task=2; has src --time=90; has src --partition=short
has src --account=proj; has src --mem=500M
ok "node resources: partition, memory, time and cpus from threads; the file's account and throttle"
has sink --cpus-per-task=4; has sink --time=0:03:00; has sink --partition=batch
has sink --account=other; has sink --mem=4G
ok "resources.cpus, the timeout + 1 min walltime, the file's partition under a node's account"
has plain --cpus-per-task=1; has plain --partition=batch; has plain --account=proj
hasnt plain --mem; hasnt plain --time
ok "a node without resources gets the file's defaults and nothing else"

rm -rf .granpipe fake
mkdir -p fake
"$GP" run p.yaml --partition cli --account acli --mem 1G --time 5 --cpus-per-task 3 \
  --throttle 7 >run2.log 2>&1 || fail "run with overrides: $(cat run2.log)"
for n in src sink plain; do
  has $n --partition=cli; has $n --account=acli; has $n --mem=1G; has $n --time=5
  has $n --cpus-per-task=3
done
has src --array=0-1%7
ok "command-line options override the node resources and the file's defaults"

rm -rf .granpipe fake
mkdir -p fake
GRANPIPE_EXECUTOR=local "$GP" run p.yaml >run3.log 2>&1 || fail "GRANPIPE_EXECUTOR=local: $(cat run3.log)"
[ ! -e fake/sbatch.log ] || fail "GRANPIPE_EXECUTOR=local still used Slurm"
is plain succeeded || fail "local run"
rm -rf .granpipe
"$GP" run p.yaml --executor local >run4.log 2>&1 || fail "--executor local: $(cat run4.log)"
[ ! -e fake/sbatch.log ] || fail "--executor local still used Slurm"
ok "\$GRANPIPE_EXECUTOR and --executor override the file's executor"
check_store "after the resources tests"
done_tests
