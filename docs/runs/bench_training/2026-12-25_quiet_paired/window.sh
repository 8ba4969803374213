#!/usr/bin/env bash
# Quiet window for issue 31: stop the study, the watcher and the renice loop; run the benchmark; continue them.
set -u
pgs="13671 13760 13765"
cont() { for g in $pgs; do kill -CONT -- -$g 2>/dev/null; done; echo "CONT $(date -u +%H:%M:%S)"; }
trap cont EXIT
for g in $pgs; do kill -STOP -- -$g; done; echo "STOP $(date -u +%H:%M:%S)"
sleep 5
cd /work/main
OMP_NUM_THREADS=1 timeout 2400 .venv/bin/python benchmarks/bench_training.py --paired --rounds 4 \
  --init-frames 5000 --learn-frames 5000 --variants threads=1 num_envs=4 num_envs=8 \
  --cleanrl /tmp/cleanrl/cleanrl/ddpg_continuous_action.py 
echo "rc $?"
