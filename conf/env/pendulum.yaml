# Fast tests only: 200-step episodes, 3-d observation, 1-d action in [-2, 2].
name: Pendulum-v1                # Gymnasium environment id
library: gymnasium               # TorchRL's gym backend (set_gym_backend)
max_episode_steps: 200           # env steps per episode, at most (StepCounter truncates there)
