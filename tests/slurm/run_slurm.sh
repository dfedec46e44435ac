#!/usr/bin/env bash
# A sweep on a real Slurm cluster: installs Debian's slurm-wlm and munge where missing,
# starts a one-node cluster on this machine (munged, slurmctld, slurmd in the
# background, no systemd), submits contrib/slurm/submit.sh's array job (4 tasks) and its
# merge job, waits for them, and checks that the merged table equals the local run's
# byte for byte; then the same for a diagnosis (contrib/slurm/submit_diagnosis.sh). Stops the daemons it started, by PID. A daemon that does not start
# fails the test with its log.
set -euo pipefail
cd "$(dirname "$0")/../.."
root="$(pwd)"
# SERVOSCOPE_BIN: a servoscope binary to use; otherwise the release build.
servoscope="${SERVOSCOPE_BIN:-}"
if [ -z "$servoscope" ]; then
    target="${CARGO_TARGET_DIR:-target}"
    cargo build --release -p servoscope
    servoscope="$(cd "$target/release" && pwd)/servoscope"
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q slurm-wlm munge >/dev/null 2>&1 ||
        { apt-get update -q >/dev/null && apt-get install -y -q slurm-wlm munge >/dev/null; }
fi

work="$(mktemp -d)"
pids=()
stop() {
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
    wait 2>/dev/null || true
    rm -rf "$work"
}
trap stop EXIT
fail() {
    echo "slurm test: $1" >&2
    for log in "$work"/*.log; do
        [ -f "$log" ] && { echo "--- $log" >&2; tail -20 "$log" >&2; }
    done
    exit 1
}

# munge: a key of our own and a socket in the work folder.
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge.key"
mkdir -p "$work/munge"
socket="$work/munge/munge.socket"
munged --force --foreground --key-file="$work/munge.key" --socket="$socket" \
    --pid-file="$work/munged.pid" --log-file="$work/munged.log" --seed-file="$work/munge.seed" \
    >"$work/munged.out.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$socket" ] && break; sleep 0.2; done
[ -S "$socket" ] || fail "munged did not start"

# The node is this machine under its own name, reached on the loopback address.
host="$(hostname -s)"
cat > "$work/slurm.conf" <<CONF
ClusterName=servoscope-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
mkdir -p "$work/state" "$work/spool"
export SLURM_CONF="$work/slurm.conf"
slurmctld -D -i >"$work/slurmctld.out.log" 2>&1 &
pids+=($!)
slurmd -D >"$work/slurmd.out.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do
    sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)' && break
    sleep 0.3
done
sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)' || fail "the node did not come up"

# The study: 12 Monte Carlo runs of the reference actuator's step response.
run="$work/run"
mkdir -p "$run"
cd "$run"
{
    echo "t,x_cmd"
    for k in $(seq 0 200); do
        if [ "$k" -ge 20 ]; then x=0.001; else x=0; fi
        echo "$(awk "BEGIN { print $k * 0.001 }"),$x"
    done
} > step.csv
study=(--data step.csv --samples 12 --dist 'beta=normal(1.2e9,5%)' --dist 'Cd=uniform(0.6,0.7)' --seed 3)
"$servoscope" sweep "$root/models/ddv_actuator.ron" "${study[@]}" -o local.csv 2>/dev/null
"$servoscope" sweep "$root/models/ddv_actuator.ron" "${study[@]}" --plan plan.json
merge_job=$(SERVOSCOPE="$servoscope" "$root/contrib/slurm/submit.sh" plan.json 4 table.csv parts)

for _ in $(seq 600); do
    [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
    sleep 0.5
done
[ -z "$(squeue -h -o %i)" ] || fail "jobs still queued after 300 s: $(squeue -h)"
state=$(sacct -n -X -j "$merge_job" -o State 2>/dev/null | tr -d ' ' || true)
[ -f table.csv ] || fail "no merged table (merge job $merge_job ${state:-state unknown}); $(cat servoscope-*.out 2>/dev/null | tail -5)"
[ "$(ls parts | wc -l)" -eq 4 ] || fail "expected 4 shard tables, found: $(ls parts)"
cmp table.csv local.csv || fail "the merged table differs from the local run"
echo "slurm test: 4 array tasks and the merge job gave the local table byte for byte"

# A diagnosis: measurements of the step with a 10 ms sensor lag the model lacks,
# screened by 4 array tasks and concluded by the merge job.
model="$root/models/ddv_actuator.ron"
"$servoscope" apply "$model" --effect sensor_lag --data step.csv -o lag.ron >/dev/null 2>&1
"$servoscope" run lag.ron --data step.csv --set sensor_tau_s=0.01 -o truth.csv 2>/dev/null
paste -d, step.csv <(cut -d, -f2 truth.csv | sed '1s/.*/x/') > measured.csv
diagnosis=(--data measured.csv --only sensor_lag,control_delay,stribeck_friction,piston_leakage)
"$servoscope" diagnose "$model" "${diagnosis[@]}" --json local.json >/dev/null 2>&1
"$servoscope" diagnose "$model" "${diagnosis[@]}" --plan diagnosis_plan.json 2>/dev/null
merge_job=$(SERVOSCOPE="$servoscope" "$root/contrib/slurm/submit_diagnosis.sh" \
    diagnosis_plan.json 4 merged.json diagnosis_parts)
for _ in $(seq 600); do
    [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
    sleep 0.5
done
[ -z "$(squeue -h -o %i)" ] || fail "diagnosis jobs still queued after 300 s: $(squeue -h)"
[ -f merged.json ] || fail "no merged diagnosis (merge job $merge_job); $(cat servoscope-diagnose-*.out 2>/dev/null | tail -5)"
cmp merged.json local.json || fail "the merged diagnosis differs from the local run"
grep -q '"verdict": "sensor_lag"' merged.json || fail "the diagnosis missed the sensor lag: $(grep verdict merged.json)"
echo "slurm test: 4 array tasks and the merge job gave the local diagnosis byte for byte"
