#!/usr/bin/env bash
# The cluster test: starts a one-node SLURM cluster here (munged, slurmctld, slurmd, all in a
# temporary folder, on ports of their own), runs the tiny Table 2 ensemble of tests/sweep.rs
# (tests/data/t2.toml) through the scripts `keelsim sweep --slurm` writes, and checks that
#  - the results table and the report equal those of a local `keelsim sweep` of the same
#    manifest byte for byte (the table's wall-time columns aside: they measure the machine);
#  - a punch task sent SIGTERM (as SLURM does two minutes before a time limit) saves its state,
#    is requeued, resumes, and ends with the force record of the uninterrupted run, bit for bit;
#  - a punch task whose case can never succeed (a missing saved rubble) ends FAILED, not requeued.
# The daemons are stopped by their process ids at the end, whatever the result.
# Needs root (slurmd) and Debian's slurm-wlm and munge (.ci/run installs them).
# Usage: tests/slurm/run.sh   (KEELSIM=path/to/keelsim to test another build)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
keelsim=${KEELSIM:-$root/target/release/keelsim}
fail() { echo "tests/slurm/run.sh: FAILED: $*" >&2; exit 1; }
say() { echo "tests/slurm/run.sh: $*"; }
[ "$(id -u)" -eq 0 ] || fail "needs root to start slurmd"
for c in munged slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
  command -v "$c" >/dev/null || fail "$c is missing: apt-get install slurm-wlm munge"
done
[ -x "$keelsim" ] || (cd "$root" && cargo build --release --quiet)

