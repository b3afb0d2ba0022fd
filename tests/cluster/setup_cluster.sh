#!/bin/bash
# Start a real single-node SLURM cluster on this machine, for tests/test_cluster.py.
# Usage: tests/cluster/setup_cluster.sh [dbd|lite]          (needs root and apt-get)
#   dbd : munged + mariadb + slurmdbd + slurmctld + slurmd; sacct works (what snakemake's slurm
#         executor polls by default)
#   lite: no accounting (then run snakemake with --slurm-status-command squeue)
# State lives in $FVK_SLURM_DIR (default /tmp/fvk-slurm); tests/cluster/teardown.sh stops every daemon by
# its PID file.  Every wait is bounded; on a timeout the script exits non-zero and says what it waited for.
# Adapted from the project's shared recipe (shared/slurm/RECIPE.md); its pitfalls are noted inline.
set -euo pipefail
MODE=${1:-dbd}
D=${FVK_SLURM_DIR:-/tmp/fvk-slurm}
HOST=$(hostname -s)
CPUS=$(nproc)
MEM=$(( $(free -m | awk '/^Mem:/{print $2}') * 8 / 10 ))
T0=$(date +%s.%N)
t() { awk -v a="$(date +%s.%N)" -v b="$T0" -v m="$*" 'BEGIN{printf "[%6.1fs] %s\n", a-b, m}'; }
waitfor() { # waitfor <seconds> <cmd...>
  local n=$(( $1 * 5 )); shift
  for _ in $(seq 1 "$n"); do "$@" >/dev/null 2>&1 && return 0; sleep 0.2; done
  echo "setup_cluster: timed out waiting for: $*" >&2; return 1; }

[ "$(id -u)" = 0 ] || { echo "setup_cluster: needs root" >&2; exit 2; }
command -v apt-get >/dev/null || { echo "setup_cluster: needs apt-get" >&2; exit 2; }
case $MODE in dbd|lite) ;; *) echo "setup_cluster: mode must be dbd or lite, not '$MODE'" >&2; exit 2;; esac

PKGS="slurmctld slurmd slurm-client munge"
[ "$MODE" = dbd ] && PKGS="$PKGS slurmdbd mariadb-server"
missing=$(for p in $PKGS; do dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || echo "$p"; done)
if [ -n "$missing" ]; then
  export DEBIAN_FRONTEND=noninteractive
  timeout 300 apt-get update -qq
  # shellcheck disable=SC2086
  timeout 600 apt-get install -y -qq --no-install-recommends $missing >/dev/null
  t "apt install done ($(echo $missing))"
fi

"$(dirname "$0")/teardown.sh" >/dev/null        # whatever an earlier run left running
# a fresh cluster each time (job ids from 1, no stale jobs holding the node); the munge key is kept
rm -rf "$D"/{etc,spool,log,run,mysql}
mkdir -p "$D"/{etc,munge,spool/ctld,spool/d,log,run}
# munge: a key of our own, daemon run as user munge (it refuses root)
[ -f "$D/munge/munge.key" ] || mungekey --create --keyfile="$D/munge/munge.key"
chown -R munge:munge "$D/munge"; chmod 700 "$D/munge"; chmod 400 "$D/munge/munge.key"
install -d -o munge -g munge -m 755 /run/munge
runuser -u munge -- munged --key-file="$D/munge/munge.key" --log-file="$D/munge/munged.log" \
    --pid-file="$D/munge/munged.pid" --seed-file="$D/munge/munged.seed"
waitfor 10 sh -c 'munge -n | unmunge'
t "munged up (pid $(cat "$D/munge/munged.pid"))"

