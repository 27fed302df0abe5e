#!/usr/bin/env bash
# Times a step of a saved rubble with the binary of BASE_REV and with the working tree's,
# back to back in one invocation, and prints both medians and their ratio.
#
#   benches/compare.sh BASE_REV [STATE] [ROUNDS] [THREADS]
#
# BASE_REV is built in a git worktree under target/compare/ (benches/base_build.sh); the
# working tree with `cargo build --release`. Each round
# runs `keelsim bench --blocks --state STATE --threads THREADS` with the base binary, then
# with the new one, and reads the "median step N ms" of each (the median of that run's
# timing windows). The ratio base/new is taken round by round, so a drift of the machine's
# speed between rounds cancels. Defaults: STATE = the committed depth_2p5m rubble (2066
# blocks), ROUNDS = 5, THREADS = 2. Run it with nothing else on the machine.
set -euo pipefail
cd "$(dirname "$0")/.."
base_rev=${1:?usage: benches/compare.sh BASE_REV [STATE] [ROUNDS] [THREADS]}
state=${2:-validation/runs/depth_2p5m/generate/rubble.json}
rounds=${3:-5}
threads=${4:-2}
[[ -e "$state" || -e "$state.gz" ]] || { echo "compare.sh: no saved state $state" >&2; exit 2; }
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || { echo "compare.sh: ROUNDS must be a whole number ≥ 1, got '$rounds'" >&2; exit 2; }

source benches/base_build.sh
build_base "$base_rev" compare.sh

step_ms() { # binary -> the saved state's median step (ms)
  "$1" bench --blocks --kernel-samples 1 --threads "$threads" --state "$state" \
    | sed -n 's/.*median step \([0-9.]*\) ms.*/\1/p'
}
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }

base_all=() new_all=() ratio_all=()
for ((r = 1; r <= rounds; r++)); do
  b=$(step_ms "$base_bin"); n=$(step_ms "$new_bin")
  ratio=$(awk -v b="$b" -v n="$n" 'BEGIN {printf "%.3f", b / n}')
  echo "round $r: base $b ms, new $n ms, ratio $ratio"
  base_all+=("$b") new_all+=("$n") ratio_all+=("$ratio")
done
echo "state $state, $threads threads, $rounds rounds"
echo "base $base_rev: median step $(printf '%s\n' "${base_all[@]}" | median) ms"
echo "new (working tree): median step $(printf '%s\n' "${new_all[@]}" | median) ms"
echo "ratio base/new: median $(printf '%s\n' "${ratio_all[@]}" | median) (min $(printf '%s\n' "${ratio_all[@]}" | sort -g | head -1), max $(printf '%s\n' "${ratio_all[@]}" | sort -g | tail -1))"