work=$(mktemp -d /tmp/keelsim_slurm.XXXXXX)
daemons=()
stop_daemons() {
  for pid in "${daemons[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${daemons[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
}
show_logs() {
  local status=$?
  stop_daemons
  if [ "$status" -ne 0 ]; then
    for f in "$work"/*.log "$work"/slurm/logs/*; do
      [ -f "$f" ] && { echo "--- $f"; tail -n 40 "$f"; }
    done
  fi
  rm -rf "$work"
  exit "$status"
}
trap show_logs EXIT

# 1. The cluster.
host=$(hostname)
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge.key"
munged --force --socket="$work/munge.socket" --key-file="$work/munge.key" \
  --pid-file="$work/munged.pid" --log-file="$work/munged.log" --seed-file="$work/munge.seed"
daemons+=("$(cat "$work/munged.pid")")
mkdir -p "$work/state" "$work/spool"
cat > "$work/slurm.conf" <<CONF
ClusterName=keelsimtest
SlurmctldHost=$host
SlurmUser=root
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
CredType=cred/munge
# A requeued job waits the credential lifetime (default 120 s) before it runs again.
AuthInfo=socket=$work/munge.socket,cred_expire=5
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MailProg=/bin/true
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld -D -i > "$work/slurmctld.out.log" 2>&1 &
daemons+=("$!")
slurmd -D > "$work/slurmd.out.log" 2>&1 &
daemons+=("$!")
for _ in $(seq 120); do
  [ "$(sinfo -h -o %T 2>/dev/null)" = "idle" ] && break
  sleep 0.5
done
[ "$(sinfo -h -o %T 2>/dev/null)" = "idle" ] || fail "the one-node cluster did not come up"
say "cluster up on $host"

# 2. The same ensemble run here, the reference.
ens="$work/ensemble"
mkdir -p "$ens"
cp "$root/tests/data/t2.toml" "$ens/t2.toml"
cp "$root/tests/data/tiny_sweep.toml" "$ens/tiny.toml"
signalled=runs/a/native-base-mu0p10
"$keelsim" sweep "$ens/t2.toml" --quiet 2> "$work/local.log" || fail "the local sweep failed: $(tail -n 5 "$work/local.log")"
mkdir -p "$work/local"
cp "$ens/t2.md" "$ens/t2_results.csv" "$ens/$signalled/force.csv" "$work/local/"
rm -rf "$ens/runs" "$ens"/t2.md "$ens"/t2_results.csv "$ens"/*.svg

# 3. The ensemble as SLURM job arrays, one core a task (so two tasks run at once).
"$keelsim" sweep "$ens/t2.toml" --slurm "$work/slurm" --cpus-per-task 1 --time 10
submitted=$(sh "$work/slurm/submit.sh")
echo "$submitted"
job_of() { printf '%s\n' "$submitted" | sed -n "s/^$1: job \([0-9]*\)$/\1/p"; }
generate=$(job_of "generation array"); punch=$(job_of "punch array"); report=$(job_of "report")
[ -n "$generate" ] && [ -n "$punch" ] && [ -n "$report" ] || fail "submit.sh did not name three jobs"
# SIGTERM to the batch shell of punch task 1 (the case $signalled) once it runs: what SLURM
# sends two minutes before a time limit (--signal=B:TERM@120).
running() { [ "$(squeue -h -j "${punch}_1" -o %T 2>/dev/null)" = RUNNING ] && [ -e "$ens/$signalled/sweep.lock" ]; }
for _ in $(seq 1200); do
  running && break
  sleep 0.05
done
running || fail "punch task 1 did not start"
# slurmctld 22.05 may answer "Job can not be altered now" to a task that has just started,
# though it delivers the signal, and scancel then retries for a minute and fails: what counts
# is what the task did, checked in its log below.
timeout 5 scancel --signal=TERM --batch "${punch}_1" || say "scancel: status $? (see above)"
say "sent SIGTERM to punch task ${punch}_1"

# 4. Everything ends within the bound.
for _ in $(seq 600); do
  [ -z "$(squeue -h -j "$generate,$punch,$report" 2>/dev/null)" ] && break
  sleep 0.5
done
[ -z "$(squeue -h -j "$generate,$punch,$report")" ] || fail "jobs still queued after 300 s: $(squeue)"

# 5. The same results.
log1=$(ls "$work/slurm/logs/punch-${punch}_1.out")
grep -q "requeueing task 1" "$log1" || fail "punch task 1 was not requeued: $(cat "$log1")"
grep -q "restart 1" "$log1" || fail "punch task 1 did not run again: $(cat "$log1")"
cmp "$work/local/force.csv" "$ens/$signalled/force.csv" || fail "the resumed punch differs from the uninterrupted one"
cmp "$work/local/t2.md" "$ens/t2.md" || fail "the report differs from the local one: $(diff "$work/local/t2.md" "$ens/t2.md")"
# The table without its wall-time columns.
machine_free() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i ~ /wall/) skip[i] = 1 }
           { line = ""; for (i = 1; i <= NF; i++) if (!(i in skip)) line = line $i ","; print line }' "$1"
}
diff <(machine_free "$work/local/t2_results.csv") <(machine_free "$ens/t2_results.csv") \
  || fail "the results table differs from the local one"
[ "$(wc -l < "$ens/t2_results.csv")" -eq 6 ] || fail "the results table does not list 5 cases"

# 6. A case that can never succeed (its saved rubble is missing) ends FAILED: exit status 75
#    asks for a requeue, and only a signal with the state saved may give it.
bad="$work/bad"
mkdir -p "$bad"
cp "$root/tests/data/tiny_sweep.toml" "$bad/tiny.toml"
printf 'name = "bad"\nfrictions = [0.3]\n[[rubbles]]\nname = "a"\nscenario = "tiny.toml"\nrubble = "no_such_rubble.json"\n' > "$bad/bad.toml"
"$keelsim" sweep "$bad/bad.toml" --slurm "$work/slurm_bad" --cpus-per-task 1 --time 10
submitted=$(sh "$work/slurm_bad/submit.sh")
echo "$submitted"
bad_punch=$(job_of "punch array")
[ -n "$bad_punch" ] || fail "submit.sh of the failing ensemble named no punch array"
for _ in $(seq 240); do
  [ -z "$(squeue -h -j "$bad_punch" 2>/dev/null)" ] && break
  sleep 0.5
done
[ -z "$(squeue -h -j "$bad_punch")" ] || fail "the failing case is still queued after 120 s (requeued?): $(squeue)"
state=$(scontrol show job "$bad_punch" | grep -o 'JobState=[A-Z_]*' | head -n 1)
[ "$state" = "JobState=FAILED" ] || fail "the failing case ended in $state, not FAILED"
log_bad=$(ls "$work/slurm_bad/logs/punch-${bad_punch}_1.out")
grep -q "no_such_rubble.json" "$log_bad" || fail "the failing case's log does not name the missing rubble: $(cat "$log_bad")"
if grep -q "requeueing" "$log_bad"; then fail "the failing case was requeued: $(cat "$log_bad")"; fi
say "passed: the SLURM ensemble equals the local one, the requeued punch resumed bit for bit, and a case that cannot succeed ended FAILED"
