# The man pages (scripts/man-pages, help2man): one per command plus granpipe.1, each rendered by
# `man -l` with its NAME and the command's usage. Skipped without help2man or man.
. "$GP_TEST_SRC/../exec/lib.sh"
if ! command -v help2man >/dev/null || ! command -v man >/dev/null; then
  echo "SKIP: help2man or man is not installed (apt-get install help2man man-db)"; exit 0
fi
"$GP_SOURCE_DIR/scripts/man-pages" "$GP" out > mp.txt 2>&1 || fail "man-pages: $(cat mp.txt)"
cmds=$("$GP" --help | awk '/^commands:/ { on = 1; next } on && /^  [a-z]/ { print $1 }')
n=$(echo "$cmds" | wc -l)
[ "$(ls out/granpipe*.1 | wc -l)" = $((n + 1)) ] || fail "expected $((n + 1)) pages: $(ls out)"
for c in $cmds; do
  MANWIDTH=100 man -l "out/granpipe-$c.1" > r.txt 2> e.txt || fail "man -l granpipe-$c.1: $(cat e.txt)"
  grep -q "^NAME" r.txt && tr -s " " < r.txt | grep -q "granpipe-$c - " || fail "granpipe-$c.1 NAME: $(head -5 r.txt)"
  tr -s " " < r.txt | grep -q "usage: granpipe $c" || fail "granpipe-$c.1 lacks the usage: $(head -12 r.txt)"
  [ ! -s e.txt ] || fail "man warns on granpipe-$c.1: $(cat e.txt)"
done
MANWIDTH=100 man -l out/granpipe.1 | grep -A1 "^ *archive" | grep -q "results that travel" || fail "granpipe.1 lacks the command list"
[ -f "$GP_BUILD_DIR/man/granpipe.1" ] || fail "the build made no man pages in $GP_BUILD_DIR/man"
ok "$((n + 1)) man pages generated from --help; man -l renders each with NAME and usage"
done_tests
