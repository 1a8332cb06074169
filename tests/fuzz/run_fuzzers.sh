#!/usr/bin/env bash
# Runs each fuzz target for a bounded time from its corpus
# (corpus/TARGET/valid and corpus/TARGET/malformed; the evaluation store's
# made by make_log_seeds.sh) and its dictionary.
# New inputs go to a scratch corpus, never into the source tree.  Any
# crash, leak, sanitizer report, timeout (> 10 s on one input) or
# out-of-memory (> 2 GiB) fails, and the input is printed.
# Usage: tests/fuzz/run_fuzzers.sh FUZZ_BUILD_DIR [SECONDS_PER_TARGET] [TARGET...]
#   (SECONDS_PER_TARGET defaults to 60; TARGETs to all four)
set -uo pipefail
build=$(realpath "${1:?usage: run_fuzzers.sh FUZZ_BUILD_DIR [SECONDS] [TARGET...]}")
secs=${2:-60}
shift $(($# < 2 ? $# : 2))
here=$(cd "$(dirname "$0")" && pwd)
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(problem contact_table evaluation_log trial_csv)
scratch=$(mktemp -d "${TMPDIR:-/tmp}/kneeopt-fuzzrun-XXXXXX")
trap 'rm -rf "$scratch"' EXIT
status=0

# The evaluation store's seeds are made by this build's kneeopt
# (KNEEOPT_EXE, default build/kneeopt), and the valid ones must resume.
if [[ " ${targets[*]} " == *" evaluation_log "* ]]; then
  "$here/make_log_seeds.sh" "$scratch/seeds" \
    "${KNEEOPT_EXE:-$here/../../build/kneeopt}"
  if ! KO_FUZZ_EXPECT_RESUME=1 "$build/tests/fuzz/fuzz_evaluation_log" \
      "$scratch/seeds/valid"/* >"$scratch/seeds.log" 2>&1; then
    echo "FAIL: a valid evaluation-store seed does not resume:"
    grep -E "fuzz:|ERROR" "$scratch/seeds.log" | head -5
    status=1
  fi
fi

for t in "${targets[@]}"; do
  exe="$build/tests/fuzz/fuzz_$t"
  src="$here/corpus/$t"
  [ "$t" != evaluation_log ] || src="$scratch/seeds"
  mkdir -p "$scratch/$t/new" "$scratch/$t/artifacts"
  start=$(date +%s)
  "$exe" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 \
    -max_len=4096 -print_final_stats=1 -dict="$here/$t.dict" \
    -artifact_prefix="$scratch/$t/artifacts/" "$scratch/$t/new" \
    "$src/valid" "$src/malformed" \
    >"$scratch/$t/out" 2>&1
  rc=$?
  end=$(date +%s)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$scratch/$t/out" | tail -1)
  echo "fuzz_$t: ${execs:-?} executions in $((end - start)) s, exit $rc," \
    "$(find "$scratch/$t/new" -type f | wc -l) new corpus inputs"
  if [ "$rc" -ne 0 ]; then
    status=1
    echo "FAIL: fuzz_$t found a problem:"
    grep -E "ERROR|SUMMARY|fuzz:|==[0-9]+==|#[0-9]+ 0x" "$scratch/$t/out" | head -40
    for a in "$scratch/$t/artifacts"/*; do
      [ -f "$a" ] || continue
      echo "--- input $(basename "$a") ($(wc -c <"$a") bytes), as text:"
      head -c 2000 "$a" | cat -v
      echo
      echo "--- as base64 (decode into tests/fuzz/corpus/$t/malformed/NAME):"
      base64 -w 0 "$a" | head -c 8000
      echo
    done
  fi
done
exit $status
