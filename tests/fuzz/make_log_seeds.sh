#!/usr/bin/env bash
# Makes the seeds of fuzz_evaluation_log again (valid and malformed), from
# real runs of kneeopt on tests/data/analytic_front.yaml: needed after a
# change of the evaluation log's format (CI's seed check and cli_contract
# fail then).  Usage: tests/fuzz/make_log_seeds.sh [KNEEOPT_EXECUTABLE]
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
# The hash of the problem changes with the problem struct: the seeds hold
# a placeholder that the target and cli_contract.sh fill in.
sed -i '1s/problem_hash=[0-9a-f]*/problem_hash=@HASH@/' "$out"/*.log
# a log cut inside its last line, as a kill -9 leaves it: resumed
head -c -9 "$out/sobol.log" >"$out/sobol_cut.log"

# The malformed seeds: each a valid log with one edit that --resume must
# refuse, naming the log and the line.
bad=tests/fuzz/corpus/evaluation_log/malformed
rm -f "$bad"/*.log
mkdir -p "$bad"
sed '1s/problem_hash=@HASH@/problem_hash=0123456789abcdef/' \
  "$out/sobol.log" >"$bad/other_problem.log"
sed '5d' "$out/sobol.log" >"$bad/index_gap.log"
sed '2d' "$out/lhs.log" >"$bad/no_column_line.log"
sed '6a # round 0 end' "$out/sobol.log" >"$bad/marker_in_sampler_log.log"
sed '4s/^\([0-9]*\),[^,]*,/\1,0.123,/' "$out/sobol.log" >"$bad/design_differs.log"
# the first marker's design count one too many
awk '!done && /^# round 0 task/ { sub(/ evals [0-9]+/, " evals " \
  (substr($0, index($0, " evals ") + 7) + 1)); done = 1 } { print }' \
  "$out/slsqp.log" >"$bad/marker_count_edited.log"
sed '0,/^# round 0 task/s/^# round 0 task.*/# round 0 task 9 kind 7 aim zz/' \
  "$out/slsqp.log" >"$bad/marker_unknown.log"
# values that are not finite numbers (found by fuzz_evaluation_log): an
# objective that overflows, a design value NaN, an objective not a number
awk -F, -v OFS=, 'NR == 3 { $6 = "0.0945251525E77673" } { print }' \
  "$out/sobol.log" >"$bad/objective_overflow.log"
awk -F, -v OFS=, 'NR == 7 { $2 = "nan" } { print }' \
  "$out/slsqp.log" >"$bad/design_nan.log"
awk -F, -v OFS=, 'NR == 9 { $6 = "abc" } { print }' \
  "$out/sobol.log" >"$bad/objective_not_a_number.log"
ls -l "$out" "$bad"
