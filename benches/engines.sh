#!/usr/bin/env bash
# Native against rapier on the same scene, back to back: a saved rubble punched at μ = 0.3 to
# δ = DELTA_MM by each engine in turn, ROUNDS times, and the punch's wall time per simulated
# second of each run read from its summary.json (punch.wall_time_s over punch.steps × the
# engine's Δt).
#
#   benches/engines.sh [ROUNDS] [THREADS] [SCENARIO RUBBLE DELTA_MM]
#
# Defaults: ROUNDS = 3, THREADS = 2 (rapier runs on one thread whatever the setting), and the
# reduced keel_1p2m rubble (scenarios/quick.toml, validation/rubbles/keel_1p2m/rubble.json, 206
# blocks) to 60 mm. At full scale, e.g.
#   benches/engines.sh 2 2 scenarios/full_scale/depth_2p5m.toml \
#       validation/runs/depth_2p5m/generate/rubble.json 100
# Needs python3 to read the summaries. Run it with nothing else on the machine.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}
threads=${2:-2}
scenario=${3:-scenarios/quick.toml}
rubble=${4:-validation/rubbles/keel_1p2m/rubble.json}
delta_mm=${5:-60}
[[ "$delta_mm" =~ ^[1-9][0-9]*$ ]] || { echo "engines.sh: DELTA_MM must be a whole number of mm ≥ 1, got '$delta_mm'" >&2; exit 2; }
[[ -e "$rubble" || -e "$rubble.gz" ]] || { echo "engines.sh: no saved rubble $rubble" >&2; exit 2; }
delta_m=$(python3 -c "print($delta_mm / 1000)")
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || { echo "engines.sh: ROUNDS must be a whole number ≥ 1, got '$rounds'" >&2; exit 2; }
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed -e "s/^delta_max_m = .*/delta_max_m = $delta_m/" \
    -e "s/^snapshot_interval_m = .*/snapshot_interval_m = $delta_m/" \
    -e "s/^field_deltas_m = .*/field_deltas_m = [$delta_m]/" "$scenario" > "$work/scene.toml"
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
    target/release/keelsim --threads "$threads" punch "$work/scene.toml" \
      --rubble "$rubble" --friction 0.3 --engine "$engine" --out "$out" --quiet \
      >"$out.log" 2>&1 || { cat "$out.log" >&2; exit 1; }
    read -r wall sim rate < <(per_sim_s "$out")
    echo "round $r $engine: punch ${wall} s wall for ${sim} s simulated: ${rate} s wall per simulated s"
  done
done
