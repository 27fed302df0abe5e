#!/usr/bin/env bash
# Native against rapier on the same scene, back to back: a saved rubble punched at μ = 0.3 to
# δ = DELTA_MM by each engine in turn, ROUNDS times, and the punch's wall time per simulated
# second of each run read from its summary.json (punch.wall_time_s over punch.steps × the
# engine's Δt).
#
#   benches/engines.sh [ROUNDS] [THREADS] [SCENARIO RUBBLE DELTA_MM [SECTION.KEY=VALUE ...]]
#
# Defaults: ROUNDS = 3, THREADS = 2 (rapier runs on one thread whatever the setting), and the
# reduced keel_1p2m rubble (scenarios/quick.toml, validation/rubbles/keel_1p2m/rubble.json, 206
# blocks) to 60 mm. At full scale, e.g.
#   benches/engines.sh 2 2 scenarios/full_scale/depth_2p5m.toml \
#       validation/runs/depth_2p5m/generate/rubble.json 100
# Settings after DELTA_MM apply to the native punch only (rapier keeps its own numerics), e.g.
# the quick-look tier: numerics.contact_refresh_m=1.0e-4 punch.active_radius_m=8.0
# Needs python3 to read the summaries. Run it with nothing else on the machine.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}
threads=${2:-2}
scenario=${3:-scenarios/quick.toml}
rubble=${4:-validation/rubbles/keel_1p2m/rubble.json}
delta_mm=${5:-60}
native_settings=("${@:6}")
[[ "$delta_mm" =~ ^[1-9][0-9]*$ ]] || { echo "engines.sh: DELTA_MM must be a whole number of mm ≥ 1, got '$delta_mm'" >&2; exit 2; }
[[ -e "$rubble" || -e "$rubble.gz" ]] || { echo "engines.sh: no saved rubble $rubble" >&2; exit 2; }
delta_m=$(python3 -c "print($delta_mm / 1000)")
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || { echo "engines.sh: ROUNDS must be a whole number ≥ 1, got '$rounds'" >&2; exit 2; }
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed -e "s/^delta_max_m = .*/delta_max_m = $delta_m/" \
    -e "s/^snapshot_interval_m = .*/snapshot_interval_m = $delta_m/" \
    -e "s/^field_deltas_m = .*/field_deltas_m = [$delta_m]/" "$scenario" > "$work/rapier.toml"
# The native scene: the same file with each SECTION.KEY=VALUE set in its section.
python3 - "$work/rapier.toml" "$work/native.toml" "${native_settings[@]}" <<'PY' || exit 2
import re, sys
lines = open(sys.argv[1]).read().splitlines()
for setting in sys.argv[3:]:
    m = re.fullmatch(r"([a-z_]+)\.([a-z_0-9]+)=(\S+)", setting)
    if not m:
        sys.exit(f"engines.sh: a setting is SECTION.KEY=VALUE, got '{setting}'")
    section, key, value = m.groups()
    try:
        start = lines.index(f"[{section}]")
    except ValueError:
        sys.exit(f"engines.sh: the scenario has no [{section}] for '{setting}'")
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("[")), len(lines))
    at = next((i for i in range(start + 1, end) if re.match(rf"{key}\s*=", lines[i])), None)
    if at is None:
        lines.insert(start + 1, f"{key} = {value}")
    else:
        lines[at] = f"{key} = {value}"
open(sys.argv[2], "w").write("\n".join(lines) + "\n")
PY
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
echo "native settings: ${native_settings[*]:-none, the scenario as it is}"
for ((r = 1; r <= rounds; r++)); do
  for engine in native rapier; do
    out="$work/$engine-$r"
    target/release/keelsim --threads "$threads" punch "$work/$engine.toml" \
      --rubble "$rubble" --friction 0.3 --engine "$engine" --out "$out" --quiet \
      >"$out.log" 2>&1 || { cat "$out.log" >&2; exit 1; }
    read -r wall sim rate < <(per_sim_s "$out")
    echo "round $r $engine: punch ${wall} s wall for ${sim} s simulated: ${rate} s wall per simulated s"
  done
done
