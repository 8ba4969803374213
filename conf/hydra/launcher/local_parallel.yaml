# Local parallel sweeps through hydra-joblib-launcher:
#   python examples/ddpg_halfcheetah.py -m experiment=seed_study hydra/launcher=local_parallel
# Sized for a 2-core machine: 2 jobs at a time × 1 torch thread each (config key `threads`,
# 1 by default; joblib's loky workers also cap OpenMP/BLAS threads at cores // n_jobs).
# More cores: raise n_jobs, keeping n_jobs × threads ≤ cores (the collector is synchronous).
defaults:
  - joblib

n_jobs: 2
backend: loky
prefer: processes
