"""The Hydra configs of torchrl_select, shipped in the wheel as ``torchrl_select.conf``.

Hydra reads them as ``pkg://torchrl_select.conf``; torchrl_select/training/config.py finds
this directory in a clone and in an installed package alike.
"""
