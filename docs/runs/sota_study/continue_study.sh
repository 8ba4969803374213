#!/usr/bin/env bash
# Start or continue the sota study at the start of a working period, on the pinned code 7c6e62e.
#   setsid nohup docs/runs/sota_study/continue_study.sh [<worktree>] > /tmp/sota_continue.log 2>&1 &
# (worktree default /work/sota; the script runs as long as the study does)
# - No worktree (a new machine): makes it, and marks every job exported to docs/runs/sota_study
#   as finished in the new sweep directory (its finished.json), so that resume=auto skips it:
#   a finished job is never rerun. Jobs cut off on the old machine then rerun from scratch: list
#   them in RUNS.md's "Reruns".
# - The same machine: the sweep's resume=auto resumes each cut-off job from its checkpoint.
# Then launches the export watcher (from the worktree, so its export code is the pinned one)
# and the sweep (two jobs at a time, both arms of a cell side by side).
# Add the working period to RUNS.md (host: python -c "import platform; print(platform.platform())").
# DRY_RUN=1: print what it would run, run nothing (the worktree and finished.json marks are made).
set -euo pipefail
pin=7c6e62e
run() { if [ "${DRY_RUN:-0}" = 1 ]; then echo "would run: $*"; else "$@"; fi; }
repo=$(cd "$(dirname "$0")/../../.." && pwd)
wt=${1:-/work/sota}
py="$repo/.venv/bin/python"
sweep=multirun/sota_study/main
[ -d "$wt" ] || git -C "$repo" worktree add --detach "$wt" "$pin"
cd "$wt"
[ "$(git rev-parse --short=7 HEAD)" = "$pin" ] || { echo "$wt is not at $pin" >&2; exit 1; }
mkdir -p "$sweep"
for done in "$repo"/docs/runs/sota_study/[0-9]*/finished.json; do
  [ -e "$done" ] || continue
  job=$(basename "$(dirname "$done")")
  if [ ! -f "$sweep/$job/finished.json" ]; then
    mkdir -p "$sweep/$job" && cp "$done" "$sweep/$job/finished.json"
  fi
done
pgrep -f "sota_study/export_and_commit.sh" >/dev/null ||
  run setsid nohup "$wt/docs/runs/sota_study/export_and_commit.sh" "$wt/$sweep" "$repo" \
    > /tmp/sota_watcher.log 2>&1 &
export OMP_NUM_THREADS=1 PYTHONPATH="$wt"
echo "launching the sweep; its log: $wt/multirun/sota_sweep.log"
run "$py" examples/ddpg_halfcheetah.py -m experiment=sota_study hydra/launcher=local_parallel \
  logger.progress_bar=false resume=auto >> multirun/sota_sweep.log 2>&1
