#!/usr/bin/env bash
# `make bench`: runs the benchmarks that are built (build/bench/*).
set -euo pipefail
cd "$(dirname "$0")/.."
echo "machine: $(grep -m1 '^model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), $(date -u +%Y-%m-%dT%H:%MZ)"
if [ -x build/bench/engine_bench ]; then
  # the engine's time-step loop: the reference crane and its rigid /
  # small-angle variants (medians of repeated runs); with
  # build/bench/baseline/ present (bench/baseline.sh), also checks the
  # trajectories against that saved dump (see bench/engine_bench.c)
  echo "== engine (reference crane, rigid and small-angle variants, one core)"
  args=(--runs "${BENCH_RUNS:-21}")
  [ -d build/bench/baseline ] && args+=(--check build/bench/baseline)
  build/bench/engine_bench "${args[@]}"
  # instructions per step (callgrind, cd_simulate inclusive / steps): the
  # figure of issue 14, independent of the machine's load; and the 64-link
  # chain of the tests (cost per step linear in the links)
  if command -v valgrind >/dev/null; then
    echo "== engine instructions per step (callgrind; $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores)"
    for v in reference rigid small; do bash bench/callgrind.sh "$v"; done
    echo -n "chain-64   " && bash bench/callgrind.sh reference tests/engine/chain-64.json | cut -c12-
  fi
fi
if [ -x build/bench/result_bench ]; then
  echo "== result writer (shortest round-trip numbers; JSON and CSV of the reference run, one core)"
  build/bench/result_bench "${BENCH_RUNS:-21}"
fi
if [ -x build/bench/render_bench ]; then
  echo "== render (reference crane, default sizes, both cores)"
  build/bench/render_bench 7
  echo "== video (reference run, 960x720, 25 fps: drawing, encoding, whole)"
  build/bench/render_bench --video
  build/bench/render_bench --video-webm
  echo "== render on one core (taskset -c 0, LP_NUM_THREADS=0)"
  LP_NUM_THREADS=0 taskset -c 0 build/bench/render_bench 7
fi
if [ -x build/cranesim ] && command -v hyperfine >/dev/null; then
  # cranesim links the engine alone; cranesim-full also the renderer
  # (OSMesa, LLVM, cairo), whose loading is the difference
  echo "== CLI start-up (cranesim validate of the reference crane)"
  hyperfine -N --warmup 3 --runs "${BENCH_RUNS:-21}" \
    "build/cranesim validate data/paper-crane.json" \
    "build/cranesim-full validate data/paper-crane.json" 2>&1 | grep -E 'Benchmark|Time|Range'
fi
if [ -x build/tests/crane-server-memcheck ] && command -v valgrind >/dev/null; then
  # the light request's instructions, by part (load-independent)
  echo "== service instructions per light POST (callgrind; reference crane, no images, a fresh run)"
  for b in memory sqlite; do bash bench/server_callgrind.sh "$b" 10; done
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
if [ -x build/cranesim ] && command -v python3 >/dev/null; then
  echo "== study (cranesim study, grid of c_z x load mass; runs/s, speed-up, peak resident memory)"
  bash bench/study_bench.sh "${BENCH_STUDY_VARIANTS:-10000}" "${BENCH_STUDY_SMALL:-400}"
fi
