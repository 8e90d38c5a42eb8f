# A one-machine Slurm cluster in a private folder (platform.md, "Slurm on one machine"):
# munge, slurmctld and slurmd from Debian's packages, config, key, sockets, state, spool and logs
# all below one folder, non-default ports. Source this file, then
#   afb_slurm_start DIR      starts the daemons, exports SLURM_CONF, waits for the node to be idle
#   afb_slurm_stop           cancels the jobs, stops the daemons by the PIDs in DIR/run, then any
#                            process left that carries this cluster's marker in its environment
# shellcheck shell=bash

AFB_SLURM_DIR=""

# A TCP port nothing listens on, from a start value upwards.
afb_free_port() {
  local port="$1"
  while ss -ltnH "sport = :$port" 2>/dev/null | grep -q .; do port=$((port + 1)); done
  echo "$port"
}

# Polls until a file exists (up to $2 tenths of a second).
afb_wait_for_file() {
  local i
  for ((i = 0; i < $2; i++)); do
    [ -s "$1" ] && return 0
    sleep 0.1
  done
  return 1
}

afb_slurm_start() {
  local d="$1"
  AFB_SLURM_DIR="$d"
  mkdir -p "$d"
  chmod 755 "$(dirname "$d")" "$d"  # munge: every folder above the socket world-executable
  mkdir -p "$d"/{munge,run,log,state,spool}
  mkdir -m 700 "$d/key"
  local host
  host="$(hostname -s)"
  local ctld_port slurmd_port
  ctld_port="$(afb_free_port "${AFB_SLURM_PORT:-6917}")"
  slurmd_port="$(afb_free_port $((ctld_port + 1)))"
  # The marker afb_slurm_stop finds leftover job processes by (daemons and jobs inherit it).
  export AFB_SLURM_MARK="$d"

  # munge
  mungekey -c -b 1024 -k "$d/key/munge.key" >/dev/null
  munged --key-file="$d/key/munge.key" --socket="$d/munge/munge.socket.2" \
    --pid-file="$d/run/munged.pid" --log-file="$d/log/munged.log" \
    --seed-file="$d/run/munged.seed" --force
  afb_wait_for_file "$d/run/munged.pid" 50 || { afb_log "munged did not start"; return 1; }

  # slurm.conf: RealMemory 90% of what slurmd -C reports (more drains the node)
  local mem cpus
  mem="$(slurmd -C | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p')"
  mem=$((mem * 9 / 10))
  cpus="$(nproc)"
  cat >"$d/slurm.conf" <<EOF
ClusterName=afbci
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$d/munge/munge.socket.2
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
MinJobAge=600
KillWait=5
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/run/slurmctld.pid
SlurmdPidFile=$d/run/slurmd.pid
SlurmctldLogFile=$d/log/slurmctld.log
SlurmdLogFile=$d/log/slurmd.log
SchedulerParameters=sched_min_interval=0,batch_sched_delay=0,default_queue_depth=1000
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem
PartitionName=ci Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF="$d/slurm.conf"

  # the daemons (both daemonize; their PID files appear a moment later)
  slurmctld -f "$SLURM_CONF"
  afb_wait_for_file "$d/run/slurmctld.pid" 100 || { afb_log "slurmctld did not start"; return 1; }
  slurmd -f "$SLURM_CONF" -N "$host"
  afb_wait_for_file "$d/run/slurmd.pid" 100 || { afb_log "slurmd did not start"; return 1; }
  local i state=""
  for ((i = 0; i < 300; i++)); do
    state="$(sinfo -h -N -o %T 2>/dev/null | head -1)"
    [ "$state" = idle ] && break
    sleep 0.1
  done
  [ "$state" = idle ] || { afb_log "the node is '$state', not idle"; return 1; }
  afb_log "slurm up in $d (ports $ctld_port/$slurmd_port, node $host: $cpus CPUs, ${mem} MB)"
}

# Processes whose environment carries this cluster's marker (not this shell).
afb_slurm_marked_pids() {
  local env pid
  for env in /proc/[0-9]*/environ; do
    pid="${env#/proc/}"
    pid="${pid%/environ}"
    [ "$pid" = "$$" ] || [ "$pid" = "$BASHPID" ] && continue
    { tr '\0' '\n' <"$env"; } 2>/dev/null | grep -qxF "AFB_SLURM_MARK=$AFB_SLURM_DIR" && echo "$pid"
  done
}

afb_slurm_stop() {
  local d="$AFB_SLURM_DIR"
  [ -n "$d" ] && [ -d "$d" ] || return 0
  local ids
  ids="$(squeue -h -o %A 2>/dev/null | sort -u | tr '\n' ' ')"
  # shellcheck disable=SC2086
  [ -n "${ids// /}" ] && scancel $ids 2>/dev/null
  local name pid i
  for name in slurmd slurmctld munged; do
    [ -s "$d/run/$name.pid" ] || continue
    pid="$(cat "$d/run/$name.pid")"
    kill "$pid" 2>/dev/null || continue
    for ((i = 0; i < 50; i++)); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null
  done
  # job processes left behind (slurmstepd, afbench children)
  for pid in $(afb_slurm_marked_pids); do kill -9 "$pid" 2>/dev/null; done
  AFB_SLURM_DIR=""
}
