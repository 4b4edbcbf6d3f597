#!/usr/bin/env bash
# A real single-node SLURM cluster on this machine (loopback), from Debian's packages, to try
# `launcher=slurm` without a cluster. The test suite uses it too. Needs root (or sudo) and apt.
# It includes job accounting (slurmdbd on a local MariaDB), as real clusters do: submitit reads
# job states with sacct, and without it a cancelled job's sweep would wait forever.
#
#   scripts/local_slurm.sh start     install if needed, configure, start munged, slurmctld, slurmd
#   scripts/local_slurm.sh stop      stop slurmd and slurmctld (munged keeps running)
#   scripts/local_slurm.sh status    sinfo
set -euo pipefail
SUDO=$([ "$(id -u)" = 0 ] && echo "" || echo sudo)
host=$(hostname)

start() {
  if ! command -v slurmctld >/dev/null || ! command -v slurmdbd >/dev/null || ! command -v mariadbd >/dev/null; then
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq slurm-wlm slurmdbd mariadb-server munge >/dev/null
  fi
  $SUDO mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge /var/lib/munge /var/log/munge
  if [ ! -s /etc/munge/munge.key ]; then
    $SUDO dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
  fi
  $SUDO chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
  $SUDO chmod 400 /etc/munge/munge.key
  pgrep -x munged >/dev/null || $SUDO /usr/sbin/munged --force
  $SUDO tee /etc/slurm/slurm.conf >/dev/null <<CONF
ClusterName=local
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
JobAcctGatherType=jobacct_gather/none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
NodeName=$host CPUs=$(nproc) RealMemory=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 )) State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  pgrep -x mariadbd >/dev/null || $SUDO /etc/init.d/mariadb start >/dev/null
  $SUDO mysql -e "CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY 'slurm';
                  GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost'; FLUSH PRIVILEGES;"
  $SUDO tee /etc/slurm/slurmdbd.conf >/dev/null <<CONF
AuthType=auth/munge
DbdHost=localhost
SlurmUser=root
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageUser=slurm
StoragePass=slurm
StorageLoc=slurm_acct_db
PidFile=/run/slurmdbd.pid
LogFile=/var/log/slurm/slurmdbd.log
CONF
  $SUDO chmod 600 /etc/slurm/slurmdbd.conf
  pgrep -x slurmdbd >/dev/null || $SUDO /usr/sbin/slurmdbd
  for _ in $(seq 1 40); do sacctmgr -n list cluster >/dev/null 2>&1 && break; sleep 0.5; done
  sacctmgr -n -P list cluster format=cluster | grep -qx local || $SUDO sacctmgr -i add cluster local >/dev/null
  # Another cluster name in the saved state (an older setup) makes slurmctld refuse to start.
  grep -qsx local /var/spool/slurmctld/clustername || $SUDO rm -f /var/spool/slurmctld/clustername
  # A controller started without accounting (another recipe, e.g. the checks' slurm.sh) cannot gain
  # it by reconfiguring, and without sacct submitit never sees a cancelled job: restart it.
  if pgrep -x slurmctld >/dev/null && ! scontrol show config 2>/dev/null | grep -q 'AccountingStorageType *= *accounting_storage/slurmdbd'; then
    $SUDO kill "$(cat /run/slurmctld.pid)" 2>/dev/null || true
    for _ in $(seq 1 20); do pgrep -x slurmctld >/dev/null || break; sleep 0.5; done
  fi
  if pgrep -x slurmctld >/dev/null; then $SUDO scontrol reconfigure; else $SUDO /usr/sbin/slurmctld; fi
  pgrep -x slurmd >/dev/null || $SUDO /usr/sbin/slurmd
  for _ in $(seq 1 40); do
    if sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then echo "slurm up: $(sinfo -h -o '%P %D %t %C')"; return 0; fi
    sleep 0.5
  done
  echo "slurm did not come up; see /var/log/slurm/" >&2
  return 1
}

stop() {
  # Let finishing jobs report to the controller first (a job whose result file is written may
  # still be exiting); whatever still runs after 15 s is cancelled, so no node stays allocated.
  for _ in $(seq 1 30); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.5; done
  [ -n "$(squeue -h 2>/dev/null)" ] && { $SUDO scancel --full --user="$(id -un)" 2>/dev/null; sleep 2; }
  for daemon in slurmd slurmctld slurmdbd; do
    if pid=$(cat /run/$daemon.pid 2>/dev/null); then $SUDO kill "$pid" 2>/dev/null || true; fi
  done
  $SUDO pkill -9 -x slurmstepd 2>/dev/null || true  # a step whose daemons are gone would linger
}

case "${1:-start}" in
  start) start ;;
  stop) stop ;;
  status) sinfo ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
