"""TD3 on HalfCheetah-v5: TorchRL's TD3Loss (twin critics, target smoothing, delayed actor).

The training app with the primary config conf/td3.yaml (conf/config.yaml with ``algo=td3``:
TorchRL's sota TD3 defaults); every other option and flag is that of
examples/ddpg_halfcheetah.py. Installed: ``torchrl-select-train --config-name td3``.

    python examples/td3_halfcheetah.py                            # uniform replay
    python examples/td3_halfcheetah.py sampler=topk2              # top-k selection, T=2
    python examples/td3_halfcheetah.py -m seed=0,1,2 sampler=uniform,topk2
"""

from torchrl_select.training.app import entry_point

main = entry_point("td3")

if __name__ == "__main__":
    main()
