#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, the workflow's test config run on it
# through the Snakemake SLURM executor plugin, its tables compared with a local run's,
# and the cluster stopped again.
#
#   sudo workflow/profiles/slurm/local-cluster.sh [CONFIGFILE]
#
# Needs root and Debian/Ubuntu: installs slurm-wlm, slurmdbd, mariadb-server and munge
# if missing (apt-get), and the rvmodel test environment with the slurm extra
# (pip install -e ".[test,slurm]").  slurmdbd keeps its accounting in MariaDB, so that
# sacct (which the plugin polls) works.  CONFIGFILE defaults to .test/config/config.yaml.  Everything the cluster writes goes under $STATE
# (default /tmp/rvmodel-slurm); the configs go to /etc/slurm for the run and are taken
# away again when it stops (any configs found there are put back): a slurm.conf naming
# a stopped controller would make every later `scontrol`, and so the SLURM plugin's
# import in every snakemake start, wait 9 s for it.  Exit status 0 only if every table
# of the cluster run equals the local run's byte for byte.
set -euo pipefail

REPO=$(cd "$(dirname "$0")/../../.." && pwd)
STATE=${STATE:-/tmp/rvmodel-slurm}
PYTHON=${PYTHON:-python}
HOST=$(hostname -s)
CPUS=$(nproc)
MEMORY_MB=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 9 / 10 ))
DB_PASS=rvmodel-local
CLUSTER=rvlocal
ACCOUNT=rvmodel
log() { printf '[local-cluster %s] %s\n' "$(date +%T)" "$*"; }

[ "$(id -u)" = 0 ] || { echo "local-cluster.sh: run as root (it installs and starts daemons)" >&2; exit 2; }
missing=$(for p in slurm-wlm slurmdbd mariadb-server munge; do dpkg -s "$p" >/dev/null 2>&1 || echo "$p"; done)
if [ -n "$missing" ]; then
    log "installing $missing"
    apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q $missing
fi

rm -rf "$STATE" && mkdir -p "$STATE"/{spool,state,log,db,work-slurm,work-local}
chown -R slurm:slurm "$STATE"/{spool,state,log}

CONFIGS="/etc/slurm/slurm.conf /etc/slurm/slurmdbd.conf"
for conf in $CONFIGS; do [ -f "$conf" ] && mv "$conf" "$conf.before-local-cluster"; done
stop() {
    log "stopping the cluster"
    scontrol shutdown >/dev/null 2>&1 || true
    sleep 2
    for daemon in slurmd slurmctld slurmdbd; do
        [ -f "$STATE/log/$daemon.pid" ] && kill "$(cat "$STATE/log/$daemon.pid")" 2>/dev/null || true
    done
    mysqladmin --socket="$STATE/db/mysqld.sock" shutdown 2>/dev/null || true
    [ -f "$STATE/munged.pid" ] && kill "$(cat "$STATE/munged.pid")" 2>/dev/null || true
    for conf in $CONFIGS; do
        rm -f "$conf"
        [ -f "$conf.before-local-cluster" ] && mv "$conf.before-local-cluster" "$conf"
    done
    return 0
}
trap stop EXIT

# -- munge: the cluster's authentication ------------------------------------------------
[ -s /etc/munge/munge.key ] || { mungekey --create --keyfile=/etc/munge/munge.key; chown munge:munge /etc/munge/munge.key; }
mkdir -p /run/munge && chown munge:munge /run/munge
if ! munge -n >/dev/null 2>&1; then  # else a munged is running already: use it, leave it running
    runuser -u munge -- /usr/sbin/munged --force
    sleep 1; cp /run/munge/munged.pid "$STATE/munged.pid"
fi
munge -n | unmunge >/dev/null && log "munge works"

# -- MariaDB for slurmdbd -----------------------------------------------------------------
mariadb-install-db --user=mysql --datadir="$STATE/db/data" >/dev/null
chown -R mysql:mysql "$STATE/db"
/usr/sbin/mariadbd --user=mysql --datadir="$STATE/db/data" --socket="$STATE/db/mysqld.sock" \
    --pid-file="$STATE/db/mysqld.pid" --port=3306 --bind-address=127.0.0.1 --skip-name-resolve \
    > "$STATE/log/mariadb.log" 2>&1 &
for _ in $(seq 60); do mysqladmin --socket="$STATE/db/mysqld.sock" ping >/dev/null 2>&1 && break; sleep 1; done
mysql --socket="$STATE/db/mysqld.sock" -e "CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY '$DB_PASS';
    CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY '$DB_PASS';
    GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost'; GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';
    FLUSH PRIVILEGES;"
log "MariaDB up"

