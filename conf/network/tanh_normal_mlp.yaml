# TorchRL sota SAC networks: [256, 256] MLP actor → (loc, scale) → TanhNormal in the action box,
# scale = biased_softplus(default_policy_scale) ≥ scale_lb; Q critic on concat(observation, action).
_target_: torchrl_select.training.networks.tanh_normal_mlp
_partial_: true
hidden_sizes: [256, 256]
activation: relu
default_policy_scale: 1.0
scale_lb: 0.1
