# The figures of PREREGISTRATION.md, for the results command. The pre-registration's text wins.
higher: topk2
lower: uniform
algorithms: [td3, sac]
environments: [HalfCheetah-v5, Hopper-v5, Walker2d-v5]
seeds: {start: 200, stop: 206}   # 200-205, in the order the jobs run
futility_seeds: 3                # the look once seeds 200-202 finished in every cell and arm
futility_p: 0.7                  # stop for futility if the two-sided p exceeds this
alpha: 0.05                      # two-sided
assumed_poi: 0.70
area_frames: [25000, 100000]
budget: 100000
