# TorchRL sota SAC networks: [256, 256] MLP actor → (loc, scale) → TanhNormal in the action box,
# scale = biased_softplus(default_policy_scale) ≥ scale_lb; Q critic on concat(observation, action).
_target_: torchrl_select.training.parts.tanh_normal_mlp
_partial_: true
hidden_sizes: [256, 256]         # units per hidden layer, actor and critic alike
activation: relu                 # activation of the hidden layers
default_policy_scale: 1.0        # the std (pre-tanh) the actor outputs for a zero scale logit
scale_lb: 0.1                    # lower bound of that std
