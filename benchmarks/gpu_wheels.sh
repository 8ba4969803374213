#!/usr/bin/env bash
# Fetches, into .whl/ (git-ignored), the wheels that benchmarks/gpu_check.sh installs on a GPU host
# that reaches no package index: the project's non-torch dependencies for CPython 3.12 on
# x86-64 Linux. The host brings its own CUDA torch (torchrl 0.15 needs torch >= 2.11), numpy,
# scipy, matplotlib, pyyaml, tqdm, imageio and pytest. Versions: constraints.txt's pins.
#   benchmarks/gpu_wheels.sh && du -sh .whl     # about 30 MB
set -euo pipefail
cd "$(dirname "$0")/.."
dest=.whl
mkdir -p "$dest"
platforms=()
for p in manylinux_2_39_x86_64 manylinux_2_35_x86_64 manylinux_2_34_x86_64 manylinux_2_31_x86_64 \
  manylinux_2_28_x86_64 manylinux_2_27_x86_64 manylinux_2_24_x86_64 manylinux_2_17_x86_64 \
  manylinux2014_x86_64 manylinux1_x86_64; do platforms+=(--platform "$p"); done
pin() { grep -E "^$1==" constraints.txt | head -1; }
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  "${platforms[@]}" -d "$dest" \
  "$(pin torchrl)" "$(pin tensordict)" "$(pin gymnasium)" "$(pin mujoco)" "$(pin hydra-core)" \
  mujoco-core==4.0.1 mujoco-studio==4.0.1 glfw pyopengl pyvers hoptorch farama-notifications \
  "omegaconf>=2.2,<2.4" cloudpickle
# antlr4-python3-runtime 4.9.3 (hydra's parser) is published as a source archive only: build
# its pure-Python wheel here.
python3 -m pip wheel -q --no-deps -w "$dest" antlr4-python3-runtime==4.9.3
du -sh "$dest"
