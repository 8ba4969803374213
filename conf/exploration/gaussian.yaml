# TorchRL's AdditiveGaussianModule: action + sigma_t · N(mean, std), projected into the box;
# sigma_t anneals linearly from sigma_init to sigma_end over annealing_num_steps frames.
# Effective noise std = std · sigma_t (0.1 here, constant).
_target_: torchrl.modules.AdditiveGaussianModule
_partial_: true
mean: 0.0                        # noise mean (action units)
std: 0.1                         # noise std before the sigma_t scale (action units)
sigma_init: 1.0                  # scale sigma_t at frame 0
sigma_end: 1.0                   # scale sigma_t after annealing_num_steps
annealing_num_steps: 1_000_000   # collected frames over which sigma_t goes from init to end
