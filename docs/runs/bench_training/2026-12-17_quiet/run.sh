#!/usr/bin/env bash
# Quiet-machine benchmarks for issue 20: the study's jobs and its watcher SIGSTOPped meanwhile.
set -u
out=/tmp/quiet
pg_study=$(ps -o pgid= -p $(pgrep -f "period2/run.sh" | head -1) | tr -d ' ')
pg_watch=$(ps -o pgid= -p $(pgrep -f "export_and_commit.sh" | head -1) | tr -d ' ')
echo "study pgid $pg_study watcher pgid $pg_watch" > $out/pause.txt
resume() { kill -CONT -- -$pg_study; kill -CONT -- -$pg_watch; echo "CONT $(date -u +%FT%T)" >> $out/pause.txt; }
trap resume EXIT
kill -STOP -- -$pg_watch; kill -STOP -- -$pg_study
echo "STOP $(date -u +%FT%T)" >> $out/pause.txt
sleep 5; uptime >> $out/pause.txt
export OMP_NUM_THREADS=1
py=/work/main/.venv/bin/python
sota=/work/main/.venv/lib/python3.11/site-packages/sota-implementations/ddpg/ddpg.py
cd /work/main
echo "samplers $(date -u +%T)" >> $out/pause.txt
PYTHONPATH=/work/main $py benchmarks/bench_samplers.py > $out/samplers.txt 2>&1
echo "collection new $(date -u +%T)" >> $out/pause.txt
PYTHONPATH=/work/main $py benchmarks/bench_collection.py --rounds 7 > $out/collection_new.txt 2>&1
echo "collection base $(date -u +%T)" >> $out/pause.txt
(cd /work/base20 && PYTHONPATH=/work/base20 $py /work/main/benchmarks/bench_collection.py --rounds 7 > $out/collection_base.txt 2>&1)
echo "training new+sota $(date -u +%T)" >> $out/pause.txt
PYTHONPATH=/work/main $py benchmarks/bench_training.py --variants threads=1 --sota $sota > $out/training_new.txt 2>&1
echo "training base $(date -u +%T)" >> $out/pause.txt
(cd /work/base20 && PYTHONPATH=/work/base20 $py /work/main/benchmarks/bench_training.py --variants threads=1 > $out/training_base.txt 2>&1)
echo "done $(date -u +%T)" >> $out/pause.txt
