# Report §2.2: draw batch_size·T transitions uniformly, keep the batch_size with the largest |reward|.
_target_: torchrl_select.TopKRewardSampler
T: 2
reward_key: [next, reward]
check_finite: true
return_info: false
