# MuJoCo HalfCheetah: 17-d observation, 6-d action in [-1, 1].
name: HalfCheetah-v5             # Gymnasium environment id
library: gymnasium               # TorchRL's gym backend (set_gym_backend)
max_episode_steps: 1000          # env steps per episode, at most (StepCounter truncates there)
