# TorchRL DDPGLoss with a target actor and a target critic, SoftUpdate(eps=optim.target_update_polyak).
_target_: torchrl_select.training.learner.ddpg
_partial_: true
delay_actor: true
delay_value: true
