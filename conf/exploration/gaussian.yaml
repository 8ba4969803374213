# TorchRL's AdditiveGaussianModule: action + sigma_t · N(mean, std), projected into the box;
# sigma_t anneals linearly from sigma_init to sigma_end over annealing_num_steps frames.
# Effective noise std = std · sigma_t (0.1 here, constant).
_target_: torchrl.modules.AdditiveGaussianModule
_partial_: true
mean: 0.0
std: 0.1
sigma_init: 1.0
sigma_end: 1.0
annealing_num_steps: 1_000_000
