#!/usr/bin/env bash
# Times a step of one saved state exact and with each opt-in tier of validation/
# tradeoff_full.toml, and prints each tier's speed-up over the exact step.
#
#   benches/tiers.sh STATE [ROUNDS] [THREADS] [STEPS]
#
# STATE is a saved rubble or a punch's checkpoint (a state taken mid-punch has the plug
# moving, which is what the tiers are for; a rubble at rest gives their ceiling). Each round
# runs, for each tier, `keelsim bench --blocks --state STATE --threads THREADS` with the
# tier's option, which times the exact step and then the tier's step in one process; the
# ratio exact/tier is taken within that process, so a drift of the machine's speed between
# runs cancels, and its median over the rounds is printed with its range. Defaults:
# ROUNDS = 3, THREADS = 2, STEPS = 40 steps per timing window (3 windows each). The binary
# is the working tree's (`cargo build --release` first). Run it with nothing else on the
# machine.
set -euo pipefail
cd "$(dirname "$0")/.."
state=${1:?usage: benches/tiers.sh STATE [ROUNDS] [THREADS] [STEPS]}
rounds=${2:-3}
threads=${3:-2}
steps=${4:-40}
[[ -e "$state" || -e "$state.gz" ]] || { echo "tiers.sh: no saved state $state" >&2; exit 2; }
for v in "$rounds" "$threads" "$steps"; do
  [[ "$v" =~ ^[1-9][0-9]*$ ]] || { echo "tiers.sh: ROUNDS, THREADS and STEPS must be whole numbers ≥ 1, got '$v'" >&2; exit 2; }
done
cargo build --release --quiet
bin=target/release/keelsim

# The tiers of validation/tradeoff_full.toml: name, then bench options.
tiers=(
  "refresh_1e-5|--contact-refresh-m 1e-5"
  "refresh_3e-5|--contact-refresh-m 3e-5"
  "refresh_1e-4|--contact-refresh-m 1e-4"
  "refresh_3e-4|--contact-refresh-m 3e-4"
  "active_5m|--active-radius-m 5"
  "active_6m|--active-radius-m 6"
  "active_8m|--active-radius-m 8"
  "refresh_1e-4_active_8m|--contact-refresh-m 1e-4 --active-radius-m 8"
)
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
declare -A ratios exact_ms tier_ms
for ((r = 1; r <= rounds; r++)); do
  for t in "${tiers[@]}"; do
    name=${t%%|*} opts=${t#*|}
    # shellcheck disable=SC2086 # the options are words
    out=$("$bin" bench --blocks --kernel-samples 1 --steps "$steps" --repeats 3 --threads "$threads" \
      --state "$state" $opts)
    # The first "saved state" line is the exact step, the second the tier's.
    steps_ms=$(grep '^saved state' <<<"$out" | sed -n 's/.*median step \([0-9.]*\) ms.*/\1/p')
    e=$(sed -n 1p <<<"$steps_ms") n=$(sed -n 2p <<<"$steps_ms")
    ratio=$(awk -v e="$e" -v n="$n" 'BEGIN {printf "%.3f", e / n}')
    echo "round $r $name: exact $e ms, tier $n ms, speed-up $ratio"
    ratios[$name]+="$ratio "
    exact_ms[$name]+="$e "
    tier_ms[$name]+="$n "
  done
done
echo "state $state, $threads threads, $rounds rounds of 3 windows of $steps steps"
echo "tier | exact step (ms) | tier step (ms) | speed-up: median (min … max)"
for t in "${tiers[@]}"; do
  name=${t%%|*}
  rs=$(tr ' ' '\n' <<<"${ratios[$name]}" | grep .)
  echo "$name | $(tr ' ' '\n' <<<"${exact_ms[$name]}" | grep . | median) | $(tr ' ' '\n' <<<"${tier_ms[$name]}" | grep . | median) | $(median <<<"$rs") ($(sort -g <<<"$rs" | head -1) … $(sort -g <<<"$rs" | tail -1))"
done
