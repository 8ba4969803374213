# TorchRL sota DDPG networks: [256, 256] MLPs, the critic on concat(observation, action).
_target_: torchrl_select.training.networks.sota_mlp
_partial_: true
hidden_sizes: [256, 256]
activation: relu
