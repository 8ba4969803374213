# The figures of PREREGISTRATION.md, for the results command (torchrl_select/analysis/confirm.py).
# The pre-registration's text wins; tests/test_confirm.py checks the two agree.
higher: topk2
lower: uniform
seeds: {start: 100, stop: 134}   # 100-133, in the order the jobs run
interim_seeds: 17
interim_p: 0.0056
final_alpha: 0.045
assumed_poi: 0.68
area_frames: [10000, 200000]
threshold: 4800
