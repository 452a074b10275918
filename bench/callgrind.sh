#!/usr/bin/env bash
# Instructions per step of the engine: callgrind's inclusive count of
# cd_simulate (equilibrium, integration, sampling, summary) for one run of a
# variant of build/bench/engine_bench, divided by its steps. Usage:
# bench/callgrind.sh [VARIANT] [SPEC] (reference, rigid or small; default
# reference of data/paper-crane.json). Prints "VARIANT: N instructions per
# step (I in S steps)".
set -euo pipefail
cd "$(dirname "$0")/.."
variant=${1:-reference}
spec=${2:-data/paper-crane.json}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
valgrind --tool=callgrind --callgrind-out-file="$out/cg" --toggle-collect=cd_simulate \
  build/bench/engine_bench --spec "$spec" --runs 1 --only "$variant" >"$out/stdout" 2>"$out/stderr"
steps=$(awk -v v="$variant" '$1 == v { print $7 }' "$out/stdout")
ir=$(callgrind_annotate --inclusive=yes "$out/cg" 2>/dev/null |
  awk '/engine\/simulate.c:cd_simulate / && !n++ { gsub(",", "", $1); print $1 }')
if [ -z "$steps" ] || [ -z "$ir" ]; then
  echo "callgrind: no figure for $variant" >&2
  exit 1
fi
awk -v v="$variant" -v ir="$ir" -v s="$steps" \
  'BEGIN { printf "%-10s %8.0f instructions per step (%d in %d steps)\n", v, ir / s, ir, s }'
