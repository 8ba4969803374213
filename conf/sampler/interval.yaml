# Report §2.2, Fig. 4: selected (top-k) and uniform batches take turns.
_target_: torchrl_select.IntervalSampler
T: 2
reward_key: [next, reward]
selected_batches: 1
uniform_batches: 1
check_finite: true
return_info: false
