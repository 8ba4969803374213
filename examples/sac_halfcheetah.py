"""SAC on HalfCheetah-v5: TorchRL's SACLoss (tanh-Normal actor, twin critics, learned alpha).

The training app with the primary config conf/sac.yaml (conf/config.yaml with ``algo=sac``:
TorchRL's sota SAC defaults); every other option and flag is that of
examples/ddpg_halfcheetah.py. Installed: ``torchrl-select-train --config-name sac``.

    python examples/sac_halfcheetah.py                            # uniform replay
    python examples/sac_halfcheetah.py sampler=topk2              # top-k selection, T=2
    python examples/sac_halfcheetah.py -m seed=0,1,2 sampler=uniform,topk2
"""

from torchrl_select.training.app import entry_point

main = entry_point("sac")

if __name__ == "__main__":
    main()
