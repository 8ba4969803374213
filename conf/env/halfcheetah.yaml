name: HalfCheetah-v5
library: gymnasium
max_episode_steps: 1000
