#!/usr/bin/env bash
# Regenerates the tuned contenders of "tuned on equal budget" (docs/tuning.md): each spec tuned on
# the same budget; its tune.md, history.csv and best_contender.toml kept in examples/tuned/results/<name>/,
# the eight best_contender.toml joined into examples/tuned/contenders.toml (embedded in the binary).
# Every file is a function of the specs alone: `cargo test -p rotorlab-cli --release --test tuned`
# regenerates them with the built binary and fails on any byte that differs.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-out/tuned}
cargo build --release -q -p rotorlab-cli
: > examples/tuned/contenders.toml.new
for c in bsc_sat fbsc pid se3 stsmc lqr indi nmpc; do
  /usr/bin/time -f "$c: %e s" ./target/release/rotorlab tune "examples/tuned/$c.toml" -q --no-figures --force --out "$out/$c"
  mkdir -p "examples/tuned/results/$c"
  for f in tune.md history.csv best_contender.toml; do cp "$out/$c/$f" "examples/tuned/results/$c/$f"; done
  cat "$out/$c/best_contender.toml" >> examples/tuned/contenders.toml.new
  echo >> examples/tuned/contenders.toml.new
done
{ echo "# Tuned by examples/tuned/regenerate.sh (CMA-ES, 600 evaluations each on the same training battery)."; cat examples/tuned/contenders.toml.new; } > examples/tuned/contenders.toml
rm examples/tuned/contenders.toml.new
