# I/O failure (ENOSPC, EIO) in the coordinator: its writes, fsyncs, syncfs and renames under the
# store (artifact ingestion and SQLite commits), injected with the gp_iofail.so LD_PRELOAD shim at
# the N-th call for N spread over every call a run makes; then a full disk for the workers' artifact
# writes (a tiny tmpfs; skipped when mount is not allowed). Every faulty run must end without a
# crash, say what failed when it fails, leave a consistent store (integrity_check, verify, no result
# recorded twice, no earlier result lost), and a rerun without the fault must complete.
# Env: IOFAIL_TRIALS (default 40), GP_REPORT (optional file for "io_faults=K ...").
. "$GP_TEST_SRC/lib.sh"
: "${GP_IOFAIL_SO:?}"
export ASAN_OPTIONS=${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}verify_asan_link_order=0
TRIALS=${IOFAIL_TRIALS:-40}
pipeline() { # FILE N: N test.source tasks and a fan-in sink
  { echo "name: io"; echo "sweep:"; printf "  i: [1"; for k in $(seq 2 "$2"); do printf ", %d" "$k"; done; echo "]"
    echo "stages:"; echo "  src:"; echo "    use: test.source"; echo '    with: { value: ${i} }'
    echo "  sink:"; echo "    use: test.sink"; echo "    over: [i]"; echo "    needs: { items: src.item }"; } > "$1"
}
pipeline base.yaml 3
pipeline full.yaml 8
"$GP" run base.yaml >base.log 2>&1 || fail "base run: $(tail -3 base.log)"
q "SELECT key FROM tasks WHERE status='succeeded' ORDER BY key" > base.keys
mkdir template && cp -a .granpipe template/
# how many calls does a clean run make?
rm -rf .granpipe && cp -a template/.granpipe .
GP_IOFAIL_REPORT=$PWD/count.txt GP_IOFAIL_PATH=/.granpipe/ LD_PRELOAD=$GP_IOFAIL_SO "$GP" run full.yaml >count.log 2>&1 || fail "counting run failed: $(tail -3 count.log)"
total=$(sed -n 's/^calls=\([0-9]*\).*/\1/p' count.txt)
[ "${total:-0}" -gt 5 ] || fail "the shim saw only ${total:-0} calls"
echo "  a clean run makes $total write/fsync/rename calls under the store"
failed_runs=0 absorbed=0 injected=0
: > absorbed.txt
for t in $(seq 1 "$TRIALS"); do
  n=$(( (t - 1) * total / TRIALS + 1 ))
  e=ENOSPC; [ $((t % 2)) = 0 ] && e=EIO
  sticky=$((t % 3 == 0))
  rm -rf .granpipe report.txt && cp -a template/.granpipe .
  GP_IOFAIL_REPORT=$PWD/report.txt GP_IOFAIL_PATH=/.granpipe/ GP_IOFAIL_AT=$n GP_IOFAIL_ERRNO=$e GP_IOFAIL_STICKY=$sticky \
    LD_PRELOAD=$GP_IOFAIL_SO "$GP" run full.yaml >"t$t.log" 2>&1
  rc=$?
  what="trial $t ($e at call $n of $total, sticky=$sticky)"
  nf=$(sed -n 's/.*failed=\([0-9]*\).*/\1/p' report.txt)
  first=$(sed -n 's/.*first=//p' report.txt)
  injected=$((injected + ${nf:-0}))
  [ "$rc" -lt 128 ] || fail "$what: crashed (exit $rc): $(tail -5 "t$t.log")"
  if [ "$rc" != 0 ]; then
    failed_runs=$((failed_runs + 1))
    grep -Eqi "no space left|input/output error|disk I/O error|disk is full|database or disk" "t$t.log" ||
      fail "$what: exit $rc without a clear message: $(tail -5 "t$t.log")"
  elif [ "${nf:-0}" -gt 0 ]; then
    absorbed=$((absorbed + 1)); echo "$what: exit 0 after $nf failed call(s), first $first" >> absorbed.txt
  fi
  check_store "$what"
  q "SELECT key FROM tasks WHERE status='succeeded' ORDER BY key" > now.keys
  [ -z "$(comm -23 base.keys now.keys)" ] || fail "$what: an earlier result was lost"
  "$GP" run full.yaml >"r$t.log" 2>&1 || fail "$what: the rerun failed: $(tail -5 "r$t.log")"
  [ "$(q "SELECT count(*) FROM tasks WHERE status='succeeded'")" = 10 ] || fail "$what: the rerun left tasks undone"
  check_store "$what, after the rerun"
