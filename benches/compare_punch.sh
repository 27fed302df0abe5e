#!/usr/bin/env bash
# A whole punch of one saved rubble with the binary of BASE_REV and with the working tree's,
# back to back: the end-to-end counterpart of benches/compare.sh, with every stage of the
# punch (records, snapshots, analysis) and the rubble's own course through δ.
#
#   benches/compare_punch.sh BASE_REV [SCENARIO] [RUBBLE] [ROUNDS] [THREADS]
#
# Each round runs `keelsim punch SCENARIO --rubble RUBBLE --threads THREADS --quiet` under
# /usr/bin/time with the base binary, then with the new one, into folders it removes after,
# and prints both wall times (the punch's own `punch.wall_time_s` from summary.json, and the
# process's elapsed time), the punch's steps and τ_δ0, and the ratio base/new of the punch
# wall times, round by round. Defaults: the detailed case (scenarios/full_scale/detailed.toml)
# on its committed rubble (validation/runs/fast_detailed/rubble.json), ROUNDS = 1, THREADS = 2;
# a round takes about half an hour. BASE_REV is built as benches/base_build.sh says. Needs
# python3 to read the summaries. Run it with nothing else on the machine.
set -euo pipefail
shopt -s inherit_errexit # a punch that fails inside $(punch …) stops the script
cd "$(dirname "$0")/.."
usage="usage: benches/compare_punch.sh BASE_REV [SCENARIO] [RUBBLE] [ROUNDS] [THREADS]"
base_rev=${1:?$usage}
scenario=${2:-scenarios/full_scale/detailed.toml}
rubble=${3:-validation/runs/fast_detailed/rubble.json}
rounds=${4:-1}
threads=${5:-2}
[[ -f "$scenario" ]] || { echo "compare_punch.sh: no scenario file $scenario" >&2; exit 2; }
[[ -e "$rubble" || -e "$rubble.gz" ]] || { echo "compare_punch.sh: no saved rubble $rubble" >&2; exit 2; }
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || { echo "compare_punch.sh: ROUNDS must be a whole number ≥ 1, got '$rounds'" >&2; exit 2; }

source benches/base_build.sh
build_base "$base_rev" compare_punch.sh
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

punch() { # binary label -> "punch_wall_s elapsed_s steps tau_delta0_pa"
  local out="$work/$2"
  /usr/bin/time -f "%e" -o "$work/elapsed" "$1" punch "$scenario" --rubble "$rubble" \
    --threads "$threads" --out "$out" --quiet >/dev/null
  python3 - "$out/summary.json" "$(cat "$work/elapsed")" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"{s['punch']['wall_time_s']:.1f} {sys.argv[2]} {s['punch']['steps']} {s['tau_delta0_pa']:.1f}")
PY
  rm -rf "$out"
}

ratios=()
for ((r = 1; r <= rounds; r++)); do
  base=$(punch "$base_bin" base) # an assignment, so that a failed punch stops the script
  new=$(punch "$new_bin" new)
  read -r bw be bs bt <<<"$base"
  read -r nw ne ns nt <<<"$new"
  ratio=$(awk -v b="$bw" -v n="$nw" 'BEGIN {printf "%.3f", b / n}')
  echo "round $r: base punch $bw s (elapsed $be s, $bs steps, τ_δ0 $bt Pa);" \
    "new punch $nw s (elapsed $ne s, $ns steps, τ_δ0 $nt Pa); ratio $ratio"
  ratios+=("$ratio")
done
echo "scenario $scenario, rubble $rubble, $threads threads, $rounds rounds, base $base_rev"
echo "ratio base/new of the punch wall times: $(printf '%s ' "${ratios[@]}")"
