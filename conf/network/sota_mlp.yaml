# TorchRL sota DDPG networks: [256, 256] MLPs, the critic on concat(observation, action).
_target_: torchrl_select.training.parts.sota_mlp
_partial_: true
hidden_sizes: [256, 256]         # units per hidden layer, actor and critic alike
activation: relu                 # activation of the hidden layers
