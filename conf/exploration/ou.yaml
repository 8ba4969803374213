# TorchRL's OrnsteinUhlenbeckProcessModule (DDPG paper: theta 0.15, sigma 0.2); its scale eps
# anneals linearly from eps_init to eps_end over annealing_num_steps collected frames.
_target_: torchrl.modules.OrnsteinUhlenbeckProcessModule
_partial_: true
theta: 0.15                      # mean-reversion rate of the process (per unit of dt)
sigma: 0.2                       # std of the process's driving noise (action units)
mu: 0.0                          # the mean the process reverts to (action units)
dt: 0.01                         # time step of the process per env step
eps_init: 1.0                    # noise scale at frame 0
eps_end: 0.1                     # noise scale after annealing_num_steps
annealing_num_steps: 1_000_000   # collected frames over which eps goes from init to end
