"""A sampler class of "your own", outside this package: what resume imports only on opt-in."""

from torchrl.data import RandomSampler


class OwnUniformSampler(RandomSampler):
    """TorchRL's uniform sampler under another name."""
