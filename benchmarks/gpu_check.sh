#!/usr/bin/env bash
# The GPU check, as one command on a CUDA host that reaches no package index (about 7 min):
# the CUDA tests (tests/slow/test_cuda.py), then training throughput on the GPU, ours against
# TorchRL's sota DDPG. Prepare here, on a machine with a package index:
#   benchmarks/gpu_wheels.sh                      # .whl/: the non-torch wheels (~27 MB)
#   mkdir -p .sota && for f in ddpg.py utils.py config.yaml; do   # optional: TorchRL's sota DDPG
#     git -C <a clone of pytorch/rl at v0.15.0> show HEAD:sota-implementations/ddpg/$f > .sota/$f; done
# then on the GPU host, from the repository root (the device tool: carry .whl and .sota):
#   OUT=/tmp/gpu benchmarks/gpu_check.sh          # logs and figures under $OUT
# It expects a CUDA build of torch (>= 2.11) already on the host, and says so if there is none.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-/tmp/gpu_check}
mkdir -p "$out"
export PYTHONUNBUFFERED=1 MUJOCO_GL=egl RL_WARNINGS=False
if ! python3 -c "import torch, sys; sys.exit(0 if torch.cuda.is_available() else 1)" 2>/dev/null; then
  echo "gpu_check: this host has no CUDA torch that sees a GPU (torch.cuda.is_available() is" \
    "False or torch is missing); the check needs a CUDA build of torch and an NVIDIA GPU." >&2
  exit 2
fi
if [ -d .whl ]; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
    --target /tmp/gpu_site .whl/*.whl || { echo "gpu_check: installing .whl/ failed" >&2; exit 2; }
  export PYTHONPATH="/tmp/gpu_site:$PWD"
else
  echo "gpu_check: no .whl/ (benchmarks/gpu_wheels.sh makes it); using what the host has" >&2
  export PYTHONPATH="$PWD"
fi
{ nvidia-smi -L; python3 -c "import torch, torchrl; print('torch', torch.__version__, '| torchrl',
  torchrl.__version__, '|', torch.cuda.get_device_name())"; } 2>&1 | tee "$out/gpu.txt"
echo "== CUDA tests"
timeout 240 python3 -m pytest -q -p no:cacheprovider -s tests/slow/test_cuda.py 2>&1 | tee "$out/tests.log"
echo "== training throughput (HalfCheetah-v5, batch 256, 5,000 random + 5,000 learning frames)"
sota=()
[ -f .sota/ddpg.py ] && sota=(--sota .sota/ddpg.py --sota-variants "as shipped" "as shipped + compile")
timeout 300 python3 benchmarks/bench_training.py --init-frames 5000 --learn-frames 5000 \
  --variants cuda cuda,compile cuda,topk2 threads=1 "${sota[@]}" 2>&1 | tee "$out/bench.log"
