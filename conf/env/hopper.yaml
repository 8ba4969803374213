# MuJoCo Hopper: 11-d observation, 3-d action in [-1, 1]. An episode terminates when the
# hopper falls (("next", "terminated"): the TD target stops bootstrapping there) and is
# truncated at max_episode_steps (("next", "truncated"): the target still bootstraps).
name: Hopper-v5                  # Gymnasium environment id
library: gymnasium               # TorchRL's gym backend (set_gym_backend)
max_episode_steps: 1000          # env steps per episode, at most (StepCounter truncates there)
