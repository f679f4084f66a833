#!/usr/bin/env bash
# Stand up a single-node Slurm cluster on this machine (localhost), for the sharded-map test.
#
# Idempotent, run as root: installs Debian's slurm-wlm (slurmctld + slurmd) and munge if
# missing, writes /etc/slurm/slurm.conf for one node (this host, all its CPUs), makes the
# munge key, starts munged, slurmctld and slurmd directly (no systemd, no cgroups:
# proctrack/linuxproc, task/none) and waits until `sinfo` shows the node idle.
# Undo with tests/slurm/teardown.sh.
set -euo pipefail

WAIT_SECONDS=${SLURM_SETUP_WAIT:-90}
LOG_DIR=/var/log/slurm
CONF=/etc/slurm/slurm.conf
STATE=/var/spool/slurmctld
SPOOL=/var/spool/slurmd
RUN_DIR=/run/strutt-slurm

log() { echo "[slurm-setup] $*" >&2; }

if [[ $(id -u) -ne 0 ]]; then
    log "must run as root"; exit 1
fi

# 1. Packages.
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
    || ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
    log "installing slurm-wlm and munge (Debian packages)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null
fi

NODE=$(hostname -s)
CPUS=$(nproc)
# Leave 10 % of the memory to the system; RealMemory is in MB.
MEM_MB=$(free -m | awk '/^Mem:/ { printf "%d", $2 * 0.9 }')

mkdir -p "$LOG_DIR" "$STATE" "$SPOOL" "$RUN_DIR" /etc/slurm
chmod 755 "$STATE" "$SPOOL"

# 2. slurm.conf: one node, one partition, the daemons run as root, no accounting.
cat >"$CONF.new" <<CONF
# Written by tests/slurm/setup.sh: single-node test cluster on localhost.
ClusterName=strutt-test
SlurmctldHost=${NODE}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
StateSaveLocation=${STATE}
SlurmdSpoolDir=${SPOOL}
SlurmctldPidFile=${RUN_DIR}/slurmctld.pid
SlurmdPidFile=${RUN_DIR}/slurmd.pid
SlurmctldLogFile=${LOG_DIR}/slurmctld.log
SlurmdLogFile=${LOG_DIR}/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=10
Waittime=0
DefMemPerCPU=512
NodeName=${NODE} NodeAddr=127.0.0.1 CPUs=${CPUS} RealMemory=${MEM_MB} State=UNKNOWN
PartitionName=debug Nodes=${NODE} Default=YES MaxTime=INFINITE State=UP
CONF
mv "$CONF.new" "$CONF"
# No cgroup plugin is configured (proctrack/linuxproc, task/none); slurmd 22.05 still
# initialises its cgroup layer at start, autodetecting v1 or v2 without a cgroup.conf. A
# cgroup.conf left by an earlier try that named an unknown plugin would stop slurmd.
if [[ -f /etc/slurm/cgroup.conf ]] && grep -q 'strutt' /etc/slurm/cgroup.conf; then
    rm -f /etc/slurm/cgroup.conf
fi

# 3. munge: key (made once), runtime dirs, daemon.
mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
if [[ ! -s /etc/munge/munge.key ]]; then
    log "creating the munge key"
    if command -v mungekey >/dev/null; then
        mungekey --create --keyfile=/etc/munge/munge.key --force
    else
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
    fi
fi
chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
chmod 700 /etc/munge /var/lib/munge /var/log/munge
chmod 755 /run/munge
chmod 400 /etc/munge/munge.key
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    log "starting munged"
    runuser -u munge -- /usr/sbin/munged
fi
for _ in $(seq 1 50); do
    munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break
    sleep 0.2
done
munge -n | unmunge >/dev/null || { log "munge does not work"; exit 1; }

# 4. Slurm daemons (a previous setup's daemons are restarted so they read this conf).
pid_alive() { [[ -f $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null; }
if pid_alive "$RUN_DIR/slurmctld.pid"; then
    scontrol reconfigure >/dev/null 2>&1 || true
else
    log "starting slurmctld"
    /usr/sbin/slurmctld -c    # -c: clear previous job state (a fresh test cluster)
fi
if ! pid_alive "$RUN_DIR/slurmd.pid"; then
    log "starting slurmd"
    if ! /usr/sbin/slurmd; then
        # Autodetection failed (e.g. a cgroup v2-only host without delegation): name the
        # cgroup version explicitly and retry once per version.
        for plugin in cgroup/v2 cgroup/v1; do
            log "slurmd failed; retrying with CgroupPlugin=$plugin"
            printf '# Written by tests/slurm/setup.sh (strutt)\nCgroupPlugin=%s\n' "$plugin" \
                >/etc/slurm/cgroup.conf
            /usr/sbin/slurmd && break
        done
        pid_alive "$RUN_DIR/slurmd.pid" || {
            tail -n 20 "$LOG_DIR/slurmd.log" >&2; log "slurmd does not start"; exit 1; }
    fi
fi

# 5. Wait for the node to be idle.
deadline=$((SECONDS + WAIT_SECONDS))
while :; do
    state=$(sinfo -h -n "$NODE" -o '%t' 2>/dev/null | head -n1 || true)
    case "$state" in
        idle|mix|alloc) break ;;
        down*|drain*|unk*|"") ;;
    esac
    if (( SECONDS > deadline )); then
        log "node $NODE not idle after ${WAIT_SECONDS}s (state '${state}')"
        tail -n 20 "$LOG_DIR/slurmctld.log" "$LOG_DIR/slurmd.log" >&2 || true
        exit 1
    fi
    # A node left down by an earlier run: bring it back.
    if [[ $state == down* || $state == drain* ]]; then
        scontrol update NodeName="$NODE" State=RESUME >/dev/null 2>&1 || true
    fi
    sleep 1
done
log "node $NODE is $state ($CPUS CPUs, ${MEM_MB} MB)"
