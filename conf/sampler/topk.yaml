# Report §2.2: draw batch_size·T transitions uniformly, keep the batch_size with the largest |reward|.
_target_: torchrl_select.TopKRewardSampler
T: 2                       # candidates drawn per kept transition (T · batch_size drawn uniformly)
reward_key: [next, reward] # the stored reward entry, ranked by its absolute value
check_finite: true         # raise on a NaN or infinite candidate reward
return_info: false         # add selection_threshold (the lowest kept |reward|) to each batch
