#!/usr/bin/env bash
# Makes seeds for fuzz_evaluation_log from real runs of kneeopt on
# tests/data/analytic_front.yaml: OUT/valid/*.bin (stores that resume) and
# OUT/malformed/*.bin (one damage each).  The store's fingerprint holds
# kneeopt's version and the problem's hash, so run_fuzzers.sh makes the
# seeds with the kneeopt just built rather than committing them.
# Usage: tests/fuzz/make_log_seeds.sh OUT [KNEEOPT_EXECUTABLE]
set -euo pipefail
out=$(realpath -m "${1:?usage: make_log_seeds.sh OUT [KNEEOPT_EXECUTABLE]}")
cd "$(dirname "$0")/../.."
exe=${2:-build/kneeopt}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out/valid" "$out/malformed"
run() { # NAME ARGS...: one run, its store kept as NAME.bin
  local name=$1
  shift
  "$exe" optimize tests/data/analytic_front.yaml -o "$tmp/$name" --threads 1 \
    "$@" >/dev/null 2>&1
  cp "$tmp/$name/evaluations.bin" "$out/valid/$name.bin"
}
run sobol --algorithm sobol --budget 24
run lhs --algorithm lhs --budget 16 --seed 7
run grid --algorithm grid --budget 16
run slsqp --algorithm nlopt:slsqp --budget 40
run cobyla --algorithm nlopt:cobyla --budget 30
# a store cut inside its only block, as a kill -9 leaves it: the block is
# dropped and the run starts again (no design resumed: not a valid seed)
head -c -9 "$out/valid/sobol.bin" >"$out/malformed/sobol_cut.bin"
# damage: a byte of a row flipped (the block's checksum fails), the
# fingerprint edited
python3 - "$out" <<'PY'
import sys
out = sys.argv[1]
d = bytearray(open(out + "/valid/slsqp.bin", "rb").read())
d[len(d) // 2] ^= 0x40
open(out + "/malformed/byte_flipped.bin", "wb").write(d)
d = bytearray(open(out + "/valid/sobol.bin", "rb").read())
i = d.find(b"seed=1")
d[i + 5] = ord("2")
open(out + "/malformed/fingerprint_edited.bin", "wb").write(d)
PY
