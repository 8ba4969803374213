#!/usr/bin/env bash
# Quiet window (issues 31 and the submission's CI): stop the study, the watcher and the renice loop;
# run the sampler benchmark (a full and a partly filled storage) and .ci/run from a clean clone; continue them.
set -u
pgs="2216 2320 2400"
cont() { for g in $pgs; do kill -CONT -- -$g 2>/dev/null; done; echo "CONT $(date -u +%H:%M:%S)"; }
trap cont EXIT
for g in $pgs; do kill -STOP -- -$g; done; echo "STOP $(date -u +%H:%M:%S)"
sleep 5
cd /work/main
for filled in 1000000 200000; do
  echo "== bench_samplers --filled $filled $(date -u +%H:%M:%S)"
  OMP_NUM_THREADS=1 timeout 900 .venv/bin/python benchmarks/bench_samplers.py --storages tensor memmap \
    --batch-sizes 256 --anatomy --filled $filled 2>&1 | grep -v "\[torchrl\]\[INFO\]"
done
echo "== .ci/run from a clean clone of $(git rev-parse --short HEAD) $(date -u +%H:%M:%S)"
rm -rf /tmp/ci_clone && git clone -q /work/main /tmp/ci_clone && cd /tmp/ci_clone
start=$(date +%s); timeout 1800 .ci/run > /tmp/qw/ci.log 2>&1; rc=$?
echo "ci rc $rc, $(( $(date +%s) - start )) s"; tail -3 /tmp/qw/ci.log
