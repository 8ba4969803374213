# DDPG from TorchRL's DDPGLoss with a target actor and a target critic, moved by
# SoftUpdate(eps=optim.target_update_polyak) after every update.
_target_: torchrl_select.training.parts.ddpg
_partial_: true
delay_actor: true    # keep a target actor (TorchRL's DDPGLoss default is false)
delay_value: true    # keep a target critic
