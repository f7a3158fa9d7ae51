# Allocation failure on the N-th call through the host API (GRANPIPE_FAIL_ALLOC_AT=N), N = 1, 2,
# ... until the run succeeds, for test.allocs (21 allocations) and the mixture stage: every failing
# run fails cleanly (task_failed ENOMEM, no signal, a message), the store stays consistent, and the
# first N past the last allocation succeeds. GP_REPORT (optional): file for "alloc_faults=K".
. "$GP_TEST_SRC/lib.sh"
faults=0
loop_stage() { # NAME YAML-BODY MAX
  local name=$1 body=$2 max=$3 n
  rm -rf .granpipe
  printf 'name: %s\nstages:\n%s\n' "$name" "$body" > "$name.yaml"
  for n in $(seq 1 "$max"); do
    GRANPIPE_FAIL_ALLOC_AT=$n "$GP" run "$name.yaml" >"$name-$n.log" 2>&1
    rc=$?
    if [ $rc = 0 ]; then
      [ "$n" -gt 1 ] || fail "$name: no allocation failed at N=1"
      check_store "$name N=$n (first clean run)"
      echo "  $name: $((n - 1)) injected allocation failures, clean at N=$n"
      return 0
    fi
    faults=$((faults + 1))
    [ $rc = 1 ] || fail "$name N=$n: exit status $rc (want 1): $(tail -3 "$name-$n.log")"
    st=$(q "SELECT error_status || '|' || coalesce(signal, '') FROM tasks WHERE node = 'a'")
    [ "$st" = "ENOMEM|" ] || fail "$name N=$n: task recorded as '$st', want ENOMEM without a signal: $(tail -3 "$name-$n.log")"
    grep -Eqi "memory|alloc" "$name-$n.log" || fail "$name N=$n: no clear message: $(tail -3 "$name-$n.log")"
    check_store "$name N=$n"
  done
  fail "$name: still failing at N=$max"
}
loop_stage allocs "  a:
    use: test.allocs
    with: { count: 20 }" 40
ok "test.allocs: every one of 22 allocation failures is a clean ENOMEM task failure; N=23 succeeds"
loop_stage mix "  a:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 2, c_l: 0.3 }" 40
ok "mixture: allocation failures are clean ENOMEM failures until it succeeds"
[ -n "${GP_REPORT:-}" ] && echo "alloc_faults=$faults" >> "$GP_REPORT"
done_tests
