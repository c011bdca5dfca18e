#!/usr/bin/env bash
# A real single-node Slurm on loopback, for the sweep tests, started without systemd.
#
#   source .ci/slurm.sh && slurm_up DIR     # installs if needed, starts munged, slurmctld, slurmd
#   slurm_down                              # stops them by their pidfiles
#
# slurm_up exports SLURM_CONF. The process tracking is proctrack/linuxproc: the cgroup
# default fails silently on these machines (tasks never run yet are reported COMPLETED).

slurm_up() {
    local d
    d=$(realpath -m "$1")
    if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
            slurmctld slurmd munge slurm-client >/dev/null
    fi
    mkdir -p "$d/munge" "$d/spool/ctld" "$d/spool/d" "$d/log"
    # munged needs every directory above its socket to be searchable by all.
    chmod 755 "$d"
    chmod 711 "$d/munge"
    mungekey -c -f -k "$d/munge/munge.key" >/dev/null 2>&1
    munged --key-file="$d/munge/munge.key" --socket="$d/munge/munge.socket" \
        --pid-file="$d/munge/munged.pid" --seed-file="$d/munge/munged.seed" \
        --log-file="$d/log/munged.log"
    cat >"$d/slurm.conf" <<CONF
ClusterName=ci
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$d/munge/munge.socket
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerParameters=batch_sched_delay=0
ReturnToService=2
CommunicationParameters=NoInAddrAny,NoCtldInAddrAny
StateSaveLocation=$d/spool/ctld
SlurmdSpoolDir=$d/spool/d
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/log/slurmctld.log
SlurmdLogFile=$d/log/slurmd.log
NodeName=localhost CPUs=2 State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF="$d/slurm.conf"
    SLURM_STATE_DIR="$d"
    slurmctld
    slurmd -N localhost
    local i
    for i in $(seq 1 150); do
        if [ "$(sinfo -h -o %T 2>/dev/null | head -n1)" = "idle" ]; then
            return 0
        fi
        sleep 0.2
    done
    echo "slurm did not come up; logs in $d/log" >&2
    return 1
}

slurm_down() {
    local d=${SLURM_STATE_DIR:-}
    [ -n "$d" ] || return 0
    local pidfile pid
    for pidfile in "$d/slurmd.pid" "$d/slurmctld.pid" "$d/munge/munged.pid"; do
        [ -f "$pidfile" ] || continue
        pid=$(cat "$pidfile")
        kill -TERM "$pid" 2>/dev/null || continue
        for _ in $(seq 1 50); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
    done
}
