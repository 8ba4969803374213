"""Published TD3 curves at the sota study's frame counts, for its baseline table.

    git clone https://github.com/sfujim/TD3 /tmp/TD3   # the paper's released learning curves
    cd docs/runs/sota_study && python published_baselines.py /tmp/TD3 > published_baselines.csv

Fujimoto et al. (2018) released one array per seed (10 seeds, v1 environments): 201
evaluations, every 5,000 steps from step 0, each the mean return of 10 noise-free episodes.
This prints, per environment and frame count, the mean and the standard deviation over the
seeds (ddof=1), and the mean area over frames 25,000-100,000 as the study defines it. The
paper's runs started learning after 10,000 random steps on HalfCheetah and 1,000 on Hopper and
Walker2d (ours: 25,000), so their early curve is expected to lead ours.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ENVS = {"HalfCheetah-v5": "HalfCheetah", "Hopper-v5": "Hopper", "Walker2d-v5": "Walker"}
EVERY = 5_000


def main(clone: str) -> None:
    print("env,source,frames,mean,std,seeds")
    for ours, folder in ENVS.items():
        files = sorted((Path(clone) / "learning_curves" / folder).glob("TD3_*.npy"))
        curves = np.stack([np.load(f) for f in files])
        for frames in (50_000, 100_000):
            values = curves[:, frames // EVERY]
            print(f"{ours},TD3 paper (v1),{frames},{values.mean():.1f},{values.std(ddof=1):.1f},"
                  f"{len(files)}")  # fmt: skip
        grid = np.arange(25_000, 100_001, EVERY)
        area = np.trapezoid(curves[:, grid // EVERY], grid, axis=1) / (grid[-1] - grid[0])
        print(f"{ours},TD3 paper (v1),area 25000-100000,{area.mean():.1f},"
              f"{area.std(ddof=1):.1f},{len(files)}")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1])
