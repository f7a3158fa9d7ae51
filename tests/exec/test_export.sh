# `granpipe export TASK --xdmf`: a tiny heap (60 particles, 7 frames) and a tiny tumbler (479
# particles, 4 frames) run through the CLI; their sidecars are well-formed XML with one grid per
# H5MD frame whose DataItems name existing datasets with their dimensions and types and whose
# times are the H5MD times (xdmf_check.py, hdf5-tools); -o -, the default name, a store path with
# XML metacharacters, and the error cases. With pvpython on PATH, paraview_check.py opens both in
# ParaView and compares every frame with the H5MD values; without it that part is skipped.
. "$GP_TEST_SRC/lib.sh"
command -v h5ls >/dev/null && command -v h5dump >/dev/null || fail "h5ls/h5dump missing (hdf5-tools)"
cat > p.yaml <<'Y'
name: xdmf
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
  tumbler:
    use: dem.tumbler
    needs: { species: mix.species }
    with: { r0: 0.015, L_y: 0.012, rpm: 20, rotations: 0.02, settle: 0.05, frame_dt: 0.02 }
    resources: { threads: 1 }
Y
"$GP" run p.yaml -j 1 >run.log 2>&1 || fail "tiny pipeline: $(cat run.log)"
ok "tiny heap and tumbler ran"
STORE=$(realpath .granpipe)
for t in heap tumbler; do
  h5="$STORE/$(q "SELECT path FROM artifacts WHERE label = '$t' AND port = 'trajectory'")"
  [ -f "$h5" ] || fail "$t: no trajectory artifact ($h5)"
  "$GP" export "$t" --xdmf -o "$t.xdmf" >out.txt 2>err.txt || fail "export $t: $(cat err.txt)"
  grep -q "^$t.xdmf (port trajectory of [0-9a-f]\{12\}: $h5)$" out.txt || fail "export $t says: $(cat out.txt)"
  attrs=velocity,id,species,diameter
  [ $t = heap ] && attrs=velocity,id,frozen,species,diameter
  python3 "$GP_TEST_SRC/xdmf_check.py" "$t.xdmf" "$h5" "$attrs" >check.txt || fail "$t sidecar: $(cat check.txt)"
  sed 's/^/     /' check.txt
  ok "$t: sidecar matches the H5MD file (h5ls -r, h5dump)"
  "$GP" export "$t" --xdmf -o - >stdout.xdmf 2>err.txt || fail "export $t -o -: $(cat err.txt)"
  cmp -s stdout.xdmf "$t.xdmf" || fail "$t: -o - differs from -o FILE"
  eval "h5_$t=\$h5 attrs_$t=\$attrs"
done
ok "-o - writes the same sidecar to stdout"
key=$(q "SELECT key FROM tasks WHERE label = 'heap'")
"$GP" export heap --xdmf >/dev/null 2>err.txt || fail "export heap without -o: $(cat err.txt)"
cmp -s "${key:0:12}.xdmf" heap.xdmf || fail "default output ${key:0:12}.xdmf missing or different"
ok "default output name <12 hex of the key>.xdmf"

# error cases: nonzero exit, a message that says what is wrong, no output file left behind
expect_fail() { # expect_fail OUTFILE PATTERN ARGS...: export exits non-zero saying PATTERN
  local out=$1 pat=$2; shift 2
  "$GP" export "$@" >o.txt 2>e.txt && fail "export $* succeeded"
  grep -q -- "$pat" e.txt || fail "export $*: expected '$pat', got: $(cat e.txt o.txt)"
  [ -z "$out" ] || [ ! -e "$out" ] || fail "export $* left $out behind"
  echo "     export $*: $(cat e.txt)"
}
expect_fail m.xdmf "task [0-9a-f]\{12\} has no HDF5 artifact to export" mix --xdmf -o m.xdmf
expect_fail x.xdmf "say which format to export: --xdmf" heap -o x.xdmf
expect_fail d.xdmf "is not an H5MD trajectory" heap --xdmf --port deposit -o d.xdmf
expect_fail n.xdmf "no task 'nosuch' in the store" nosuch --xdmf -o n.xdmf
expect_fail p.xdmf "has no HDF5 artifact on port 'nosuch'" heap --xdmf --port nosuch -o p.xdmf
ok "errors: task without h5 artifact, no --xdmf, a non-H5MD port, an unknown task and port"

# the store under paths that XML or XDMF's "file:dataset" syntax cannot take verbatim
mkdir -p "a&b<c" "d:e"
cp -r .granpipe "a&b<c/" && cp -r .granpipe "d:e/" || fail "copy the store"
"$GP" export heap --xdmf --store "a&b<c/.granpipe" -o amp.xdmf >/dev/null 2>err.txt || fail "export from 'a&b<c': $(cat err.txt)"
python3 "$GP_TEST_SRC/xdmf_check.py" amp.xdmf "$(realpath "a&b<c/.granpipe")/${h5_heap#"$STORE"/}" "$attrs_heap" >check.txt || fail "store under 'a&b<c': $(cat check.txt)"
grep -q 'a&amp;b&lt;c/' amp.xdmf || fail "the path is not XML-escaped"
ok "a store path with & and < is XML-escaped"
expect_fail colon.xdmf "contains ':', which XDMF cannot name" heap --xdmf --store "d:e/.granpipe" -o colon.xdmf
ok "a store path with ':' is refused with a message"

# ParaView, when installed: open both sidecars and compare with H5MD
if command -v pvpython >/dev/null; then
  for t in heap tumbler; do
    eval "h5=\$h5_$t attrs=\$attrs_$t"
    timeout 120 pvpython --force-offscreen-rendering "$GP_TEST_SRC/paraview_check.py" "$PWD/$t.xdmf" "$h5" "$attrs" >pv.txt 2>&1
    rc=$?
    sed 's/^/     /' pv.txt
    [ $rc = 0 ] || fail "$t: ParaView check failed (exit $rc)"
  done
  ok "ParaView (XDMF Reader) reads every frame of both sidecars as in H5MD"
else
  echo "skipped: no pvpython (the ParaView check)"
fi
done_tests