# -- slurmdbd, slurmctld, slurmd ------------------------------------------------------------
mkdir -p /etc/slurm
cat > /etc/slurm/slurmdbd.conf <<EOF
AuthType=auth/munge
DbdHost=localhost
SlurmUser=slurm
LogFile=$STATE/log/slurmdbd.log
PidFile=$STATE/log/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=3306
StorageUser=slurm
StoragePass=$DB_PASS
StorageLoc=slurm_acct_db
EOF
chown slurm:slurm /etc/slurm/slurmdbd.conf && chmod 600 /etc/slurm/slurmdbd.conf
cat > /etc/slurm/slurm.conf <<EOF
ClusterName=$CLUSTER
SlurmctldHost=$HOST
SlurmUser=slurm
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
ReturnToService=2
SlurmctldPidFile=$STATE/log/slurmctld.pid
SlurmdPidFile=$STATE/log/slurmd.pid
SlurmdSpoolDir=$STATE/spool
StateSaveLocation=$STATE/state
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStorageEnforce=associations
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=5
JobCompType=jobcomp/none
MinJobAge=600
NodeName=$HOST CPUs=$CPUS RealMemory=$MEMORY_MB State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
/usr/sbin/slurmdbd
for _ in $(seq 60); do sacctmgr -n list cluster >/dev/null 2>&1 && break; sleep 1; done
sacctmgr -i add cluster "$CLUSTER" >/dev/null || true
sacctmgr -i add account "$ACCOUNT" Cluster="$CLUSTER" >/dev/null || true
sacctmgr -i add user root Account="$ACCOUNT" Cluster="$CLUSTER" >/dev/null || true
/usr/sbin/slurmctld
/usr/sbin/slurmd
for _ in $(seq 60); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 1; done
sinfo && log "cluster up: $CPUS CPUs, $MEMORY_MB MB"

# -- the test config, on the cluster and locally ------------------------------------------
CONFIG=${1:-$REPO/.test/config/config.yaml}
[ -f "$CONFIG" ] || { echo "local-cluster.sh: no config $CONFIG" >&2; exit 2; }
cd "$REPO"
run() { "$PYTHON" -m snakemake --snakefile "$REPO/Snakefile" "$@" --configfile "$CONFIG"; }
LOCAL=${LOCAL:-$STATE/work-local}   # LOCAL=<dir of a finished local run> reuses it
if [ ! -d "$LOCAL/results" ]; then
    log "local run"
    start=$(date +%s)
    run --directory "$LOCAL" --cores 2 > "$STATE/log/local.log" 2>&1
    log "local run: $(( $(date +%s) - start )) s"
fi
# The profile as it is, but sized for this node: its threads (8) and its groups (whose
# parallel members' CPUs add up beyond $CPUS) are a real cluster's, and a job asking for
# more CPUs than the node has would pend forever (Reason=PartitionConfig).
mkdir -p "$STATE/profile"
awk '/^[a-z-]+:/ {skip = ($1 == "groups:" || $1 == "group-components:")} !skip' \
    "$REPO/workflow/profiles/slurm/config.yaml" \
    | sed -E "s/(cpus_per_task|simulate_chunk|local): 8$/\1: $CPUS/" > "$STATE/profile/config.yaml"
log "SLURM run (workflow/profiles/slurm without its groups, $CPUS CPUs a job at most)"
start=$(date +%s)
SNAKEMAKE_PROFILE= run --directory "$STATE/work-slurm" --profile "$STATE/profile" \
    --default-resources slurm_account=$ACCOUNT slurm_partition=debug runtime=10 mem_mb=1000 cpus_per_task=1 \
    --latency-wait 5 > "$STATE/log/slurm-run.log" 2>&1 || { tail -40 "$STATE/log/slurm-run.log"; exit 1; }
log "SLURM run: $(( $(date +%s) - start )) s"
sacct -X -n -P -o JobID,JobName%40,State,Elapsed,MaxRSS,AllocCPUS -S now-1hour > "$STATE/sacct.txt"
sacct -n -P -o JobID,JobName,State,Elapsed,MaxRSS,TotalCPU -S now-1hour > "$STATE/sacct-steps.txt"
log "sacct: $(grep -c . "$STATE/sacct.txt") jobs, $(grep -c COMPLETED "$STATE/sacct.txt") COMPLETED"

# -- byte-identical tables ----------------------------------------------------------------
status=0
count=0
while IFS= read -r -d '' file; do
    relative=${file#"$LOCAL/"}
    count=$((count + 1))
    cmp -s "$file" "$STATE/work-slurm/$relative" || { echo "differs: $relative"; status=1; }
done < <(find "$LOCAL/results" \( -name '*.parquet' -o -name report.md -o -name scenario.yaml \) -print0)
[ "$count" -gt 0 ] || status=1
if [ $status = 0 ]; then log "RESULT: $count tables identical to the local run's"; else log "RESULT: tables differ"; fi
exit $status
