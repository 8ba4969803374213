"""SAC on HalfCheetah-v5: TorchRL's SACLoss (tanh-Normal actor, twin critics, learned alpha).

The same entry point as examples/ddpg_halfcheetah.py with ``algo=sac`` preselected
(conf/algo/sac.yaml: TorchRL's sota SAC defaults); every other option and flag is the same:

    python examples/sac_halfcheetah.py                            # uniform replay
    python examples/sac_halfcheetah.py sampler=topk2              # top-k selection, T=2
    python examples/sac_halfcheetah.py -m seed=0,1,2 sampler=uniform,topk2
"""

import runpy
import sys
from pathlib import Path

PRESET = {"algo": "sac", "hydra.job.name": "sac_halfcheetah"}  # the command line wins

if __name__ == "__main__":
    for key, value in PRESET.items():
        if not any(arg.startswith(f"{key}=") for arg in sys.argv[1:]):
            sys.argv.append(f"{key}={value}")  # appended: flags such as -m keep their place
    runpy.run_path(str(Path(__file__).with_name("ddpg_halfcheetah.py")), run_name="__main__")
