#!/usr/bin/env bash
# Stop the single-node test cluster started by tests/slurm/setup.sh (slurmd, slurmctld,
# munged), by the pids those daemons recorded. Idempotent; packages stay installed.
set -uo pipefail
RUN_DIR=/run/strutt-slurm

stop_pidfile() {
    local f=$1 name=$2
    [[ -f $f ]] || return 0
    local pid
    pid=$(cat "$f")
    if kill -0 "$pid" 2>/dev/null; then
        echo "[slurm-teardown] stopping $name ($pid)" >&2
        kill "$pid" 2>/dev/null
        for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
        kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null
    fi
    rm -f "$f"
}

stop_pidfile "$RUN_DIR/slurmd.pid" slurmd
stop_pidfile "$RUN_DIR/slurmctld.pid" slurmctld
stop_pidfile /run/munge/munged.pid munged
exit 0
