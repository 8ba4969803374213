# Report §2.2, Fig. 4: selected (top-k) and uniform batches take turns.
_target_: torchrl_select.IntervalSampler
T: 2                       # candidates drawn per kept transition in a selected batch
reward_key: [next, reward] # the stored reward entry, ranked by its absolute value
selected_batches: 1        # top-k batches per cycle, drawn first
uniform_batches: 1         # uniform batches per cycle, after them
check_finite: true         # raise on a NaN or infinite candidate reward
return_info: false         # add selected / selection_threshold entries to each batch
