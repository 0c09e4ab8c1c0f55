#!/usr/bin/env bash
# A throwaway one-node Slurm cluster on localhost (Debian 12's slurm-wlm 22.05
# and munge, run as root, no systemd), for tests and trying the batch scripts:
#
#   eval "$(bash scripts/slurm/local_cluster.sh start DIR)"   # exports SLURM_CONF
#   sbatch ...; squeue; ...
#   bash scripts/slurm/local_cluster.sh stop DIR
#
# Everything (config, munge key and socket, state, spool, logs, pid files)
# lives in DIR. Needs: apt-get install slurmctld slurmd slurm-client munge.
set -euo pipefail
cmd=${1:?start or stop}
dir=$(mkdir -p "${2:?DIR}" && cd "$2" && pwd)
case "$cmd" in
start)
  mkdir -p "$dir"/munge "$dir"/state "$dir"/spool "$dir"/log
  # munged refuses a key it does not own; the socket's folders must be 755.
  [ -f "$dir/munge/munge.key" ] || mungekey --create --keyfile="$dir/munge/munge.key" >/dev/null
  chmod 600 "$dir/munge/munge.key"
  chmod 755 "$dir" "$dir/munge"
  munged --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket.2" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munge.seed" --force
  host=$(hostname)
  cpus=$(nproc)
  cat >"$dir/slurm.conf" <<CONF
ClusterName=skinfit
SlurmctldHost=$host
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket.2
CredType=cred/munge
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF="$dir/slurm.conf"
  slurmctld -f "$SLURM_CONF"
  slurmd -f "$SLURM_CONF"
  for _ in $(seq 1 50); do
    if sinfo -h -o %t 2>/dev/null | grep -q idle; then echo "export SLURM_CONF=$dir/slurm.conf"; exit 0; fi
    sleep 0.2
  done
  echo "slurm did not come up; logs in $dir/log" >&2
  exit 1
  ;;
stop)
  for p in slurmd slurmctld munge/munged; do
    [ -f "$dir/$p.pid" ] && kill "$(cat "$dir/$p.pid")" 2>/dev/null || true
  done
  sleep 0.5
  ;;
*)
  echo "usage: $0 start|stop DIR" >&2
  exit 1
  ;;
esac
