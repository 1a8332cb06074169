#!/usr/bin/env bash
# Makes the valid seeds of fuzz_evaluation_log again, from real runs of
# kneeopt on tests/data/analytic_front.yaml: needed after a change of the
# evaluation log's format or of that problem file (CI's seed check fails
# then).  Usage: tests/fuzz/make_log_seeds.sh [KNEEOPT_EXECUTABLE]
set -euo pipefail
cd "$(dirname "$0")/../.."
exe=${1:-build/kneeopt}
out=tests/fuzz/corpus/evaluation_log/valid
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
rm -f "$out"/*.log
mkdir -p "$out"
run() { # NAME ARGS...: one run, its log kept as NAME.log
  local name=$1
  shift
  "$exe" optimize tests/data/analytic_front.yaml -o "$tmp/$name" --threads 1 \
    "$@" >/dev/null 2>&1
  cp "$tmp/$name/evaluations.log" "$out/$name.log"
}
run sobol --algorithm sobol --budget 24
run lhs --algorithm lhs --budget 16 --seed 7
run grid --algorithm grid --budget 16
run slsqp --algorithm nlopt:slsqp --budget 40
run cobyla --algorithm nlopt:cobyla --budget 30
# a log cut inside its last line, as a kill -9 leaves it: resumed
head -c -9 "$out/sobol.log" >"$out/sobol_cut.log"
ls -l "$out"
