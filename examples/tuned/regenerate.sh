#!/usr/bin/env bash
# Regenerates the tuned contenders of "tuned on equal budget" (docs/tuning.md): each spec tuned on
# the same budget, then their best_contender.toml joined into examples/tuned/contenders.toml.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-out/tuned}
cargo build --release -q -p rotorlab-cli
: > examples/tuned/contenders.toml.new
for c in bsc_sat fbsc pid se3 stsmc; do
  /usr/bin/time -f "$c: %e s" ./target/release/rotorlab tune "examples/tuned/$c.toml" -q --out "$out/$c"
  cat "$out/$c/best_contender.toml" >> examples/tuned/contenders.toml.new
  echo >> examples/tuned/contenders.toml.new
done
{ echo "# Tuned by examples/tuned/regenerate.sh (CMA-ES, 150 evaluations each on the same training flights)."; cat examples/tuned/contenders.toml.new; } > examples/tuned/contenders.toml
rm examples/tuned/contenders.toml.new
