# A store never follows a symbolic link out of itself: a .granpipe/ that arrives with links in
# place of tmp/, scratch/<key>, lock, logs/<key>.log, objects/xx, store.db or store.db-wal (or
# is itself a link) is refused with a message naming the link, and the files the links point
# to survive byte for byte (content, names and modes). Links a stage plants in its scratch
# directory, or an output that is a link, lose nothing outside either. Also: an empty store.db
# is refused until 'store init --force', and a store owned by another user is refused.
# Each case is a function; GP_LINKS_CASES="tmp lock ..." runs only those (to try one case
# against another build).
. "${GP_TEST_SRC:?GP_TEST_SRC names tests/exec}/lib.sh" || exit 1 # lib.sh moves into a fresh $WS
printf 'name: l\nstages:\n  nap:\n    use: test.sleep\n    with: { seconds: 0 }\n' > p.yaml
# snap DIR-OR-FILE: a digest of every name, type, mode and content below it
snap() {
  if [ -d "$1" ]; then
    (cd "$1" && find . -printf '%p %y %m\n' | sort && find . -type f -exec sha256sum {} + | sort) | sha256sum
  else
    { stat -c '%a %s' "$1"; sha256sum < "$1"; } | sha256sum
  fi
}
victim_dir() { rm -rf "$1"; mkdir -p "$1/sub"; echo "precious $1" > "$1/a.txt"; echo "{\"precious\": 1}" > "$1/a.json"; printf 'x%.0s' $(seq 100) > "$1/sub/b.bin"; }
# a fresh store in directory $1 holding one successful run of p.yaml
fresh() { rm -rf "$1"; mkdir -p "$1"; cp p.yaml "$1/"; (cd "$1" && "$GP" run p.yaml >run0.log 2>&1) || fail "setup run: $(cat "$1/run0.log")"; }
refused() { # LOG WHAT: the run failed and the message names the link
  grep -q "$2 is a symbolic link; a store never follows links out of itself" "$1" ||
    fail "no refusal naming $2: $(cat "$1")"
}
KEY=$( fresh keys && cd keys && q "SELECT key FROM tasks" )
[ ${#KEY} = 64 ] || fail "no task key: $KEY"

# --- tmp/ as a link: every WRITE open empties tmp/, a fully cached run included
case_tmp() {
  victim_dir "$WS/v_tmp"; before=$(snap "$WS/v_tmp")
  fresh s1 && cd s1 && rm -rf .granpipe/tmp && ln -s "$WS/v_tmp" .granpipe/tmp
  "$GP" run p.yaml >run.log 2>&1; rc=$?
  cd "$WS"; [ "$(snap "$WS/v_tmp")" = "$before" ] || fail "the target of tmp/ changed"
  [ $rc != 0 ] || fail "a run through a linked tmp/ succeeded: $(cat run.log)"
  refused s1/run.log "$WS/s1/.granpipe/tmp"
  ok "tmp/ as a link: refused, the target's files intact"
}

# --- scratch/<key> as a link: its files were removed after the task
case_scratch() {
  victim_dir "$WS/v_scr"; before=$(snap "$WS/v_scr")
  rm -rf s2 && mkdir -p s2/.granpipe/scratch && cp p.yaml s2/ && ln -s "$WS/v_scr" "s2/.granpipe/scratch/$KEY"
  (cd s2 && "$GP" run p.yaml >run.log 2>&1); rc=$?
  [ "$(snap "$WS/v_scr")" = "$before" ] || fail "the target of scratch/<key> changed"
  [ $rc != 0 ] || fail "a task ran with a linked scratch dir: $(cat s2/run.log)"
  refused s2/run.log "$WS/s2/.granpipe/scratch/$KEY"
  ok "scratch/<key> as a link: the task fails naming it, the target's files intact"
}

# --- lock as a link: it was truncated and overwritten with the holder's pid
case_lock() {
  echo "precious lock target" > "$WS/v_lock"; before=$(snap "$WS/v_lock")
  fresh s3 && cd s3 && rm .granpipe/lock && ln -s "$WS/v_lock" .granpipe/lock
  "$GP" run p.yaml >run.log 2>&1; rc=$?
  cd "$WS"; [ "$(snap "$WS/v_lock")" = "$before" ] || fail "the target of lock changed: $(cat "$WS/v_lock")"
  [ $rc != 0 ] || fail "a run with a linked lock succeeded: $(cat run.log)"
  refused s3/run.log "$WS/s3/.granpipe/lock"
  ok "lock as a link: refused, the target intact"
}

# --- logs/<key>.log as a link: the task's output was appended to it
case_log() {
  echo "precious log target" > "$WS/v_log"; before=$(snap "$WS/v_log")
  rm -rf s4 && mkdir -p s4/.granpipe/logs && cp p.yaml s4/ && ln -s "$WS/v_log" "s4/.granpipe/logs/$KEY.log"
  (cd s4 && "$GP" run p.yaml >run.log 2>&1); rc=$?
  [ "$(snap "$WS/v_log")" = "$before" ] || fail "the target of the log changed: $(cat "$WS/v_log")"
  [ $rc != 0 ] || fail "a task ran with a linked log: $(cat s4/run.log)"
  refused s4/run.log "$WS/s4/.granpipe/logs/$KEY.log"
  ok "logs/<key>.log as a link: the task fails naming it, the target intact"
}

# --- objects/xx as a link: a rerun stored its output through it, outside the store
case_objects() {
  victim_dir "$WS/v_obj"; before=$(snap "$WS/v_obj")
  fresh s5 && cd s5
  SHA=$(q "SELECT sha256 FROM artifacts LIMIT 1"); XX=${SHA:0:2}
  rm -rf ".granpipe/objects/$XX" && ln -s "$WS/v_obj" ".granpipe/objects/$XX"
  "$GP" run p.yaml >run.log 2>&1; rc=$?
  cd "$WS"; [ "$(snap "$WS/v_obj")" = "$before" ] || fail "the target of objects/$XX changed: $(ls -la "$WS/v_obj")"
  [ $rc != 0 ] || fail "a run through a linked objects/$XX succeeded: $(cat run.log)"
  refused s5/run.log "$WS/s5/.granpipe/objects/$XX"
  ok "objects/xx as a link: the output is not stored through it, the target intact"
}

# --- store.db and store.db-wal as links: SQLite wrote the events (or a WAL) into the target
case_db() {
  fresh s6 && mv s6/.granpipe/store.db "$WS/v_db" && ln -s "$WS/v_db" s6/.granpipe/store.db
  before=$(snap "$WS/v_db")
  (cd s6 && "$GP" run p.yaml >run.log 2>&1); rc=$?
  [ "$(snap "$WS/v_db")" = "$before" ] || fail "the target of store.db changed"
  [ $rc != 0 ] || fail "a run on a linked store.db succeeded: $(cat s6/run.log)"
  refused s6/run.log "$WS/s6/.granpipe/store.db"
  (cd s6 && "$GP" query "SELECT 1" >q.log 2>&1); rc=$?
  [ $rc != 0 ] || fail "a query read a linked store.db"
  refused s6/q.log "$WS/s6/.granpipe/store.db"
  echo "precious wal target" > "$WS/v_wal"; before=$(snap "$WS/v_wal")
  fresh s7 && ln -s "$WS/v_wal" s7/.granpipe/store.db-wal
  (cd s7 && "$GP" run p.yaml >run.log 2>&1); rc=$?
  [ "$(snap "$WS/v_wal")" = "$before" ] || fail "the target of store.db-wal changed"
  [ $rc != 0 ] || fail "a run with a linked store.db-wal succeeded: $(cat s7/run.log)"
  refused s7/run.log "$WS/s7/.granpipe/store.db-wal"
  ok "store.db and store.db-wal as links: refused (run and query), the targets intact"
}

# --- .granpipe itself a link: refused as the default, used when named with --store
case_root() {
  victim_dir "$WS/v_root"; before=$(snap "$WS/v_root")
  rm -rf s8 && mkdir s8 && cp p.yaml s8/ && ln -s "$WS/v_root" s8/.granpipe
  (cd s8 && "$GP" run p.yaml >run.log 2>&1); rc=$?
  [ "$(snap "$WS/v_root")" = "$before" ] || fail "the target of .granpipe changed"
  [ $rc != 0 ] || fail "a run through a linked .granpipe succeeded: $(cat s8/run.log)"
  grep -q "\.granpipe is a symbolic link" s8/run.log || fail "no refusal naming .granpipe: $(cat s8/run.log)"
  grep -q -- "--store" s8/run.log || fail "the refusal does not say how to use it anyway: $(cat s8/run.log)"
  (cd s8 && "$GP" run p.yaml --store .granpipe >run2.log 2>&1) || fail "--store .granpipe (a named link) refused: $(cat s8/run2.log)"
  ok ".granpipe as a link: refused by default, used with --store"
}

# --- links a stage plants: cleanup of its scratch dir and an output that is a link
case_plant() {
  victim_dir "$WS/v_plant"; before=$(snap "$WS/v_plant")
  rm -rf s9 && mkdir s9 && cd s9
  printf 'name: pl\nstages:\n  a:\n    use: test.plant_link\n    with: { target: %s }\n' "$WS/v_plant" > pl.yaml
  "$GP" run pl.yaml >run.log 2>&1 || fail "the planting stage failed: $(cat run.log)"
  left=$(ls -A .granpipe/scratch) # the succeeded task's scratch dir, links and all, is removed
  printf 'name: pl\nstages:\n  a:\n    use: test.plant_link\n    with: { target: %s, link_output: 1 }\n' "$WS/v_plant/a.json" > pl2.yaml
  "$GP" run pl2.yaml >run2.log 2>&1; rc=$?
  [ "$(snap "$WS/v_plant")" = "$before" ] || fail "a link planted by a stage changed its target: $(ls -lR "$WS/v_plant")"
  [ $rc != 0 ] || fail "an output that is a link was stored: $(cat run2.log)"
  grep -q "is a symbolic link; a stage writes its outputs as files" run2.log || fail "no refusal of the linked output: $(cat run2.log)"
  [ -z "$left" ] || fail "scratch not cleaned: $left"
  cd "$WS"
  ok "links planted by a stage (scratch, output): the target intact, scratch cleaned"
}

# --- an empty store.db: refused (its history is gone) until store init --force
case_empty_db() {
  fresh s10 && cd s10 && : > .granpipe/store.db
  "$GP" run p.yaml >run.log 2>&1; rc=$?
  [ $rc != 0 ] || fail "a run on a 0-byte store.db succeeded"
  grep -q "store.db is empty (0 bytes)" run.log || fail "no refusal of the empty store.db: $(cat run.log)"
  grep -q "store init --force" run.log || fail "the refusal does not say what to do: $(cat run.log)"
  "$GP" store init >init.log 2>&1 && fail "store init without --force replaced the empty store.db"
  "$GP" store init --force >init.log 2>&1 || fail "store init --force: $(cat init.log)"
  "$GP" run p.yaml >run.log 2>&1 || fail "run after store init --force: $(cat run.log)"
  cd "$WS"
  ok "a 0-byte store.db is refused until 'store init --force'"
}

# --- a store owned by another user: refused for writing, readable
case_owner() {
  if [ "$(id -u)" = 0 ]; then
    fresh s11 && chown -R 65534 s11/.granpipe && cd s11
    "$GP" run p.yaml >run.log 2>&1; rc=$?
    [ $rc != 0 ] || fail "a run on another user's store succeeded"
    grep -q "belongs to uid 65534" run.log || fail "no refusal naming the owner: $(cat run.log)"
    [ "$(q "SELECT count(*) FROM tasks")" = 1 ] || fail "another user's store cannot be read"
    cd "$WS"
    ok "a store owned by another user: a run is refused, queries work"
  else
    ok "a store owned by another user: not tested (needs root to chown)"
  fi
}

for c in ${GP_LINKS_CASES:-tmp scratch lock log objects db root plant empty_db owner}; do
  cd "$WS" && "case_$c"
done
done_tests
