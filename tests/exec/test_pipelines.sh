# Every shipped pipeline (pipelines/*.yaml) plans against the real stages, and the paper-figure
# pipelines expand to what they promise: heap-profiles to paper heaps at (1.5, 4) for several
# feeds, tumbler-start to a mixed and a segregated paper drum at (1.5, 4), heap-sigma-map to a
# grid holding the paper's points (R_d 1.5; R_rho 2, 4), phase-diagram-demo to a contours table
# from quick heaps, validation to the runs of docs/validation.md. Planning only: nothing runs.
. "$GP_TEST_SRC/lib.sh"
P="$GP_TEST_SRC/../../pipelines"
n=0
for f in "$P"/*.yaml; do
  "$GP" plan "$f" >"plan-$(basename "$f" .yaml).txt" 2>&1 || fail "plan of $(basename "$f"): $(tail -n 5 "plan-$(basename "$f" .yaml).txt")"
  n=$((n + 1))
done
for p in quickstart flux-fit phase-diagram phase-diagram-demo heap-sigma-map heap-profiles tumbler-ceq tumbler-start steel-glass validation; do
  [ -f "plan-$p.txt" ] || fail "pipelines/$p.yaml is missing"
done
ok "all $n pipelines/*.yaml plan"

nheap=$(grep -c '^  run     heap\[R_d=1.5,R_rho=4,c_bar=' plan-heap-profiles.txt)
[ "$nheap" -ge 3 ] || fail "heap-profiles: $nheap heaps at (1.5, 4), expected >= 3"
"$GP" describe dem.heap >heap.txt && grep -q '^  paper:' heap.txt || fail "dem.heap has no paper preset"
grep -q '^  run     report' plan-heap-profiles.txt || fail "heap-profiles has no report"
ok "heap-profiles: $nheap paper heaps at (R_d, R_rho) = (1.5, 4) -> bin -> report"

grep -q '^  run     tumbler\[init=mixed\]' plan-tumbler-start.txt && grep -q '^  run     tumbler\[init=segregated\]' plan-tumbler-start.txt \
  || fail "tumbler-start lacks a mixed or a segregated drum: $(cat plan-tumbler-start.txt)"
grep -q '^  run     tbin\[init=segregated\]' plan-tumbler-start.txt || fail "tumbler-start does not bin the drums"
ok "tumbler-start: mixed and segregated paper drums, binned for the core series"

for r in 2 4; do
  grep -q "^  run     heap\[R_d=1.5,R_rho=$r,c_bar=" plan-heap-sigma-map.txt || fail "heap-sigma-map has no heap at (1.5, $r)"
done
ok "heap-sigma-map's grid holds (R_d, R_rho) = (1.5, 2) and (1.5, 4)"

grep -q '^  run     map ' plan-phase-diagram-demo.txt || fail "phase-diagram-demo has no contours node"
[ "$(grep -c '^  run     heap\[' plan-phase-diagram-demo.txt)" -le 27 ] || fail "phase-diagram-demo plans more than 27 heaps"
ok "phase-diagram-demo: at most 27 quick heaps -> one contours table"
for r in 2 1.5; do
  [ "$(grep -c "^  run     heap\[R_d=$r,c_bar=" plan-validation.txt)" -ge 3 ] || fail "validation: fewer than 3 paper heaps at R_d $r"
  grep -q "^  run     fit\[R_d=$r\]" plan-validation.txt && grep -q "^  run     qfit\[R_d=$r\]" plan-validation.txt \
    || fail "validation: no paper and quick fit at R_d $r"
done
[ "$(grep -c '^  run     tumbler ' plan-validation.txt)" = 1 ] || fail "validation: not exactly one tumbler"
vkey=$(awk '$2 == "tumbler" { print $3 }' plan-validation.txt)
tkey=$(awk '$2 == "tumbler[init=mixed]" { print $3 }' plan-tumbler-start.txt)
[ -n "$vkey" ] && [ "$vkey" = "$tkey" ] || fail "validation's tumbler ($vkey) is not tumbler-start's mixed drum ($tkey)"
ok "validation: 3 paper heaps and a paper and quick fit per R_d; the tumbler is tumbler-start's mixed drum"
done_tests
