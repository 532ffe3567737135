#!/usr/bin/env bash
# A real single-node SLURM cluster on this machine, to test profiles/slurm against (not a mock).
# Installs Debian's slurm-wlm, munge, slurmdbd and mariadb-server, and starts munged, MariaDB,
# slurmdbd, slurmctld and slurmd. Needs root. Idempotent: a second call only checks the cluster.
# Accounting through slurmdbd is required: the executor plugin asks sacct for every job's state,
# and without accounting it waits forever.
#
#   bash profiles/slurm/local-cluster.sh      # then: sinfo; WSRL_SLURM_PARTITION=main ...
set -euo pipefail

host=$(hostname -s)
cpus=$(nproc)
memory=$(( $(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) - 2048 ))

if ! command -v slurmctld > /dev/null || ! command -v mariadbd > /dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge slurmdbd mariadb-server > /dev/null
fi

# munge: the key every SLURM daemon authenticates with.
if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
mkdir -p /run/munge && chown munge:munge /run/munge
pgrep -x munged > /dev/null || munged --force

# MariaDB: the accounting database.
# Wait until the server answers, not until its socket exists: a server started by the package's
# post-install script may leave a socket behind that nobody listens on (connection refused).
mkdir -p /run/mysqld && chown mysql:mysql /run/mysqld
database_up() { mariadb-admin --socket=/run/mysqld/mysqld.sock ping > /dev/null 2>&1; }
for _ in $(seq 90); do
    database_up && break
    if ! pgrep -x mariadbd > /dev/null && ! pgrep -x mysqld > /dev/null; then
        rm -f /run/mysqld/mysqld.sock
        (mariadbd --user=mysql --datadir=/var/lib/mysql --socket=/run/mysqld/mysqld.sock >> /var/log/mariadbd.log 2>&1 &)
    fi
    sleep 1
done
database_up || { echo "MariaDB did not come up: see /var/log/mariadbd.log" >&2; tail -20 /var/log/mariadbd.log >&2; exit 1; }
mariadb --socket=/run/mysqld/mysqld.sock -e "CREATE DATABASE IF NOT EXISTS slurm_acct_db;
    CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY 'slurm';
    GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost'; FLUSH PRIVILEGES;"

mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/slurm
cat > /etc/slurm/slurmdbd.conf <<CONF
AuthType=auth/munge
DbdHost=localhost
SlurmUser=root
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageUser=slurm
StoragePass=slurm
StorageLoc=slurm_acct_db
LogFile=/var/log/slurm/slurmdbd.log
PidFile=/run/slurm/slurmdbd.pid
CONF
chmod 600 /etc/slurm/slurmdbd.conf
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=local
SlurmctldHost=${host}
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=5
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ReturnToService=2
MinJobAge=300
KillWait=30
NodeName=${host} CPUs=${cpus} RealMemory=${memory} State=UNKNOWN
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

pgrep -x slurmdbd > /dev/null || slurmdbd
for _ in $(seq 60); do sacctmgr -n list cluster > /dev/null 2>&1 && break; sleep 1; done
sacctmgr -n list cluster format=cluster | grep -qw local || sacctmgr -i add cluster local > /dev/null
pgrep -x slurmctld > /dev/null || slurmctld
pgrep -x slurmd > /dev/null || slurmd
for _ in $(seq 60); do
    state=$(sinfo -h -n "${host}" -o %t 2>/dev/null || true)
    case "${state}" in idle*|mix*|alloc*) break ;; down*|drain*) scontrol update nodename="${host}" state=resume ;; esac
    sleep 1
done
sinfo -h -n "${host}" -o "%P %t %c CPUs %m MB" | grep -Eq "idle|mix|alloc" || {
    echo "local SLURM did not come up: see /var/log/slurm/" >&2; exit 1; }
echo "local SLURM up: partition main, node ${host} (${cpus} CPUs, ${memory} MB), accounting through slurmdbd"
