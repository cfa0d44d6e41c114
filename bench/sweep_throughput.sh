#!/usr/bin/env bash
# Sweep throughput on 1 and 2 threads, side by side in one run: the same grid of the default scenario
# (2N points, N = 16 by default, of 2 s each: the first 2 s of the Tekken2 trot with u0 and the fore knee gain varied).
# Build first: cargo build --release -p spinal. Usage: bench/sweep_throughput.sh [POINTS_PER_KEY]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${CARGO_TARGET_DIR:-target}/release/spinal"
n="${1:-16}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for threads in 1 2; do
  line=$(RAYON_NUM_THREADS=$threads "$bin" sweep --set duration=2 \
    --vary "upper.u0=1.0:2.0:$n" --vary "reflex.spring_damper.fore.knee_c_gain=2:6:2" \
    --out "$out/$threads" | grep '^time')
  echo "threads=$threads  $line"
done
