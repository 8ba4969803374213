#!/usr/bin/env bash
# Continue the confirmatory study at the start of a working period, on the pinned code 006ed2b.
#   setsid nohup docs/runs/confirm_study/continue_study.sh [<worktree>] > /tmp/continue.log 2>&1 &
# (worktree default /work/confirm; the script runs as long as the study does)
# - No worktree (a new machine): makes it, and marks every job exported to docs/runs/confirm_study
#   as finished in the new sweep directory (its finished.json), so that resume=auto skips it:
#   a finished job is never rerun. Jobs cut off on the old machine then rerun from scratch: list
#   them in RUNS.md's "Reruns".
# - A cut-off job with a checkpoint (the same machine): resumed with 'resume=<run dir>' alone,
#   because 006ed2b's resume=auto refuses it (RUNS.md, working period 2).
# Then relaunches the sweep (resume=auto, both arms of a seed side by side) and the export watcher.
# Add the working period to RUNS.md (host: python -c "import platform; print(platform.platform())").
# DRY_RUN=1: print what it would run, run nothing (the worktree and finished.json marks are made).
set -euo pipefail
run() { if [ "${DRY_RUN:-0}" = 1 ]; then echo "would run: $*"; else "$@"; fi; }
repo=$(cd "$(dirname "$0")/../../.." && pwd)
wt=${1:-/work/confirm}
py="$repo/.venv/bin/python"
sweep=multirun/confirm_study/main
[ -d "$wt" ] || git -C "$repo" worktree add --detach "$wt" 006ed2b
cd "$wt"
[ "$(git rev-parse --short=7 HEAD)" = 006ed2b ] || { echo "$wt is not at 006ed2b" >&2; exit 1; }
mkdir -p "$sweep"
for done in "$repo"/docs/runs/confirm_study/[0-9]*/finished.json; do
  job=$(basename "$(dirname "$done")")
  if [ ! -f "$sweep/$job/finished.json" ]; then
    mkdir -p "$sweep/$job" && cp "$done" "$sweep/$job/finished.json"
  fi
done
export OMP_NUM_THREADS=1 PYTHONPATH="$wt"
resumed=()
for dir in "$sweep"/[0-9]*; do
  job=$(basename "$dir")
  if [ ! -f "$dir/finished.json" ] && compgen -G "$dir/checkpoints/checkpoint-*" >/dev/null; then
    echo "resuming job $job from its checkpoint"
    run "$py" examples/ddpg_halfcheetah.py "resume=$dir" logger.progress_bar=false checkpoint_every=50000 \
      "hydra.run.dir=multirun/confirm_study/resumed/job$job-$(date +%Y%m%d%H%M)" \
      > "multirun/confirm_study/resumed-job$job.log" 2>&1 &
    resumed+=($!)
  fi
done
cd "$repo"
pgrep -f export_and_commit.sh >/dev/null ||
  run setsid nohup docs/runs/confirm_study/export_and_commit.sh "$wt/$sweep" > /tmp/watcher.log 2>&1 &
cd "$wt"
for pid in "${resumed[@]}"; do wait "$pid"; done  # the sweep must not meet them unfinished
echo "relaunching the sweep; its log: $wt/multirun/sweep.log"
run "$py" examples/ddpg_halfcheetah.py -m experiment=confirm_study hydra/launcher=local_parallel \
  logger.progress_bar=false checkpoint_every=50000 resume=auto >> multirun/sweep.log 2>&1
