# MuJoCo Walker2d: 17-d observation, 6-d action in [-1, 1]. An episode terminates when the
# walker falls (("next", "terminated"): the TD target stops bootstrapping there) and is
# truncated at max_episode_steps (("next", "truncated"): the target still bootstraps).
name: Walker2d-v5                # Gymnasium environment id
library: gymnasium               # TorchRL's gym backend (set_gym_backend)
max_episode_steps: 1000          # env steps per episode, at most (StepCounter truncates there)
