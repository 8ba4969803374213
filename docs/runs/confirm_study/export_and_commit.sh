#!/usr/bin/env bash
# Every 2 minutes: export the confirmatory study's finished jobs to docs/runs/confirm_study/
# and commit them (only that folder), so no finished job waits long for git.
#   docs/runs/confirm_study/export_and_commit.sh <sweep dir> [<repo>]
set -uo pipefail
sweep=$1
repo=${2:-$(cd "$(dirname "$0")/../../.." && pwd)}
target=docs/runs/confirm_study
cd "$repo" || exit 1
while true; do
  .venv/bin/python -m torchrl_select.analysis.export "$sweep" "$target" >/dev/null
  new=$(git status --porcelain -- "$target" | grep -oE "$target/[0-9]+" | sort -u | sed "s#$target/##" | sort -n | tr '\n' ' ')
  if [ -n "$new" ]; then
    for try in 1 2 3 4 5; do  # another git command may hold the index lock for a moment
      git add -- "$target" && git commit -q -m "docs/runs/confirm_study: job(s) ${new% } finished" -- "$target" && break
      sleep 5
    done
  fi
  sleep 120
done
