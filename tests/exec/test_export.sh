# `granpipe export` and `granpipe path`: a tiny heap (about 60 particles, 7 frames) and a tiny
# tumbler (479 particles, 4 frames) run through the CLI. For each: the XDMF file of the stored
# trajectory and of a standalone --h5 copy pass xdmf_check.py (XDMF 3 structure, every DataItem a
# plain dataset of the views file, every frame view a virtual dataset of row i of the H5MD
# dataset with the H5MD values; hdf5-tools); --h5 alone is a byte copy; the copy and its XDMF
# file still pass after moving them and moving the store away; `path` prints the port's artifact
# (without a port: the stage's first declared output) and names the ports on a wrong one; error
# cases leave no file behind. Where installed:
# pvpython opens the files with ParaView's default reader, Xdmf3ReaderT and the legacy XDMF
# reader (paraview_check.py), meshio's TimeSeriesReader reads them (meshio_check.py), and h5py
# reads every string attribute of the trajectory as str; each part says when it is skipped.
. "$GP_TEST_SRC/lib.sh"
command -v h5ls >/dev/null && command -v h5dump >/dev/null || fail "h5ls/h5dump missing (hdf5-tools)"
# Debian's python3-h5py and python3-meshio live in the system python3, which a python3 earlier
# on PATH (a virtualenv, pyenv) may shadow
PYH5=
for py in python3 /usr/bin/python3; do
  "$py" -c 'import h5py, meshio' 2>/dev/null && { PYH5=$py; break; }
done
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
check() { # check NAME ARGS...: xdmf_check.py ARGS, its lines indented, fail with NAME
  python3 "$GP_TEST_SRC/xdmf_check.py" "${@:2}" >check.txt || fail "$1: $(cat check.txt)"
  sed 's/^/     /' check.txt
}
for t in heap tumbler; do
  h5="$STORE/$(q "SELECT path FROM artifacts WHERE label = '$t' AND port = 'trajectory'")"
  key=$(q "SELECT key FROM tasks WHERE label = '$t'")
  [ -f "$h5" ] || fail "$t: no trajectory artifact ($h5)"
  [ "$("$GP" path "$t" trajectory)" = "$h5" ] || fail "path $t trajectory: $("$GP" path "$t" trajectory 2>&1)"
  attrs=velocity,id,species,diameter
  [ $t = heap ] && attrs=velocity,id,frozen,species,diameter
  eval "h5_$t=\$h5 attrs_$t=\$attrs"

  # the XDMF file of the stored trajectory: views in $t.views.h5 name the store object
  "$GP" export "$t" --xdmf -o "$t.xdmf" >out.txt 2>err.txt || fail "export $t: $(cat err.txt)"
  grep -q "^$t.xdmf: XDMF of port trajectory of ${key:0:12} through $t.views.h5, views of $h5 in the store" out.txt ||
    fail "export $t says: $(cat out.txt)"
  check "$t store views" "$t.xdmf" "$h5" "$attrs" "$t.views.h5" "$h5"
  ok "$t: XDMF of the stored trajectory, frames viewed through $t.views.h5"

  # a standalone copy: --h5 alone copies the bytes; with --xdmf the copy holds the views
  "$GP" export "$t" --h5 "$t-bytes.h5" >out.txt 2>err.txt || fail "export $t --h5: $(cat err.txt)"
  cmp -s "$t-bytes.h5" "$h5" || fail "$t: --h5 alone is not a byte copy of the artifact"
  grep -q "^$t-bytes.h5: a copy of port trajectory of ${key:0:12}$" out.txt || fail "export --h5 says: $(cat out.txt)"
  mkdir -p "copy-$t"
  "$GP" export "$t" --h5 "copy-$t/$t.h5" --xdmf >out.txt 2>err.txt || fail "export $t --h5 --xdmf: $(cat err.txt)"
  [ -f "copy-$t/$t.xdmf" ] || fail "export --h5 copy-$t/$t.h5 --xdmf made no copy-$t/$t.xdmf: $(ls "copy-$t")"
  grep -q "^copy-$t/$t.xdmf: XDMF of $t.h5$" out.txt || fail "export --h5 --xdmf says: $(cat out.txt)"
  check "$t copy" "copy-$t/$t.xdmf" "copy-$t/$t.h5" "$attrs" "$t.h5" .
  ok "$t: --h5 alone is a byte copy; --h5 --xdmf puts the views in the copy, named relatively"
