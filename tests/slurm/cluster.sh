#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for the live-cluster test (tests/slurm/check.sh):
# munge, MariaDB, slurmdbd (so that sacct works), slurmctld and slurmd, from Debian's packages
# (scripts/setup-deps.sh --slurm), with every state, spool, socket, log and pid file under DIR.
#   tests/slurm/cluster.sh start DIR   bring it up; DIR/env holds `export SLURM_CONF=...`
#   tests/slurm/cluster.sh stop DIR    stop every daemon it started, by the pid it recorded
# Needs root (munged and slurmd run as root here). Takes about 10-20 s to start.
set -euo pipefail
cmd=${1:?usage: cluster.sh start|stop DIR}
dir=${2:?usage: cluster.sh start|stop DIR}
dir=$(realpath -m "$dir")
started=$dir/started.pids  # "name pid" per daemon this script started, in start order

stop() {
  [ -f "$started" ] || return 0
  # Reverse start order: slurmd, slurmctld, slurmdbd, mariadbd, munged.
  tac "$started" | while read -r name pid; do
    if kill -0 "$pid" 2>/dev/null; then
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
      kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
      echo "cluster: stopped $name ($pid)" >&2
    fi
  done
  rm -f "$started"
}

if [ "$cmd" = stop ]; then
  stop
  exit 0
fi
[ "$cmd" = start ] || { echo "cluster.sh: unknown command '$cmd' (start | stop)" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || { echo "cluster.sh: needs root (munged --force and slurmd as root)" >&2; exit 2; }
for b in munged slurmctld slurmd slurmdbd mariadbd mariadb-install-db sbatch sacct sacctmgr; do
  command -v "$b" >/dev/null || { echo "cluster.sh: $b missing: run scripts/setup-deps.sh --slurm" >&2; exit 2; }
done
mkdir -p "$dir"/{state,spool,log,db,run}
: > "$started"
trap 'status=$?; if [ $status -ne 0 ]; then echo "cluster: start failed, logs in $dir/log" >&2; stop; fi' EXIT

# Waits up to $2 s for the command in $3... to succeed; names $1 when it does not.
wait_for() {
  local what=$1 secs=$2
  shift 2
  for _ in $(seq $((secs * 5))); do "$@" >/dev/null 2>&1 && return 0; sleep 0.2; done
  echo "cluster: $what did not come up in $secs s" >&2
  return 1
}
# Records a daemon's pid from its pid file (the daemons fork).
record() {
  local name=$1 pidfile=$2
  wait_for "$name's pid file" 20 test -s "$pidfile"
  echo "$name $(cat "$pidfile")" >> "$started"
}

# Free TCP ports for slurmctld, slurmd, slurmdbd and MariaDB.
read -r p_ctld p_d p_dbd p_db < <(python3 -c '
import socket
socks = [socket.socket() for _ in range(4)]
for s in socks: s.bind(("127.0.0.1", 0))
print(*[s.getsockname()[1] for s in socks])')
host=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)

# munge on its default socket: sacct and sacctmgr talk to that one. An already running munged is
# used as it is (and left running).
if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  echo "cluster: using the munged already running" >&2
else
  mkdir -p /run/munge /var/log/munge /var/lib/munge
  munged --force --key-file /etc/munge/munge.key --pid-file "$dir/run/munged.pid" \
    --log-file "$dir/log/munged.log" --seed-file "$dir/run/munged.seed"
  record munged "$dir/run/munged.pid"
  wait_for munge 10 bash -c 'munge -n | unmunge'
fi

# MariaDB for slurmdbd: a private data directory, socket and port.
mariadb-install-db --user=root --datadir="$dir/db" --auth-root-authentication-method=socket \
  --skip-test-db > "$dir/log/mariadb-install.log" 2>&1
mariadbd --user=root --datadir="$dir/db" --socket="$dir/run/mysql.sock" --port="$p_db" \
  --bind-address=127.0.0.1 --pid-file="$dir/run/mariadb.pid" --log-error="$dir/log/mariadb.log" \
  --skip-log-bin > /dev/null 2>&1 &
wait_for MariaDB 30 mariadb --socket="$dir/run/mysql.sock" -u root -e 'select 1'
record mariadbd "$dir/run/mariadb.pid"
dbpass=$(head -c 12 /dev/urandom | od -An -tx1 | tr -d ' \n')
mariadb --socket="$dir/run/mysql.sock" -u root -e "
  CREATE USER 'slurm'@'127.0.0.1' IDENTIFIED BY '$dbpass';
  GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';"

cluster=adfieldtest
umask 077
cat > "$dir/slurmdbd.conf" <<EOF
AuthType=auth/munge
DbdHost=localhost
DbdPort=$p_dbd
SlurmUser=root
PidFile=$dir/run/slurmdbd.pid
LogFile=$dir/log/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$p_db
StorageUser=slurm
StoragePass=$dbpass
StorageLoc=slurm_acct_db
EOF
umask 022
cat > "$dir/slurm.conf" <<EOF
ClusterName=$cluster
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$p_ctld
SlurmdPort=$p_d
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort=$p_dbd
JobAcctGatherType=jobacct_gather/none
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$dir/slurm.conf
echo "export SLURM_CONF=$SLURM_CONF" > "$dir/env"

slurmdbd
record slurmdbd "$dir/run/slurmdbd.pid"
wait_for slurmdbd 30 sacctmgr -n list cluster
sacctmgr -i add cluster "$cluster" > /dev/null
slurmctld
record slurmctld "$dir/run/slurmctld.pid"
slurmd
record slurmd "$dir/run/slurmd.pid"
wait_for "the node" 30 bash -c "sinfo -h -N -o '%T' | grep -qx idle"
trap - EXIT
echo "cluster: up ($host, $cpus CPUs; SLURM_CONF=$SLURM_CONF)" >&2