if [ "$MODE" = dbd ]; then
ACCT="AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=$HOST
AccountingStoragePort=6819
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=30"
else
ACCT="AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none"
fi
# MpiDefault=pmi2: the mpich wheel talks PMI2 to srun (with 'none', srun -n 2 starts two singletons).
# MinJobAge=300 keeps finished jobs visible to squeue for the executor's status checks.
cat > "$D/etc/slurm.conf" <<EOC
ClusterName=localcluster
SlurmctldHost=$HOST
SlurmUser=root
AuthType=auth/munge
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=$D/spool/ctld
SlurmdSpoolDir=$D/spool/d
SlurmctldPidFile=$D/run/slurmctld.pid
SlurmdPidFile=$D/run/slurmd.pid
SlurmctldLogFile=$D/log/slurmctld.log
SlurmdLogFile=$D/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
MpiDefault=pmi2
ReturnToService=2
MinJobAge=300
KillWait=10
DefMemPerCPU=1000
MailProg=/bin/true
$ACCT
NodeName=$HOST CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOC
# The config must be at the default path: snakemake's jobstep plugin strips SLURM_CONF (and every
# other SLURM_* variable) before running a rule, and the srun inside the job then finds no config.
mkdir -p /etc/slurm
if [ -e /etc/slurm/slurm.conf ] && [ "$(readlink -f /etc/slurm/slurm.conf)" != "$D/etc/slurm.conf" ]; then
  echo "setup_cluster: /etc/slurm/slurm.conf exists and is not ours; refusing to replace it" >&2; exit 2
fi
ln -sf "$D/etc/slurm.conf" /etc/slurm/slurm.conf

if [ "$MODE" = dbd ]; then
  # mariadb with its own datadir on 127.0.0.1:3306; runs as mysql, so its log lives in a folder it owns
  if [ ! -d "$D/mysql/data/mysql" ]; then
    install -d -o mysql -g mysql "$D/mysql"
    mariadb-install-db --no-defaults --user=mysql --datadir="$D/mysql/data" \
        --auth-root-authentication-method=socket >"$D/log/mariadb-install.log" 2>&1
  fi
  setsid mariadbd --no-defaults --user=mysql --datadir="$D/mysql/data" \
      --socket="$D/mysql/mysqld.sock" --pid-file="$D/mysql/mysqld.pid" \
      --bind-address=127.0.0.1 --port=3306 --log-error="$D/mysql/error.log" \
      --innodb-buffer-pool-size=1G --innodb-log-file-size=64M \
      --innodb-lock-wait-timeout=900 </dev/null >/dev/null 2>&1 &
  waitfor 30 mariadb-admin --socket="$D/mysql/mysqld.sock" ping
  mariadb --socket="$D/mysql/mysqld.sock" -u root -e "
    CREATE DATABASE IF NOT EXISTS slurm_acct_db;
    CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY 'slurmpass';
    CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY 'slurmpass';
    GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';
    GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';"
  t "mariadb up (pid $(cat "$D/mysql/mysqld.pid"))"
  # slurmdbd has no -f: it reads slurmdbd.conf next to slurm.conf (mode 600, owned by SlurmUser)
  cat > "$D/etc/slurmdbd.conf" <<EOC
AuthType=auth/munge
DbdHost=$HOST
DbdPort=6819
SlurmUser=root
LogFile=$D/log/slurmdbd.log
PidFile=$D/run/slurmdbd.pid
DebugLevel=info
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=3306
StorageUser=slurm
StoragePass=slurmpass
StorageLoc=slurm_acct_db
EOC
  chmod 600 "$D/etc/slurmdbd.conf"
  ln -sf "$D/etc/slurmdbd.conf" /etc/slurm/slurmdbd.conf
  slurmdbd
  waitfor 30 sacctmgr -n list cluster
  t "slurmdbd up (pid $(cat "$D/run/slurmdbd.pid"))"
  timeout 30 sacctmgr -i add cluster localcluster >/dev/null || true
  timeout 30 sacctmgr -i add account testacct Description=test Organization=test >/dev/null || true
  timeout 30 sacctmgr -i add user root Account=testacct DefaultAccount=testacct >/dev/null || true
  t "cluster, account testacct and user root registered"
fi

slurmctld
waitfor 30 scontrol ping
slurmd
waitfor 30 sh -c "sinfo -h -n $HOST -o %T | grep -qx idle"
t "slurmctld (pid $(cat "$D/run/slurmctld.pid")) + slurmd (pid $(cat "$D/run/slurmd.pid")) up, node $HOST idle"
