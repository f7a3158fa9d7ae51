# `granpipe archive export|import` with the test stages: a round trip gives the same results and
# identical projections (store rebuild), a second import appends nothing, --without-large keeps
# downstream results cached and a later full import fills the rest in, an interrupted import
# resumes, an existing object is never overwritten, and hostile archives (path traversal, links,
# wrong sizes or hashes, foreign event kinds) are refused before anything is appended.
. "$GP_TEST_SRC/../exec/lib.sh"
cat > p.yaml <<'Y'
name: fan
sweep:
  a: [1, 2, 3]
  b: [10, 20]
stages:
  src:
    use: test.source
    with:
      value: ${a}
      tag: "b${b}"
  sum:
    use: test.sink
    needs: { items: src.item }
    over: [a]
Y
"$GP" run p.yaml >run.log 2>&1 || fail "run: $(cat run.log)"
"$GP" results p.yaml --csv > results.a || fail "results"
nev() { "$GP" query --store "$1" --csv "SELECT count(*) FROM events" | tail -n 1; }
digest() { "$GP" store rebuild --store "$1" > rb.txt || fail "rebuild $1"; grep -q '^identical$' rb.txt || fail "rebuild of $1 changed the projections: $(cat rb.txt)"; }

"$GP" archive export all.tar > ex.txt 2>&1 || fail "export: $(cat ex.txt)"
grep -q "^all.tar: 8 tasks, 26 events, 7 artifacts" ex.txt || fail "export says: $(cat ex.txt)"
[ "$(tar tf all.tar | head -2 | tr '\n' ' ')" = "granpipe-archive.json events.jsonl " ] || fail "archive layout: $(tar tf all.tar)"
[ "$(tar tf all.tar | grep -c '^objects/[0-9a-f]\{64\}$')" = 7 ] || fail "objects in the archive: $(tar tf all.tar)"
[ ! -e all.tar.part ] || fail "all.tar.part left behind"
ok "export of every succeeded task: manifest, events, 7 distinct objects (8 artifacts, 1 deduped)"

"$GP" archive import all.tar --store B > im.txt 2>&1 || fail "import: $(cat im.txt)"
grep -q "8 tasks (8 added, 0 already in the store), 26 events appended" im.txt || fail "import says: $(cat im.txt)"
"$GP" results p.yaml --store B --csv > results.b || fail "results B"
cmp -s results.a results.b || fail "results differ after import: $(diff results.a results.b)"
"$GP" plan p.yaml --store B | grep -q "^0 to run, 8 cached" || fail "plan after import: $("$GP" plan p.yaml --store B)"
"$GP" verify --store B > v.txt || fail "verify B: $(cat v.txt)"
[ "$("$GP" query --csv "SELECT key, label, stage, status, attempts FROM tasks ORDER BY key")" = \
  "$("$GP" query --store B --csv "SELECT key, label, stage, status, attempts FROM tasks ORDER BY key")" ] || fail "tasks differ"
[ "$("$GP" query --csv "SELECT time, run_id, kind, task_key, payload FROM events WHERE kind <> 'tasks_cached' ORDER BY seq")" = \
  "$("$GP" query --store B --csv "SELECT time, run_id, kind, task_key, payload FROM events ORDER BY seq")" ] || fail "events differ"
[ "$("$GP" query --csv "SELECT * FROM runs")" = "$("$GP" query --store B --csv "SELECT * FROM runs")" ] || fail "runs differ"
ok "import into an empty store: same results, tasks, events (time, run, payload) and runs; all cached; verify clean"
digest B
n=$(nev B)
"$GP" archive import all.tar --store B > im2.txt 2>&1 || fail "re-import: $(cat im2.txt)"
grep -q "8 tasks (0 added, 8 already in the store), 0 events appended" im2.txt || fail "re-import says: $(cat im2.txt)"
[ "$(nev B)" = "$n" ] || fail "re-import appended events: $n -> $(nev B)"
digest B
ok "importing again appends nothing; store rebuild reports identical projections"

# a store that has part of it: only what is new is added
printf 'name: part\nstages:\n  src:\n    use: test.source\n    with: { value: 1, tag: "b10" }\n' > part.yaml
"$GP" run part.yaml --store P >/dev/null 2>&1 || fail "partial run"
"$GP" archive import all.tar --store P > imp.txt 2>&1 || fail "import into P: $(cat imp.txt)"
[ "$("$GP" query --store P --csv "SELECT count(*) FROM labels WHERE label = 'src[a=1,b=10]'" | tail -n 1)" = 1 ] || fail "the task the store had did not get the archive's label"
grep -q "8 tasks (7 added, 1 already in the store)" imp.txt || fail "partial import says: $(cat imp.txt)"
grep -q "6 added, 1 already in the store" imp.txt || fail "partial import objects: $(cat imp.txt)"
[ "$("$GP" query --store P --csv "SELECT count(*) FROM events WHERE task_key = (SELECT key FROM labels WHERE label = 'src[a=1,b=10]') AND kind = 'task_succeeded'" | tail -n 1)" = 1 ] ||
  fail "a task the store had got a second task_succeeded"
