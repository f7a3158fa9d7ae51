# Every granpipe command shown in docs/*.md and README.md runs (docs_commands.py: extraction rules
# and conventions). Without GP_DOCS_QUICKSTART the commands that need DEM results are listed, not
# run; with GP_DOCS_QUICKSTART=1 (the dem-slow test) the quickstart runs once first and they run
# against its store.
. "$GP_TEST_SRC/../exec/lib.sh"
command -v python3 >/dev/null || fail "python3 missing"
mode=
if [ "${GP_DOCS_QUICKSTART:-0}" = 1 ]; then
  mkdir -p quickstart && cp -r "$GP_SOURCE_DIR/pipelines" quickstart/
  (cd quickstart && "$GP" run pipelines/quickstart.yaml -j "$(nproc)") > qs.log 2>&1 || fail "quickstart: $(tail -20 qs.log)"
  ok "the quickstart ran"
  mode=--quickstart
fi
python3 "$GP_TEST_SRC/docs_commands.py" "$GP" "$GP_SOURCE_DIR" "$WS" $mode > dc.txt 2>&1
st=$?
cat dc.txt
[ $st = 0 ] || fail "a command shown in the docs failed (above)"
ok "$(tail -n 1 dc.txt)"
done_tests
