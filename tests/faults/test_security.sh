# Security: stage libraries load only from trusted directories (owner, permissions) and never
# from the current directory by default; path parameters cannot leave the workspace unless the
# stage allows it (GP_PARAM_PATH_ESCAPE), symlinks included; a damaged artifact is found by
# verify and run again, never reused; a damaged database is reported, never crashes granpipe.
# (The query surface's refusal of every write is tested by tests/exec/test_cli.sh and the store
# tests.)
. "$GP_TEST_SRC/lib.sh"
LIB=$GP_TEST_STAGE_DIR/test_basic.so
[ -f "$LIB" ] || fail "no $LIB"
# a recomputed artifact legitimately gives its key a second task_succeeded: no duplicate check here
store_ok() {
  [ "$(sqlite3 .granpipe/store.db 'PRAGMA integrity_check')" = ok ] || fail "integrity_check: $1"
  "$GP" verify >verify.log 2>&1 || fail "verify ($1): $(cat verify.log)"
}
stages_with() { GRANPIPE_STAGE_PATH=$1 "$GP" stages >stages.out 2>&1; grep -q "test\.toy" stages.out; }

# --- library trust
mkdir -p lib && cp "$LIB" lib/ && chmod 755 lib && chmod 644 lib/test_basic.so
stages_with "$PWD/lib" || fail "a library in a safe directory is not loaded: $(cat stages.out)"
chmod 777 lib
stages_with "$PWD/lib" && fail "a library in a world-writable directory was loaded"
grep -q "world-writable" stages.out || fail "no warning for the world-writable directory: $(cat stages.out)"
chmod 775 lib
stages_with "$PWD/lib" && fail "a library in a group-writable directory was loaded"
chmod 755 lib && chmod 666 lib/test_basic.so
stages_with "$PWD/lib" && fail "a world-writable library was loaded"
grep -q "world-writable" stages.out || fail "no warning for the world-writable library: $(cat stages.out)"
chmod 644 lib/test_basic.so
if chown 65534 lib/test_basic.so 2>/dev/null; then
  stages_with "$PWD/lib" && fail "a library owned by another user was loaded"
  grep -q "owned by uid 65534" stages.out || fail "no warning for the foreign owner: $(cat stages.out)"
  chown "$(id -u)" lib/test_basic.so
  chown 65534 lib
  stages_with "$PWD/lib" && fail "a library in a directory owned by another user was loaded"
  chown "$(id -u)" lib
  ok "libraries refused: world/group-writable directory, world-writable file, foreign owner (file, directory)"
else
  ok "libraries refused: world/group-writable directory, world-writable file (chown not permitted here)"
fi
printf 'name: t\nstages:\n  a:\n    use: test.toy\n' > toy.yaml
GRANPIPE_STAGE_PATH=$PWD/lib "$GP" plan toy.yaml >plan.out 2>&1 || fail "the safe library does not plan: $(cat plan.out)"
chmod 777 lib
GRANPIPE_STAGE_PATH=$PWD/lib "$GP" run toy.yaml >run.out 2>&1 && fail "a pipeline ran a stage from a world-writable directory"
grep -q "unknown stage" run.out || fail "no 'unknown stage' for the refused library: $(cat run.out)"
chmod 755 lib
ok "a refused library's stages cannot run"

# --- never from the current directory
mkdir -p cwd && cp "$LIB" cwd/ && cp "$LIB" cwd/libgranpipe-stage.so
(cd cwd && for sp in "" ":" "::" " "; do
   GRANPIPE_STAGE_PATH=$sp "$GP" stages 2>&1 | grep -q "test\.toy" && { echo "loaded from . with GRANPIPE_STAGE_PATH='$sp'"; exit 1; }
 done; exit 0) || fail "a stage library was loaded from the current directory"
(cd cwd && env -u GRANPIPE_STAGE_PATH "$GP" stages 2>&1 | grep -q "test\.toy") && fail "loaded from . without GRANPIPE_STAGE_PATH"
ok "no stage library is loaded from the current directory (unset, empty, ':', '::')"

# --- path parameters stay in the workspace
mkdir -p proj/sub && echo data > proj/sub/in.txt && echo secret > outside.txt
ln -sf "$PWD/outside.txt" proj/link.txt
ln -sf /etc proj/etclink
check_path() { # VALUE EXPECT(ok|refused)
  printf 'name: p\nstages:\n  a:\n    use: test.toy\n    with: { file: "%s" }\n' "$1" > proj/p.yaml
  "$GP" plan proj/p.yaml >pp.out 2>&1; local rc=$?
  if [ "$2" = ok ]; then [ $rc = 0 ] || fail "path '$1' refused: $(cat pp.out)"
  else [ $rc != 0 ] || fail "path '$1' escapes the workspace but was accepted"
       grep -q "outside the workspace" pp.out || fail "path '$1': unclear message: $(cat pp.out)"; fi
}
check_path sub/in.txt ok
check_path ./sub/../sub/in.txt ok
check_path ../outside.txt refused
check_path sub/../../outside.txt refused
check_path /etc/passwd refused
check_path "$PWD/outside.txt" refused
check_path link.txt refused
check_path etclink/passwd refused
printf 'name: p\nstages:\n  a:\n    use: test.fail_nth\n    with: { dir: "%s", n: 99 }\n' "$PWD" > proj/esc.yaml
"$GP" plan proj/esc.yaml >pe.out 2>&1 || fail "a GP_PARAM_PATH_ESCAPE parameter was refused: $(cat pe.out)"
ok "path parameters: .., absolute paths and symlinks out of the workspace refused; PATH_ESCAPE allowed"

