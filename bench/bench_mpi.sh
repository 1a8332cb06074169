#!/usr/bin/env bash
# bench_mpi.sh - designs per second of `kneeopt optimize` on 1 and 2 MPI
# ranks (one thread each) on this machine, and the inputs and answers of
# the scaling model of docs/mpi.md (kneeopt_bench_mpi).
#   bench/bench_mpi.sh [BUILD_MPI_DIR/kneeopt] [--budget N] [--rounds N]
# Rounds alternate 1 rank, 2 ranks (A/B interleaved on a shared machine);
# the rate is run.json's rate_per_s (designs per second of the run).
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
for r in $(seq "$ROUNDS"); do
  for n in 1 2; do
    "${MPIRUN[@]}" -n "$n" "$EXE" optimize problems/hinge_design.yaml \
      -o "$OUT/n$n" --budget "$BUDGET" -j 1 --force --no-curves -q
    echo "round $r: $n rank(s): $(rate "$OUT/n$n") designs/s"
  done
  cmp -s "$OUT/n1/evaluations.csv" "$OUT/n2/evaluations.csv" \
    && echo "round $r: evaluations.csv byte-identical on 1 and 2 ranks"
done
BENCH=$(dirname "$EXE")/kneeopt_bench_mpi
[ -x "$BENCH" ] && "${MPIRUN[@]}" -n 2 "$BENCH"