done
echo "  $TRIALS trials, $injected calls failed: $failed_runs runs failed with a clear message, $absorbed ended 0"
[ -s absorbed.txt ] && sed 's/^/  absorbed: /' absorbed.txt | head -20
ok "ENOSPC/EIO at $TRIALS points of a run: no crash, clear errors, consistent store, reruns complete"

# a full file system for the workers' artifacts: a tiny tmpfs as the store
tmpfs_runs=0
mkdir mnt
if mount -t tmpfs -o size=1200k tmpfs mnt 2>/dev/null; then
  trap 'umount "$WS/mnt" 2>/dev/null; rm -rf "$WS"' EXIT
  printf 'name: big\nsweep:\n  i: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]\nstages:\n  src:\n    use: test.source\n    with: { value: ${i}, tag: "%s" }\n' \
    "$(head -c 150000 /dev/zero | tr '\0' 'x')" > big.yaml
  GRANPIPE_STORE=$PWD/mnt/st "$GP" run big.yaml -j 2 >big.log 2>&1
  rc=$?
  tmpfs_runs=1
  [ "$rc" -lt 128 ] || fail "full tmpfs: crashed (exit $rc)"
  [ "$rc" != 0 ] || fail "full tmpfs: 20 x 150 kB fit in 1.2 MB?"
  grep -Eqi "no space left|disk is full|database or disk|cannot write" big.log || fail "full tmpfs: no clear message: $(tail -5 big.log)"
  [ "$(sqlite3 mnt/st/store.db 'PRAGMA integrity_check')" = ok ] || fail "full tmpfs: integrity_check"
  GRANPIPE_STORE=$PWD/mnt/st "$GP" verify >v.log 2>&1 || fail "full tmpfs: verify: $(cat v.log)"
  done_before=$(GRANPIPE_STORE=$PWD/mnt/st "$GP" query "SELECT count(*) FROM tasks WHERE status='succeeded'" --csv | tail -1 | tr -d "\r")
  # make room: move the store to a big disk and finish there
  cp -a mnt/st bigstore && umount mnt
  GRANPIPE_STORE=$PWD/bigstore "$GP" run big.yaml -j 2 >big2.log 2>&1 || fail "after the full disk, the rerun failed: $(tail -5 big2.log)"
  n=$(GRANPIPE_STORE=$PWD/bigstore "$GP" query "SELECT count(*) FROM tasks WHERE status='succeeded'" --csv | tail -1 | tr -d "\r")
  [ "$n" = 20 ] || fail "rerun after the full disk: $n of 20 succeeded"
  GRANPIPE_STORE=$PWD/bigstore "$GP" verify >v.log 2>&1 || fail "verify after the full disk: $(cat v.log)"
  ok "a full tmpfs: clear error after $done_before results, store consistent, the rerun completes"
else
  echo "  (tmpfs not mountable here: the full-disk case is covered by the shim only)"
fi
[ -n "${GP_REPORT:-}" ] && echo "io_faults=$injected io_trials=$TRIALS io_failed_runs=$failed_runs io_absorbed=$absorbed tmpfs_runs=$tmpfs_runs" >> "$GP_REPORT"
done_tests