done
"$GP" path mix >out.txt 2>err.txt || fail "path mix (one artifact): $(cat err.txt)"
[ "$(cat out.txt)" = "$STORE/$(q "SELECT path FROM artifacts WHERE label = 'mix'")" ] || fail "path mix: $(cat out.txt)"
"$GP" path heap >out.txt 2>err.txt || fail "path heap (two artifacts): $(cat err.txt)"
[ "$(cat out.txt)" = "$STORE/$(q "SELECT path FROM artifacts WHERE label = 'heap' AND port = 'trajectory'")" ] ||
  fail "path heap gave $(cat out.txt), not the trajectory (the first declared output)"
"$GP" path heap nosuch 2>err.txt && fail "path heap nosuch succeeded"
grep -q "has no port 'nosuch'; its ports: deposit, trajectory" err.txt || fail "path heap nosuch: $(cat err.txt)"
"$GP" path nosuch 2>err.txt && fail "path nosuch succeeded"
grep -q "no task 'nosuch' in the store" err.txt || fail "path nosuch: $(cat err.txt)"
ok "path: the port's file, without PORT the only or first declared artifact, errors that list the ports"

# the copies travel: move them, and move the store away
mv copy-heap moved && mv .granpipe store-away || fail "move"
check "moved copy" moved/heap.xdmf moved/heap.h5 "$attrs_heap" heap.h5 .
ok "a moved copy and its XDMF file read without the store"
mv store-away .granpipe

key=$(q "SELECT key FROM tasks WHERE label = 'heap'")
"$GP" export heap --xdmf >/dev/null 2>err.txt || fail "export heap without -o: $(cat err.txt)"
cmp -s "${key:0:12}.xdmf" <(sed "s/heap.views.h5/${key:0:12}.views.h5/" heap.xdmf) ||
  fail "default output ${key:0:12}.xdmf missing or different"
[ -f "${key:0:12}.views.h5" ] || fail "no ${key:0:12}.views.h5"
mkdir -p a b
"$GP" export heap --h5 a/x.h5 --xdmf -o b/x.xdmf >/dev/null 2>err.txt || fail "export into two directories: $(cat err.txt)"
check "apart" b/x.xdmf a/x.h5 "$attrs_heap" "$(realpath a)/x.h5" .
ok "default names <12 hex of the key>.xdmf/.views.h5; an XDMF file apart from its copy names it absolutely"

