#!/usr/bin/env bash
# Instructions per control step of the benchmark flights, counted by callgrind: repeatable for a
# given binary whatever else the shared machine is doing (wall times there swing by 10-50 % and
# with code layout; docs/performance.md). With a commit (or any git revision) as argument, the
# same flights of that commit too, built in a worktree under /tmp, side by side.
#
#   tools/perf/instructions.sh            # this tree
#   tools/perf/instructions.sh 7d46937    # this tree against commit 7d46937
#
# Needs valgrind (on every machine of this project's kind). About 40 s per tree.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=$(pwd)

# The flights: 100 s helix at 1 ms, no log (the sweep's and Monte Carlo's case).
# Also the rigid body under SE(3) and PID: the peers' flight (python/benchmarks/compare.py) and
# the tuned table's baselines.
flights=("paper bsc" "paper fbsc" "rigid_body bsc" "rigid_body fbsc" "rigid_body se3" "rigid_body pid")
steps=100000

build() { # $1: source tree, $2: target dir
  (cd "$1" && CARGO_TARGET_DIR="$2" cargo build -q --release -p rotorlab --example profile_flight)
}

count() { # $1: binary, $2...: profile_flight arguments; prints the instruction count
  local out
  # A revision whose profile_flight does not know a flight (pid before 2026-12-17) prints n/a.
  out=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null --error-exitcode=0 "$1" "${@:2}" 2>&1 >/dev/null) || true
  echo "$out" | grep -q '^Error' && return 0
  echo "$out" | sed -n 's/.*refs: *\([0-9,]*\).*/\1/p' | tr -d ,
}

trees=("$here|$here/target")
if [ $# -ge 1 ]; then
  rev=$(git rev-parse --short "$1")
  wt="/tmp/rotorlab-instructions-$rev"
  [ -d "$wt" ] || git worktree add -f --detach "$wt" "$rev" >/dev/null
  trees+=("$wt|$wt/target")
fi

printf '%-18s' "flight"
for t in "${trees[@]}"; do
  src=${t%%|*}
  printf ' %22s' "$(cd "$src" && git rev-parse --short HEAD)$( [ -z "$(cd "$src" && git status --porcelain)" ] || echo '+dirty')"
done
echo "   (instructions per step)"
for t in "${trees[@]}"; do build "${t%%|*}" "${t##*|}"; done
for f in "${flights[@]}"; do
  printf '%-18s' "$f"
  for t in "${trees[@]}"; do
    # One flight; its fixed costs (scenario, FFT plans, spectra) are ~1-4 % of the count.
    n=$(count "${t##*|}/release/examples/profile_flight" $f nolog 1)
    if [ -z "$n" ]; then printf ' %22s' "n/a"; continue; fi
    printf ' %22s' "$(awk -v n="$n" -v s="$steps" 'BEGIN { printf "%d (%.1fM)", n / s, n / 1e6 }')"
  done
  echo
done
