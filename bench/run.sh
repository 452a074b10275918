#!/usr/bin/env bash
# `make bench`: runs the benchmarks that are built (build/bench/*).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -x build/bench/engine_bench ]; then
  # the engine's time-step loop: the reference crane and its rigid /
  # small-angle variants (medians of repeated runs); with
  # build/bench/baseline/ present (bench/baseline.sh), also checks the
  # trajectories against that saved dump (see bench/engine_bench.c)
  echo "== engine (reference crane, rigid and small-angle variants, one core)"
  args=(--runs "${BENCH_RUNS:-21}")
  [ -d build/bench/baseline ] && args+=(--check build/bench/baseline)
  build/bench/engine_bench "${args[@]}"
fi
if [ -x build/bench/render_bench ]; then
  echo "== render (reference crane, default sizes, both cores)"
  build/bench/render_bench 7
  echo "== render on one core (taskset -c 0, LP_NUM_THREADS=0)"
  LP_NUM_THREADS=0 taskset -c 0 build/bench/render_bench 7
fi
if [ -x build/crane-server ] && command -v wrk >/dev/null; then
  echo "== service (wrk on loopback, POST /api/v1/simulations of the reference crane)"
  bash bench/server_bench.sh "${BENCH_SECONDS:-10}"
fi
if [ -x build/crane-server ]; then
  # the durable store: latency each backend adds, a fleet's throughput,
  # jobs lost on kill -9, takeover time (a throwaway PostgreSQL in build/)
  echo "== durable store (SQLite, PostgreSQL with fsync on; bench/store_bench.py)"
  python3 bench/store_bench.py "${BENCH_STORE_REQUESTS:-300}"
fi