digest P
ok "import into a store that has one task adds the other 7 and keeps that one's result (adding its label)"

# --without-large: downstream results stay cached, upstream tasks run again, a full import fills in
"$GP" archive export small.tar 'sum[b=10]' --without-large=25 > exs.txt 2>&1 || fail "export --without-large: $(cat exs.txt)"
grep -q "^small.tar: 4 tasks, 14 events, 1 artifacts" exs.txt && grep -q "left out: 3 artifacts larger than 25 B" exs.txt || fail "export --without-large says: $(cat exs.txt)"
[ "$(tar tf small.tar | grep -c '^objects/')" = 1 ] || fail "small.tar objects: $(tar tf small.tar)"
"$GP" archive import small.tar --store C > imc.txt 2>&1 || fail "import small: $(cat imc.txt)"
grep -q "3 artifacts the archive left out are recorded as absent" imc.txt || fail "import small says: $(cat imc.txt)"
"$GP" plan p.yaml --store C > pc.txt
! grep -q "sum\[b=10\]" pc.txt && grep -q "^7 to run, 1 cached" pc.txt || fail "sum[b=10] is not cached after a --without-large import: $(cat pc.txt)"
[ "$(grep -c 'an artifact is missing or damaged: runs again' pc.txt)" = 3 ] || fail "the 3 sources should run again: $(cat pc.txt)"
"$GP" verify --store C > vc.txt || fail "verify after --without-large import: $(cat vc.txt)"
n=$(nev C)
"$GP" archive import small.tar --store C > imc2.txt 2>&1 || fail "re-import small"
[ "$(nev C)" = "$n" ] || fail "re-importing small.tar appended events"
"$GP" archive import all.tar --store C > imc3.txt 2>&1 || fail "full import after small: $(cat imc3.txt)"
grep -q "3 tasks whose artifacts an earlier import left out are complete again" imc3.txt || fail "full import says: $(cat imc3.txt)"
"$GP" plan p.yaml --store C | grep -q "^0 to run, 8 cached" || fail "not all cached after the full import"
"$GP" verify --store C >/dev/null || fail "verify C"
digest C
n=$(nev C)
"$GP" archive import all.tar --store C >/dev/null 2>&1 && [ "$(nev C)" = "$n" ] || fail "third import appended events"
ok "--without-large: sum cached, 3 sources run again, verify clean; the full archive later fills them in"

# a run fills them in too
"$GP" archive import small.tar --store R >/dev/null 2>&1 || fail "import small into R"
"$GP" run p.yaml --store R > rr.txt 2>&1 || fail "run after a --without-large import: $(cat rr.txt)"
"$GP" results p.yaml --store R --csv | cmp -s - results.a || fail "results after the run differ"
"$GP" verify --store R >/dev/null || fail "verify R"
ok "a run after a --without-large import recomputes what was left out; same results"

# an interrupted import resumes: a truncated file fails, keeps the objects it verified, adds no event
head -c $(( $(stat -c %s all.tar) - 2048 )) all.tar > cut.tar
"$GP" archive import cut.tar --store D > imd.txt 2>&1 && fail "a truncated archive was imported"
grep -q "truncated\|ends early" imd.txt || fail "truncated archive message: $(cat imd.txt)"
[ "$(nev D)" = 0 ] || fail "a failed import appended events"
"$GP" archive import all.tar --store D > imd2.txt 2>&1 || fail "resume: $(cat imd2.txt)"
grep -q "already in the store, 0 not in the archive" imd2.txt || fail "resume says: $(cat imd2.txt)"
"$GP" results p.yaml --store D --csv | cmp -s - results.a || fail "results after resume differ"
digest D
ok "a truncated archive is refused with no event appended; the complete one then finishes ($(grep -o '[0-9]* added, [0-9]* already' imd2.txt | tail -1))"

