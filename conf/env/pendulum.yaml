# Fast tests only: 200-step episodes, 3-d observation, 1-d action in [-2, 2].
name: Pendulum-v1
library: gymnasium
max_episode_steps: 200
