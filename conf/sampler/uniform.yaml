# Plain uniform replay: TorchRL's own RandomSampler (the report's "without data selection").
_target_: torchrl.data.RandomSampler