# never overwrite an object: a damaged object of the same name stays as it is
obj=$(tar tf all.tar | grep '^objects/' | head -1); hex=${obj#objects/}
f=D/objects/${hex:0:2}/$hex
chmod u+w "$f"; printf 'X' | dd of="$f" bs=1 seek=0 conv=notrunc 2>/dev/null; chmod 0444 "$f"
before=$(sha256sum < "$f")
"$GP" archive import all.tar --store E >/dev/null 2>&1 || fail "import E"
# E has the good object; D has a damaged one: importing into D must refuse to replace it
rm -rf F; cp -a D F
"$GP" verify --store F >/dev/null 2>&1 && fail "verify does not see the damaged object"
"$GP" archive import all.tar --store F > imf.txt 2>&1
[ "$(sha256sum < F/objects/${hex:0:2}/$hex)" = "$before" ] || fail "import overwrote an existing object"
ok "an existing object is never overwritten ($(grep -o 'never overwrites' imf.txt || echo 'store already had the tasks'))"

# hostile archives: each is refused, nothing is appended and nothing is written outside the store
python3 - "$PWD" <<'PY' || fail "could not craft the archives"
import io, json, sys, tarfile, hashlib
ws = sys.argv[1]
src = tarfile.open(ws + "/all.tar")
members = {m.name: src.extractfile(m).read() for m in src.getmembers()}
def write(name, entries):
    with tarfile.open(ws + "/" + name, "w", format=tarfile.PAX_FORMAT) as t:
        for e in entries:
            if isinstance(e, tarfile.TarInfo):
                t.addfile(e)
                continue
            n, data = e
            ti = tarfile.TarInfo(n); ti.size = len(data); t.addfile(ti, io.BytesIO(data))
man, ev = members["granpipe-archive.json"], members["events.jsonl"]
objs = [(n, d) for n, d in members.items() if n.startswith("objects/")]
write("trav.tar", [("granpipe-archive.json", man), ("events.jsonl", ev), ("../escape", b"x")] + objs)
write("trav2.tar", [("granpipe-archive.json", man), ("events.jsonl", ev), ("objects/../../escape", b"x")])
ln = tarfile.TarInfo("objects/" + objs[0][0][8:]); ln.type = tarfile.SYMTYPE; ln.linkname = "/etc/passwd"
write("link.tar", [("granpipe-archive.json", man), ("events.jsonl", ev), ln])
hl = tarfile.TarInfo("objects/" + objs[0][0][8:]); hl.type = tarfile.LNKTYPE; hl.linkname = "events.jsonl"
write("hard.tar", [("granpipe-archive.json", man), ("events.jsonl", ev), hl])
bad = bytes([objs[0][1][0] ^ 1]) + objs[0][1][1:]
write("hash.tar", [("granpipe-archive.json", man), ("events.jsonl", ev), (objs[0][0], bad)] + objs[1:])
write("size.tar", [("granpipe-archive.json", man), ("events.jsonl", ev), (objs[0][0], objs[0][1] + b"extra")] + objs[1:])
m = json.loads(man); m["objects"][0]["sha256"] = "../../" + m["objects"][0]["sha256"][6:]
write("name.tar", [("granpipe-archive.json", json.dumps(m).encode()), ("events.jsonl", ev)] + objs)
lines = ev.decode().splitlines()
e = json.loads(lines[-1]); e["kind"] = "artifact_collected"; e["seq"] += 1000
write("kind.tar", [("granpipe-archive.json", man), ("events.jsonl", (ev.decode() + json.dumps(e) + "\n").encode())] + objs)
e = json.loads(lines[1]); e["task_key"] = "'; DROP TABLE events; --"
write("key.tar", [("granpipe-archive.json", man), ("events.jsonl", (lines[0] + "\n" + json.dumps(e) + "\n").encode())] + objs)
write("order.tar", objs + [("granpipe-archive.json", man), ("events.jsonl", ev)])
write("dup.tar", [("granpipe-archive.json", man), ("events.jsonl", ev)] + objs + objs[:1])
PY
for t in trav trav2 link hard hash size name kind key order dup; do
  rm -rf H
  "$GP" archive import $t.tar --store H > h.txt 2>&1 && fail "$t.tar was imported: $(cat h.txt)"
  [ "$(nev H)" = 0 ] || fail "$t.tar: events were appended"
  [ ! -e escape ] && [ ! -e ../escape ] || fail "$t.tar wrote outside the store"
  if [ -d H/objects ]; then
    bad=$(find H/objects -type f | while read -r o; do [ "$(sha256sum < "$o" | cut -c1-64)" = "$(basename "$o")" ] || echo "$o"; done)
    [ -z "$bad" ] || fail "$t.tar: an object that does not hash to its name was added: $bad"
    [ -z "$(find H/objects -type l)" ] || fail "$t.tar: a link was added"
  fi
  echo "     $t.tar: $(head -1 h.txt)"
done
ok "hostile archives are refused: traversal, links, wrong hash, wrong size, bad names, foreign kinds, bad keys, order, duplicates"

# export errors
printf 'name: one\nstages:\n  src:\n    use: test.source\n    with: { value: 99, tag: "x" }\n' > one.yaml
"$GP" archive export one.tar one.yaml > e1.txt 2>&1 && fail "export of a pipeline that never ran succeeded"
grep -q "have no stored result; run their pipeline first" e1.txt || fail "export of an unrun pipeline says: $(cat e1.txt)"
[ ! -e one.tar ] && [ ! -e one.tar.part ] || fail "a failed export left a file"
"$GP" archive export p.tar p.yaml > e2.txt 2>&1 || fail "export of a pipeline: $(cat e2.txt)"
grep -q "^p.tar: 8 tasks" e2.txt || fail "export p.yaml says: $(cat e2.txt)"
"$GP" archive export x.tar nosuchlabel > e3.txt 2>&1 && fail "export of an unknown label succeeded"
"$GP" archive import nosuch.tar --store H > e4.txt 2>&1 && fail "import of a missing file succeeded"
"$GP" archive export y.tar --without-large=abc > e5.txt 2>&1 && fail "--without-large=abc accepted"
grep -q "want a size" e5.txt || fail "--without-large=abc says: $(cat e5.txt)"
ok "export errors: an unrun pipeline, an unknown task, a bad size; no file left behind"
done_tests
