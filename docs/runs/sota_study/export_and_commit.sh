#!/usr/bin/env bash
# Every 2 minutes: export the sota study's finished jobs to docs/runs/sota_study/ and commit
# them (only that folder), so no finished job waits long for git.
#   <worktree>/docs/runs/sota_study/export_and_commit.sh <sweep dir> <repo>
# Run it from the pinned worktree (continue_study.sh does): the export is then the pinned
# code's (PYTHONPATH=<worktree>), so later changes on main cannot break it mid-study, and
# this script is never edited while bash reads it.
set -uo pipefail
sweep=$1
repo=$2
wt=$(cd "$(dirname "$0")/../../.." && pwd)
target=docs/runs/sota_study
cd "$repo" || exit 1
while true; do
  PYTHONPATH="$wt" "$repo/.venv/bin/python" -m torchrl_select.analysis.export "$sweep" "$target" >/dev/null
  new=$(git status --porcelain -- "$target" | grep -oE "$target/[0-9]+" | sort -u | sed "s#$target/##" | sort -n | tr '\n' ' ')
  if [ -n "$new" ]; then
    for try in 1 2 3 4 5; do  # another git command may hold the index lock for a moment
      git add -- "$target" && git commit -q -m "docs/runs/sota_study: job(s) ${new% } finished" -- "$target" && break
      sleep 5
    done
  fi
  sleep 120
done
