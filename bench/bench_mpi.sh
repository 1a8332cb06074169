#!/usr/bin/env bash
# bench_mpi.sh - designs per second of `kneeopt optimize` on 1 and 2 MPI
# ranks (one thread each) on this machine, and the inputs and answers of
# the scaling model of docs/mpi.md (kneeopt_bench_mpi).
#   bench/bench_mpi.sh [BUILD_MPI_DIR/kneeopt] [--budget N] [--rounds N]
# Rounds alternate 1 rank, 2 ranks (A/B interleaved on a shared machine);
# the rate is run.json's rate_per_s (designs per second of the run).  On a
# machine that other work shares (load above the cores) the wall rates
# say little; the CPU seconds of the whole job (every rank, mpirun's
# start-up included) show what the second rank costs: 2 x CPU(1) / CPU(2)
# is the speedup two free cores would give when the ranks share the work
# evenly (the designs each evaluated are in the `kneeopt: mpi:` line).
set -euo pipefail
cd "$(dirname "$0")/.."
EXE=${1:-build-mpi/kneeopt}
shift || true
BUDGET=6000
ROUNDS=2
while [ $# -gt 0 ]; do
  case "$1" in
    --budget) BUDGET=$2; shift ;;
    --rounds) ROUNDS=$2; shift ;;
    *) echo "bench_mpi.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
# one machine: more ranks than cores allowed, no binding, shared memory
# (docs/mpi.md, "Running on one machine and in containers")
MPIRUN=(mpirun --oversubscribe --bind-to none --mca btl self,vader)
[ "$(id -u)" -eq 0 ] && MPIRUN+=(--allow-run-as-root)
export OMPI_MCA_btl_vader_single_copy_mechanism=none
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
rate() { sed -n 's/.*"rate_per_s": \([0-9.eE+-]*\).*/\1/p' "$1/run.json"; }
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores"
TIMEFORMAT='%R %U %S'
for r in $(seq "$ROUNDS"); do
  for n in 1 2; do
    # wall, user and system seconds of the job (all its ranks)
    t=$( { time "${MPIRUN[@]}" -n "$n" "$EXE" optimize problems/hinge_design.yaml \
      -o "$OUT/n$n" --budget "$BUDGET" -j 1 --force --no-curves -q ; } 2>&1 )
    read -r wall user sys <<<"$t"
    cpu=$(awk -v u="$user" -v s="$sys" 'BEGIN { print u + s }')
    printf 'round %d: %d rank(s): %.0f designs/s (run.json), wall %.2f s, CPU %.2f s (%.0f designs per CPU-second)\n' \
      "$r" "$n" "$(rate "$OUT/n$n")" "$wall" "$cpu" \
      "$(awk -v b="$BUDGET" -v c="$cpu" 'BEGIN { print b / c }')"
  done
  cmp -s "$OUT/n1/evaluations.csv" "$OUT/n2/evaluations.csv" \
    && echo "round $r: evaluations.csv byte-identical on 1 and 2 ranks"
done
BENCH=$(dirname "$EXE")/kneeopt_bench_mpi
[ -x "$BENCH" ] && "${MPIRUN[@]}" -n 2 "$BENCH"
