# `granpipe gc`: by default every succeeded task is kept, so gc after a run of another pipeline
# removes nothing of the first; --keep FILE and --older-than narrow what is kept; the dry run
# lists labels and sizes; removing a DEM artifact (or one above --confirm-above) is refused
# without --yes when stdin is not a terminal.
. "$GP_TEST_SRC/lib.sh"
cat > a.yaml <<'Y'
name: a
sweep:
  x: [1, 2]
stages:
  toy:
    use: test.toy
    with: { x: "${x}" }
Y
cat > b.yaml <<'Y'
name: b
stages:
  other:
    use: test.toy
    with: { x: 7, n: 9 }
Y
"$GP" run a.yaml >run.log 2>&1 || fail "run a: $(cat run.log)"
"$GP" run b.yaml >run.log 2>&1 || fail "run b: $(cat run.log)"
n_obj() { find .granpipe/objects -type f | wc -l; }
[ "$(n_obj)" = 3 ] || fail "expected 3 objects, found $(n_obj)"
"$GP" gc </dev/null >gc.txt 2>&1 || fail "gc: $(cat gc.txt)"
[ "$(n_obj)" = 3 ] || fail "gc after a run of another pipeline removed $((3 - $(n_obj))) objects of the first: $(cat gc.txt)"
grep -q "^gc: removed 0 objects" gc.txt || fail "gc says: $(cat gc.txt)"
"$GP" plan a.yaml | grep -q "^0 to run, 2 cached" || fail "a is no longer cached after gc"
ok "gc keeps every succeeded task by default (a run of b leaves a's results)"
# an orphan object (no task records it) goes
mkdir -p .granpipe/objects/ab
orphan=.granpipe/objects/ab/ab$(printf '0%.0s' $(seq 62))
echo junk >"$orphan"
"$GP" gc </dev/null >gc.txt 2>&1 || fail "gc orphan: $(cat gc.txt)"
[ -e "$orphan" ] && fail "the orphan is still there"
grep -q "(orphan: no task records it)" gc.txt || fail "orphan not reported: $(cat gc.txt)"
ok "an orphan file is removed by default"
"$GP" gc --keep b.yaml --dry-run </dev/null >dry.txt 2>&1 || fail "dry run: $(cat dry.txt)"
grep -q "^would remove .*B  toy\[x=1\] (test.toy, result)  [0-9a-f]\{12\}$" dry.txt &&
  grep -q "toy\[x=2\] (test.toy, result)" dry.txt || fail "dry run lists no labels: $(cat dry.txt)"
grep -q "^gc: would remove 2 objects" dry.txt || fail "dry run summary: $(cat dry.txt)"
[ "$(n_obj)" = 3 ] || fail "the dry run removed objects"
ok "the dry run lists labels, stage, port and sizes"
"$GP" gc --keep b.yaml --confirm-above 10 </dev/null >big.txt 2>&1; rc=$?
[ $rc = 2 ] || fail "gc of artifacts above --confirm-above without --yes: exit $rc: $(cat big.txt)"
grep -q "pass --yes to remove them" big.txt || fail "refusal message: $(cat big.txt)"
[ "$(n_obj)" = 3 ] || fail "the refused gc removed objects"
ok "large artifacts are not removed without --yes when stdin is not a terminal"
"$GP" gc --keep b.yaml >gc.txt 2>&1 </dev/null || fail "gc --keep b: $(cat gc.txt)"
[ "$(n_obj)" = 1 ] || fail "gc --keep b left $(n_obj) objects"
"$GP" plan b.yaml | grep -q "^0 to run, 1 cached" || fail "b is no longer cached"
"$GP" plan a.yaml | grep -q "^2 to run, 0 cached" || fail "a should run again"
ok "--keep b.yaml keeps only b's tasks"
"$GP" run a.yaml >run.log 2>&1 || fail "rerun a: $(cat run.log)"
sleep 2
"$GP" run b.yaml --set other.n=8 >run.log 2>&1 || fail "run b (n=8): $(cat run.log)"
"$GP" gc --older-than 1s </dev/null >gc.txt 2>&1 || fail "gc --older-than: $(cat gc.txt)"
grep -q "^gc: removed 3 objects" gc.txt || fail "gc --older-than 1s: $(cat gc.txt)"
"$GP" plan b.yaml --set other.n=8 | grep -q "^0 to run, 1 cached" || fail "the recent task went"
"$GP" gc --older-than 3x 2>err.txt; [ $? = 2 ] && grep -q "duration" err.txt || fail "bad duration: $(cat err.txt)"
ok "--older-than keeps only what was used recently"
# a DEM trajectory: tiny heap
cat > h.yaml <<'Y'
name: h
stages:
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 4, c_l: 0.3 }
  heap:
    use: dem.heap
    needs: { species: mix.species }
    with: { W: 0.04, W_f: 0.01, T: 0.0075, q: 2.4e-4, duration: 0.3, freeze_depth: 0.012,
            feed_gap: 0.008, frame_dt: 0.05 }
    resources: { threads: 1 }
Y
"$GP" run h.yaml -j 1 >run.log 2>&1 || fail "tiny heap: $(cat run.log)"
traj=.granpipe/$(q "SELECT path FROM artifacts WHERE label = 'heap' AND port = 'trajectory'")
[ -f "$traj" ] || fail "no heap trajectory"
"$GP" gc --keep b.yaml </dev/null >dem.txt 2>&1; rc=$?
[ $rc = 2 ] || fail "gc of a DEM trajectory without --yes: exit $rc: $(cat dem.txt)"
grep -q "heap (dem.heap, trajectory)" dem.txt && grep -q "DEM or large artifact" dem.txt ||
  fail "refusal does not name the heap: $(cat dem.txt)"
[ -f "$traj" ] || fail "the refused gc removed the trajectory"
"$GP" gc --keep b.yaml --keep-runs 1 --yes </dev/null >dem.txt 2>&1 || fail "gc --yes: $(cat dem.txt)"
[ -f "$traj" ] || fail "--keep-runs 1 should keep the heap of the last run"
"$GP" gc --keep b.yaml --yes </dev/null >dem.txt 2>&1 || fail "gc --yes: $(cat dem.txt)"
[ -f "$traj" ] && fail "gc --yes left the trajectory"
grep -q "^removed .* heap (dem.heap, trajectory)" dem.txt || fail "gc --yes says: $(cat dem.txt)"
"$GP" verify >verify.log 2>&1 || fail "verify after gc: $(cat verify.log)"
ok "a DEM trajectory needs --yes; with it, it is removed"
done_tests
