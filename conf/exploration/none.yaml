# No exploration module: for stochastic actors (SAC) that explore by sampling their own
# distribution. An identity module with the same step() as the noise modules.
_target_: torchrl_select.training.parts.no_exploration
_partial_: true