# error cases: nonzero exit, a message that says what is wrong, no output file left behind
expect_fail() { # expect_fail 'FILES' PATTERN ARGS...: export exits non-zero saying PATTERN
  local files=$1 pat=$2 f; shift 2
  "$GP" export "$@" >o.txt 2>e.txt && fail "export $* succeeded"
  grep -q -- "$pat" e.txt || fail "export $*: expected '$pat', got: $(cat e.txt o.txt)"
  for f in $files; do [ ! -e "$f" ] || fail "export $* left $f behind"; done
  ! ls ./*.tmp-* >/dev/null 2>&1 || fail "export $* left $(ls ./*.tmp-*) behind"
  echo "     export $*: $(cat e.txt)"
}
expect_fail "m.xdmf m.views.h5" "task [0-9a-f]\{12\} has no HDF5 artifact to export" mix --xdmf -o m.xdmf
expect_fail "x.xdmf" "say what to export: --h5 FILE and/or --xdmf" heap
expect_fail "x.xdmf" "-o names the XDMF file: add --xdmf" heap -o x.xdmf
expect_fail "" "give -o FILE, not -o -" heap --xdmf -o -
expect_fail "d.xdmf d.views.h5" "is not an H5MD trajectory" heap --xdmf --port deposit -o d.xdmf
expect_fail "d.h5 d.xdmf" "is not an H5MD trajectory" heap --h5 d.h5 --xdmf --port deposit
expect_fail "n.xdmf" "no task 'nosuch' in the store" nosuch --xdmf -o n.xdmf
expect_fail "p.xdmf" "has no HDF5 artifact on port 'nosuch'" heap --xdmf --port nosuch -o p.xdmf
expect_fail "c:d.xdmf c:d.views.h5" "contains ':', which XDMF cannot name" heap --xdmf -o c:d.xdmf
expect_fail "" "would overwrite its HDF5 file" heap --h5 same.h5 --xdmf -o same.h5
expect_fail ".granpipe/x.h5" "is inside the store" heap --h5 .granpipe/x.h5
expect_fail ".granpipe/objects/x.xdmf .granpipe/objects/x.views.h5" "is inside the store" heap --xdmf -o .granpipe/objects/x.xdmf
ls .granpipe/objects/*/*.tmp-* >/dev/null 2>&1 && fail "a refused export left a file in the store"
cp heap.xdmf keep.xdmf && cp heap.views.h5 keep.views.h5
"$GP" export heap --xdmf --port deposit -o heap.xdmf 2>/dev/null && fail "export of the deposit succeeded"
cmp -s heap.xdmf keep.xdmf && cmp -s heap.views.h5 keep.views.h5 || fail "a failed export changed an earlier heap.xdmf or heap.views.h5"
ok "errors: no h5 artifact, no format, -o without --xdmf, -o -, a non-H5MD port, unknown task and port, ':', clashing names, outputs inside the store; a failed export keeps earlier files"

# names XML or XDMF's "file:dataset" syntax cannot take verbatim
"$GP" export heap --xdmf -o "a&b<c.xdmf" >/dev/null 2>err.txt || fail "export to 'a&b<c.xdmf': $(cat err.txt)"
grep -q '>a&amp;b&lt;c.views.h5:/xdmf/' "a&b<c.xdmf" || fail "the views name is not XML-escaped"
check "a&b<c" "a&b<c.xdmf" "$h5_heap" "$attrs_heap" "a&b<c.views.h5" "$h5_heap"
mkdir -p "d:e" && cp -r .granpipe "d:e/" || fail "copy the store"
"$GP" export heap --xdmf --store "d:e/.granpipe" -o colon.xdmf >/dev/null 2>err.txt || fail "export from 'd:e': $(cat err.txt)"
colon_h5="$(realpath "d:e/.granpipe")/${h5_heap#"$STORE"/}"
check "store under d:e" colon.xdmf "$colon_h5" "$attrs_heap" colon.views.h5 "$colon_h5"
ok "an output name with & and < is XML-escaped; a store under a path with ':' exports"

# ParaView, when installed: the default reader, Xdmf3ReaderT and the legacy reader
if command -v pvpython >/dev/null; then
  for x in "heap.xdmf $h5_heap $attrs_heap" "tumbler.xdmf $h5_tumbler $attrs_tumbler" \
           "moved/heap.xdmf moved/heap.h5 $attrs_heap" "copy-tumbler/tumbler.xdmf copy-tumbler/tumbler.h5 $attrs_tumbler"; do
    set -- $x
    timeout 120 pvpython --force-offscreen-rendering "$GP_TEST_SRC/paraview_check.py" "$PWD/$1" "$2" "$3" >pv.txt 2>&1
    rc=$?
    sed 's/^/     /' pv.txt
    [ $rc = 0 ] || fail "$1: ParaView check failed (exit $rc)"
    ! grep -q "Skipping unrecognized array type" pv.txt || fail "$1: ParaView skipped an array"
  done
  ok "ParaView: OpenDataFile's default reader, Xdmf3ReaderT and XDMFReader read every frame as in H5MD"
else
  echo "skipped: no pvpython (the ParaView check; Debian: apt-get install paraview python3-paraview)"
fi

# meshio and h5py, when installed
if [ -n "$PYH5" ]; then
  for x in "heap.xdmf $h5_heap $attrs_heap" "copy-tumbler/tumbler.xdmf copy-tumbler/tumbler.h5 $attrs_tumbler"; do
    set -- $x
    "$PYH5" "$GP_TEST_SRC/meshio_check.py" "$1" "$2" "$3" >m.txt 2>&1 || fail "$1: meshio: $(cat m.txt)"
    sed 's/^/     /' m.txt
  done
  ok "meshio's TimeSeriesReader reads both (the store's views and a copy) as in H5MD"
  "$PYH5" - "$h5_heap" "$h5_tumbler" >s.txt 2>&1 <<'PY' || fail "h5py string attributes: $(cat s.txt)"
import sys
import h5py
n = 0
for path in sys.argv[1:]:
    with h5py.File(path, "r") as f:
        objs = [f]
        f.visititems(lambda name, obj: objs.append(obj))
        for o in objs:
            for k, v in o.attrs.items():
                if isinstance(v, bytes) or getattr(v, "dtype", None) is not None and v.dtype.kind == "S":
                    sys.exit("%s: %s attrs[%r] = %r is bytes" % (path, o.name, k, v))
                items = v.tolist() if hasattr(v, "tolist") else v
                for s in items if isinstance(items, list) else [items]:
                    n += isinstance(s, str)
        flow = f["/parameters/granpipe"].attrs["flow"]
        assert isinstance(flow, str) and flow in ("heap", "tumbler"), flow
        boundary = f["/particles/all/box"].attrs["boundary"]
        assert len(boundary) == 3 and all(isinstance(b, str) for b in boundary), boundary
print("h5py %s: all %d string attributes of both trajectories are str" % (h5py.__version__, n))
PY
  sed 's/^/     /' s.txt
  ok "h5py reads the H5MD string attributes as str"
else
  echo "skipped: no python3 with h5py and meshio (Debian: apt-get install python3-h5py python3-meshio)"
fi
done_tests
