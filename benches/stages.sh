#!/usr/bin/env bash
# Where a step's instructions go, exact and under a tier: callgrind counts (one thread) of
# `keelsim bench --blocks --state STATE` runs of 20 and 40 steps, so that the difference spans
# one whole cycle of the refresh's 20-step limit on a hold, split by the step's stages.
#
#   benches/stages.sh STATE [BENCH OPTIONS OF THE TIER ...]
#
# e.g. benches/stages.sh benches/depth_2p5m_punch_253mm.json --contact-refresh-m 1e-4 \
#          --active-radius-m 8
# A bench run with a tier's options times the exact window and then the tier's, so the
# tier's step is that run's per-step difference less the exact run's. Prints CSV: stage,
# instructions per exact step, per tier step. Instruction counts do not depend on what else
# runs on the machine; a run takes about 5 minutes under valgrind at full scale.
set -euo pipefail
cd "$(dirname "$0")/.."
state=${1:?usage: benches/stages.sh STATE [BENCH OPTIONS OF THE TIER ...]}
shift
[[ -e "$state" || -e "$state.gz" ]] || { echo "stages.sh: no saved state $state" >&2; exit 2; }
command -v valgrind >/dev/null || { echo "stages.sh: needs valgrind (apt-get install valgrind)" >&2; exit 2; }
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for kind in exact tier; do
  [[ $kind == tier && $# == 0 ]] && continue
  for n in 20 40; do
    opts=()
    [[ $kind == tier ]] && opts=("$@")
    valgrind --tool=callgrind --callgrind-out-file="$work/$kind-$n.out" target/release/keelsim \
      --threads 1 bench --blocks --steps "$n" --repeats 1 --kernel-samples 1 --state "$state" \
      "${opts[@]}" >"$work/$kind-$n.log" 2>&1 || { cat "$work/$kind-$n.log" >&2; exit 1; }
  done
done
grep -h "saved state" "$work"/*-40.log | sed 's/^/# /'
python3 - "$work" <<'PY'
import os, re, subprocess, sys
work = sys.argv[1]
# Inclusive counts of the functions that are the step's stages (world.rs's stage list).
stages = {
    "contact stage (pair and boundary loops)": r"src/world.rs:keelsim::world::World::compute_forces::\{\{closure\}\} \[",
    "block pairs, exact": r"src/contact/pair.rs:keelsim::contact::pair::block_pair_cached \[",
    "block pairs, refreshed": r"src/contact/refresh.rs:keelsim::contact::refresh::block_pair_refreshed \[",
    "block-boundary contacts": r"src/contact/boundary.rs:keelsim::contact::boundary::block_boundary \[",
}
def counts(path):
    out = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", "--auto=no", path],
                         capture_output=True, text=True, check=True, cwd="/").stdout
    c = {"total": int(re.search(r"([\d,]+) \(100\.0%\)\s+PROGRAM TOTALS", out).group(1).replace(",", ""))}
    for name, pattern in stages.items():
        hits = [int(l.split()[0].replace(",", "")) for l in out.splitlines() if re.search(pattern, l)]
        c[name] = max(hits, default=0)
    return c
def per_step(kind):
    a, b = counts(f"{work}/{kind}-20.out"), counts(f"{work}/{kind}-40.out")
    return {k: (b[k] - a[k]) / 20 for k in a}
exact = per_step("exact")
tier = None
if os.path.exists(f"{work}/tier-40.out"):
    both = per_step("tier")
    tier = {k: both[k] - exact[k] for k in both}
def rows(c):
    pairs = c["block pairs, exact"] + c["block pairs, refreshed"]
    return {
        "block pairs (kernel and law)": pairs,
        "block-boundary contacts": c["block-boundary contacts"],
        "rest of the contact stage": c["contact stage (pair and boundary loops)"] - pairs - c["block-boundary contacts"],
        "outside the contact stage (integration, geometry, broad phase, checks)": c["total"] - c["contact stage (pair and boundary loops)"],
        "whole step": c["total"],
    }
print("stage,exact_instructions_per_step,tier_instructions_per_step")
e = rows(exact)
t = rows(tier) if tier else {}
for k in e:
    print(f"{k},{e[k]:.0f},{t[k]:.0f}" if tier else f"{k},{e[k]:.0f},")
PY
