#!/usr/bin/env bash
# The CLI contract over the fuzz corpora, on the real executable:
#   every file of corpus/*/malformed/ makes `kneeopt sweep` exit 2 and name
#   the file (and its line, when the file says "# error-line: N");
#   every file of corpus/*/valid/ loads (exit 0 or 1: a valid problem may
#   still have frames that fail), never 2 and never a signal.
# (The evaluation store's refusals are tested by test_store.)
# Problem files are read from a directory that links problems/ (as the
# fuzz targets read them, see fuzz_common.h); a problem file's "#set K=V"
# lines become --set options; a contact table is read as
#   kneeopt sweep natural_yz.yaml --set tibiofemoral_contact.table=FILE.
# Usage: tests/fuzz/cli_contract.sh KNEEOPT_EXECUTABLE   (CTest runs it)
set -uo pipefail
exe=$(realpath "${1:?usage: cli_contract.sh KNEEOPT_EXECUTABLE}")
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
ws=$(mktemp -d "${TMPDIR:-/tmp}/kneeopt-contract-XXXXXX")
trap 'rm -rf "$ws"' EXIT
for f in "$src"/problems/*; do ln -s "$f" "$ws/"; done

checked=0 failed=0
fail() {
  echo "FAIL: $*"
  failed=$((failed + 1))
}

# check KIND(valid|malformed) CORPUS_FILE NAME_IN_WS ARGS...
check() {
  local kind=$1 file=$2 name=$3
  shift 3
  local rc
  "$exe" sweep "$@" -o "$ws/out.csv" >"$ws/stdout" 2>"$ws/stderr"
  rc=$?
  checked=$((checked + 1))
  local rel=${file#"$src"/}
  if [ "$rc" -ge 128 ]; then
    fail "$rel: killed by signal $((rc - 128))"
    sed 's/^/    /' "$ws/stderr" | head -20
    return
  fi
  if [ "$kind" = valid ]; then
    if [ "$rc" -ne 0 ] && [ "$rc" -ne 1 ]; then
      fail "$rel: a valid seed exited $rc (expected 0 or 1):"
      sed 's/^/    /' "$ws/stderr" | head -5
    fi
    return
  fi
  if [ "$rc" -ne 2 ]; then
    fail "$rel: exited $rc (expected 2)"
    sed 's/^/    /' "$ws/stderr" | head -5
    return
  fi
  if ! grep -qF "$name" "$ws/stderr"; then
    fail "$rel: the message does not name $name:"
    sed 's/^/    /' "$ws/stderr" | head -5
    return
  fi
  local line
  line=$(sed -n 's/^# *error-line: *\([0-9][0-9]*\).*/\1/p' "$file" | head -1)
  if [ -n "$line" ] && ! grep -qF "$name:$line:" "$ws/stderr"; then
    fail "$rel: the message does not name line $line:"
    sed 's/^/    /' "$ws/stderr" | head -5
  fi
}

for kind in valid malformed; do
  for f in "$here"/corpus/problem/$kind/*; do
    [ -f "$f" ] || continue
    name="$ws/corpus-$(basename "$f")" # never a linked name
    cp "$f" "$name"
    sets=()
    while IFS= read -r s; do sets+=(--set "$s"); done \
      < <(sed -n 's/^#set //p' "$f")
    check "$kind" "$f" "$name" "$name" "${sets[@]}"
    rm -f "$name"
  done
  for f in "$here"/corpus/contact_table/$kind/*; do
    [ -f "$f" ] || continue
    name="$ws/corpus-$(basename "$f")" # never a linked name
    cp "$f" "$name"
    check "$kind" "$f" "$name" "$ws/natural_yz.yaml" \
      --set "tibiofemoral_contact.table=$name"
    rm -f "$name"
  done
done
echo "cli_contract: $checked corpus files, $failed failures"
[ "$failed" -eq 0 ] && [ "$checked" -gt 0 ]
