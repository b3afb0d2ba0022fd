#!/bin/bash
# Stop every daemon tests/cluster/setup_cluster.sh started, by its PID file, in reverse order
# (bounded: SIGTERM, up to 10 s, then SIGKILL), and remove the /etc/slurm links that point at our state.
D=${FVK_SLURM_DIR:-/tmp/fvk-slurm}
# first cancel every job still queued or running, so that no job step outlives its slurmd
if [ -f "$D/run/slurmctld.pid" ] && kill -0 "$(cat "$D/run/slurmctld.pid")" 2>/dev/null; then
  jobs=$(timeout 10 squeue -h -o %i 2>/dev/null)
  if [ -n "$jobs" ]; then
    # shellcheck disable=SC2086
    timeout 10 scancel --full $jobs
    for _ in $(seq 1 100); do [ -z "$(timeout 5 squeue -h -o %i 2>/dev/null)" ] && break; sleep 0.2; done
    echo "cancelled jobs: $(echo $jobs)"
  fi
fi
for pf in "$D/run/slurmd.pid" "$D/run/slurmctld.pid" "$D/run/slurmdbd.pid" "$D/mysql/mysqld.pid" \
          "$D/munge/munged.pid"; do
  [ -f "$pf" ] || continue
  pid=$(cat "$pf")
  if kill -0 "$pid" 2>/dev/null; then
    kill "$pid"
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    kill -0 "$pid" 2>/dev/null && { echo "pid $pid still alive, SIGKILL"; kill -9 "$pid"; }
    echo "stopped $(basename "$pf" .pid) (pid $pid)"
  fi
  rm -f "$pf"
done
# a job step whose slurmstepd went first is left an orphan (ppid 1); Snakemake's job step waiting on its files
# ignores SIGTERM (seen after a full CI run: one stayed asleep for 34 min): kill those of this cluster's jobs
orphans=$(pgrep -P 1 -f -- "--executor slurm-jobstep" || true)
if [ -n "$orphans" ]; then
  # shellcheck disable=SC2086
  kill -9 $orphans 2>/dev/null
  echo "killed orphaned job steps: $(echo $orphans)"
fi
for f in /etc/slurm/slurm.conf /etc/slurm/slurmdbd.conf; do
  [ -L "$f" ] && [[ "$(readlink "$f")" == "$D"/* ]] && rm -f "$f"
done
exit 0
