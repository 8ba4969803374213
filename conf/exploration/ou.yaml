# TorchRL's OrnsteinUhlenbeckProcessModule (DDPG paper: theta 0.15, sigma 0.2); its scale eps
# anneals linearly from eps_init to eps_end over annealing_num_steps collected frames.
_target_: torchrl.modules.OrnsteinUhlenbeckProcessModule
_partial_: true
theta: 0.15
sigma: 0.2
mu: 0.0
dt: 0.01
eps_init: 1.0
eps_end: 0.1
annealing_num_steps: 1_000_000
