# Lillicrap et al. 2016 (the report's reference [7]): actor 400-300; critic 400 on the state,
# the action joining at the second layer (300); output layers init U(±3e-3). No batch norm.
_target_: torchrl_select.training.parts.ddpg_paper
_partial_: true
actor_hidden_sizes: [400, 300]   # units per hidden layer of the actor
critic_state_hidden: 400         # units of the critic's first layer (observation only)
critic_hidden: 300               # units of its second layer (that output and the action)
final_layer_init: 3.0e-3         # output layers' weights and biases drawn from U(±this)
