# bench/results/record.sh: sourced by the benches to append one row per run to their CSV file in
# bench/results/ (committed: the history of the figures is data). Not run on its own.
#
#   record_row NAME HEADER FIELD...   append the fields to bench/results/NAME.csv, after the
#                                     columns date, commit, machine, load that it fills itself
#
# HEADER is the comma-separated list of the bench's own columns (then `note`, always last: the
# RECORD_NOTE environment variable). A file whose header differs is not appended to (the bench
# says so and exits non-zero): add columns by starting a new file, not by shifting old rows.
# Environment: RECORD=0 records nothing (a trial run); RESULTS_DIR writes elsewhere
# (default: bench/results beside this file); RECORD_NOTE, free text for the row's note.
# Commas and line breaks in a field become ';' and ' '.

record_csv_field() { printf '%s' "$1" | tr ',\n' '; '; }

record_row() {
  local name=$1 header=$2
  shift 2
  [ "${RECORD:-1}" = 0 ] && return 0
  local here dir root file full commit row f
  here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
  root=$(cd "$here/../.." && pwd)
  dir=${RESULTS_DIR:-$here}
  mkdir -p "$dir"
  file=$dir/$name.csv
  full="date,commit,machine,load,$header,note"
  if [ ! -s "$file" ]; then
    echo "$full" >"$file"
  elif [ "$(head -n 1 "$file")" != "$full" ]; then
    echo "record: $file has other columns than this bench writes; not appended" >&2
    return 1
  fi
  # the code measured: HEAD, marked -dirty if tracked files differ from it (docs and the results
  # themselves excepted: they are not what a bench measures)
  commit=$(git -C "$root" rev-parse --short=7 HEAD 2>/dev/null || echo unknown)
  git -C "$root" diff --quiet HEAD -- . ':(exclude)bench/results' ':(exclude)docs' ':(exclude)*.md' \
    2>/dev/null || commit="$commit-dirty"
  row="$(date -u +%Y-%m-%dT%H:%M:%SZ),$commit,$(record_csv_field "$(uname -srm) nproc=$(nproc)")"
  row="$row,$(cut -d' ' -f1 /proc/loadavg 2>/dev/null)"
  for f in "$@"; do row="$row,$(record_csv_field "$f")"; done
  echo "$row,$(record_csv_field "${RECORD_NOTE:-}")" >>"$file"
  echo "record: one row appended to $file" >&2
}