# --- damaged artifacts: found by verify, run again by run, never reused
printf 'name: m\nsweep:\n  c: [0.2, 0.4]\nstages:\n  mix:\n    use: mixture\n    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 2, c_l: ${c} }\n' > m.yaml
"$GP" run m.yaml >m1.log 2>&1 || fail "mixture run: $(tail -3 m1.log)"
obj() { echo ".granpipe/$(q "SELECT path FROM artifacts ORDER BY key LIMIT 1 OFFSET $1")"; }
o=$(obj 0); [ -f "$o" ] || fail "no object $o"
chmod u+w "$o"; truncate -s $(( $(stat -c %s "$o") / 2 )) "$o"
"$GP" verify >v.out 2>&1 && fail "verify passed with a truncated artifact"
grep -Eqi "size|truncat|bytes" v.out || fail "verify: unclear message for a truncated artifact: $(cat v.out)"
"$GP" run m.yaml >m2.log 2>&1 || fail "run after truncation: $(tail -3 m2.log)"
grep -q "1 ran" m2.log || fail "the truncated artifact was not recomputed: $(tail -2 m2.log)"
store_ok "after the truncated artifact was recomputed"
ok "a truncated artifact: verify reports it, run recomputes it"
o=$(obj 1); chmod u+w "$o"
printf 'X' | dd of="$o" bs=1 seek=3 conv=notrunc 2>/dev/null
"$GP" verify >v.out 2>&1 && fail "verify passed with a corrupted (same-size) artifact"
grep -Eqi "hash|sha|corrupt|damaged" v.out || fail "verify: unclear message for a corrupted artifact: $(cat v.out)"
ok "a corrupted same-size artifact: verify reports it"
"$GP" run m.yaml >m3.log 2>&1 || fail "run after corruption: $(tail -3 m3.log)"
grep -q "1 ran" m3.log || fail "run reused a corrupted artifact of the right size: $(tail -1 m3.log)"
store_ok "after the corrupted artifact was recomputed"
ok "a corrupted same-size artifact is recomputed by run, not reused"

# --- damaged database: reported, never a crash
"$GP" run m.yaml >/dev/null 2>&1
cp -a .granpipe good-store
damage() { rm -rf .granpipe && cp -a good-store .granpipe; }
rc_ok() { [ "$1" -lt 128 ] || fail "$2: granpipe crashed (exit $1)"; }
damage; sz=$(stat -c %s .granpipe/store.db); rm -f .granpipe/store.db-wal .granpipe/store.db-shm
head -c 8192 /dev/urandom | dd of=.granpipe/store.db bs=1 seek=$((sz / 2)) conv=notrunc 2>/dev/null
"$GP" verify >d1.out 2>&1; rc=$?; rc_ok $rc "verify on a corrupted database"
[ $rc != 0 ] || fail "verify passed on a database with 8 kB of garbage in the middle: $(cat d1.out)"
grep -Eqi "malformed|integrity|corrupt|not a database" d1.out || fail "verify: unclear message: $(cat d1.out)"
"$GP" run m.yaml >d2.out 2>&1; rc_ok $? "run on a corrupted database"
ok "a database with garbage in it: verify reports it, nothing crashes"
damage; rm -f .granpipe/store.db-wal .granpipe/store.db-shm; truncate -s $(( $(stat -c %s .granpipe/store.db) / 3 )) .granpipe/store.db
"$GP" verify >d3.out 2>&1; rc=$?; rc_ok $rc "verify on a truncated database"
[ $rc != 0 ] || fail "verify passed on a truncated database: $(cat d3.out)"
"$GP" run m.yaml >d4.out 2>&1; rc=$?; rc_ok $rc "run on a truncated database"
if [ $rc = 0 ]; then grep -q "0 ran, 2 cached" d4.out && fail "run reused results from a truncated database"; fi
"$GP" status >d5.out 2>&1; rc_ok $? "status on a truncated database"
ok "a truncated database: verify reports it; run and status do not crash or reuse silently"
damage; echo "this is not a database" > .granpipe/store.db; rm -f .granpipe/store.db-wal .granpipe/store.db-shm
"$GP" status >d6.out 2>&1; rc=$?; rc_ok $rc "status on a non-database"
[ $rc != 0 ] || fail "status accepted a store.db that is not a database"
grep -Eqi "not a database|malformed|store" d6.out || fail "status: unclear message: $(cat d6.out)"
"$GP" run m.yaml >d7.out 2>&1; rc=$?; rc_ok $rc "run on a non-database"
[ $rc != 0 ] || fail "run accepted a store.db that is not a database"
ok "a store.db that is not a database is refused with a message"
done_tests
