#!/usr/bin/env bash
# Native against rapier on the same scene, back to back: the reduced keel_1p2m rubble
# (validation/quick_case/rubble.json, 206 blocks) punched at μ = 0.3 to δ = 60 mm by each
# engine in turn, ROUNDS times, and the punch's wall time per simulated second of each run
# read from its summary.json (punch.wall_time_s over punch.steps × the engine's Δt).
#
#   benches/engines.sh [ROUNDS] [THREADS]
#
# Defaults: ROUNDS = 3, THREADS = 2 (rapier runs on one thread whatever the setting). Needs
# python3 to read the summaries. Run it with nothing else on the machine.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}
threads=${2:-2}
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || { echo "engines.sh: ROUNDS must be a whole number ≥ 1, got '$rounds'" >&2; exit 2; }
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed -e 's/^delta_max_m = .*/delta_max_m = 0.06/' \
    -e 's/^snapshot_interval_m = .*/snapshot_interval_m = 0.05/' \
    -e 's/^field_deltas_m = .*/field_deltas_m = [0.05]/' scenarios/quick.toml > "$work/keel_1p2m_60mm.toml"
per_sim_s() { # run folder -> "wall_s simulated_s wall_per_simulated_s"
  python3 - "$1/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
p = s["punch"]
dt = s["rapier"]["dt"] if s["engine"] == "rapier" else p["numerics"]["dt"]
sim = p["steps"] * dt
print(f'{p["wall_time_s"]:.2f} {sim:.2f} {p["wall_time_s"] / sim:.2f}')
PY
}
for ((r = 1; r <= rounds; r++)); do
  for engine in native rapier; do
    out="$work/$engine-$r"
    target/release/keelsim --threads "$threads" punch "$work/keel_1p2m_60mm.toml" \
      --rubble validation/quick_case/rubble.json --friction 0.3 --engine "$engine" --out "$out" --quiet \
      >"$out.log" 2>&1 || { cat "$out.log" >&2; exit 1; }
    read -r wall sim rate < <(per_sim_s "$out")
    echo "round $r $engine: punch ${wall} s wall for ${sim} s simulated: ${rate} s wall per simulated s"
  done
done
