#!/usr/bin/env bash
# Fingerprint of the training numerics: tiny Pendulum runs of DDPG (uniform, topk T=2, interval
# every 2), TD3 and SAC, and a HalfCheetah DDPG run past its random phase; prints the sha256 of
# every metric file but the wall-clock timings. Run it before and after a change that must not
# alter the numerics, on the same host kind, and diff the two outputs:
#   benchmarks/numerics_fingerprint.sh > /tmp/before.txt   # (on the old commit)
#   benchmarks/numerics_fingerprint.sh > /tmp/after.txt && diff /tmp/before.txt /tmp/after.txt
# About 1-2 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-.venv/bin/python}
out=$(mktemp -d)
tiny="env=pendulum collector.total_frames=600 collector.init_random_frames=200
collector.frames_per_batch=100 replay_buffer.size=1000 optim.batch_size=32 logger.eval_iter=200
logger.eval_episodes=1 logger.progress_bar=false logger.plot=false"
run() {  # name, overrides...
  local name=$1; shift
  OMP_NUM_THREADS=1 "$py" examples/ddpg_halfcheetah.py "$@" hydra.run.dir="$out/$name" \
    > "$out/$name.out" 2>&1 || { cat "$out/$name.out" >&2; exit 1; }
  (cd "$out/$name" && find . -name '*.csv' -not -path '*/time/*' | LC_ALL=C sort |
    xargs sha256sum | sed "s|  \./|  $name/|")
}
# shellcheck disable=SC2086
{
  run uniform $tiny
  run topk2 $tiny sampler=topk sampler.T=2
  run interval2 $tiny sampler=interval
  run td3 $tiny algo=td3
  run sac $tiny algo=sac
  run cheetah collector.total_frames=3000 collector.init_random_frames=1000 \
    logger.eval_iter=3000 logger.eval_episodes=1 logger.progress_bar=false logger.plot=false \
    replay_buffer.size=5000
}
rm -rf "$out"
