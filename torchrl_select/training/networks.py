"""Actor/critic presets: deterministic tanh actors (DDPG/TD3), a tanh-Normal actor (SAC), Q nets.

Each preset is a function ``(observation_dim, action_spec, **yaml_keys) -> (actor, critic)``
named by ``_target_`` in ``conf/network/<preset>.yaml``; a new preset is a new function
and a new YAML file. Actors read ``observation`` and write ``action`` in the action box;
critics read ``observation`` and ``action`` and write ``state_action_value`` (the keys
TorchRL's DDPG/TD3/SAC losses expect).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import TensorSpec
from torchrl.envs.utils import ExplorationType
from torchrl.modules import MLP, ProbabilisticActor, TanhModule, TanhNormal, ValueOperator

ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "leaky_relu": nn.LeakyReLU,
    "elu": nn.ELU,
}


def _activation(name: str) -> type[nn.Module]:
    if name not in ACTIVATIONS:
        raise ValueError(
            f"Config key 'network.activation' must be one of {sorted(ACTIVATIONS)}, got {name!r}."
        )
    return ACTIVATIONS[name]


def _tanh_actor(net: nn.Module, action_spec: TensorSpec) -> TensorDictSequential:
    # TanhModule maps (-inf, inf) onto the spec's [low, high] box.
    return TensorDictSequential(
        TensorDictModule(net, in_keys=["observation"], out_keys=["param"]),
        TanhModule(in_keys=["param"], out_keys=["action"], spec=action_spec),
    )


def sota_mlp(
    observation_dim: int,
    action_spec: TensorSpec,
    *,
    hidden_sizes: Sequence[int] = (256, 256),
    activation: str = "relu",
) -> tuple[TensorDictSequential, ValueOperator]:
    """TorchRL's sota DDPG networks: MLPs, the critic on ``concat(observation, action)``.

    Args:
        observation_dim: size of the flat observation.
        action_spec: the unbatched action spec (size and bounds of the action).
        hidden_sizes: hidden layer widths of both MLPs. Defaults to ``(256, 256)``.
        activation: hidden activation, a key of :data:`ACTIVATIONS`. Defaults to ``"relu"``.

    Returns:
        ``(actor, critic)``.
    """
    act = _activation(activation)
    action_dim = action_spec.shape[-1]
    actor_net = MLP(
        in_features=observation_dim,
        out_features=action_dim,
        num_cells=list(hidden_sizes),
        activation_class=act,
    )
    return _tanh_actor(actor_net, action_spec), _mlp_critic(
        observation_dim + action_dim, hidden_sizes, act
    )


def _mlp_critic(
    in_features: int, hidden_sizes: Sequence[int], act: type[nn.Module]
) -> ValueOperator:
    net = MLP(
        in_features=in_features, out_features=1, num_cells=list(hidden_sizes), activation_class=act
    )
    return ValueOperator(net, in_keys=["observation", "action"])


def tanh_normal_mlp(
    observation_dim: int,
    action_spec: TensorSpec,
    *,
    hidden_sizes: Sequence[int] = (256, 256),
    activation: str = "relu",
    default_policy_scale: float = 1.0,
    scale_lb: float = 0.1,
) -> tuple[ProbabilisticActor, ValueOperator]:
    """TorchRL's sota SAC networks: a tanh-Normal actor and the :func:`sota_mlp` critic.

    The actor MLP writes ``loc`` and ``scale`` (``biased_softplus`` with value
    ``default_policy_scale`` at zero, floored at ``scale_lb``); :class:`TanhNormal` squashes
    the Gaussian into the action box. It samples under ``ExplorationType.RANDOM`` (the
    collector) and returns its deterministic action under ``ExplorationType.DETERMINISTIC``.

    Args:
        observation_dim: size of the flat observation.
        action_spec: the unbatched, bounded action spec.
        hidden_sizes: hidden layer widths of both MLPs. Defaults to ``(256, 256)``.
        activation: hidden activation, a key of :data:`ACTIVATIONS`. Defaults to ``"relu"``.
        default_policy_scale: the scale at a zero network output. Defaults to ``1.0``.
        scale_lb: lower bound of the scale. Defaults to ``0.1``.

    Returns:
        ``(actor, critic)``.
    """
    act = _activation(activation)
    action_dim = action_spec.shape[-1]
    actor_net = nn.Sequential(
        MLP(
            in_features=observation_dim,
            out_features=2 * action_dim,
            num_cells=list(hidden_sizes),
            activation_class=act,
        ),
        NormalParamExtractor(
            scale_mapping=f"biased_softplus_{default_policy_scale}", scale_lb=scale_lb
        ),
    )
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={
            "low": action_spec.space.low,
            "high": action_spec.space.high,
            "tanh_loc": False,
        },
        default_interaction_type=ExplorationType.RANDOM,
    )
    return actor, _mlp_critic(observation_dim + action_dim, hidden_sizes, act)


class PaperCritic(nn.Module):
    """DDPG-paper critic: the state through one layer, the action joining at the second.

    ``Q(s, a) = W3 · relu(W2 · [relu(W1 · s), a])``.
    """

    def __init__(self, observation_dim: int, action_dim: int, state_hidden: int, hidden: int):
        super().__init__()
        self.state_layer = nn.Linear(observation_dim, state_hidden)
        self.joint_layer = nn.Linear(state_hidden + action_dim, hidden)
        self.out = nn.Linear(hidden, 1)

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.state_layer(observation))
        h = torch.relu(self.joint_layer(torch.cat([h, action], dim=-1)))
        return self.out(h)


def ddpg_paper(
    observation_dim: int,
    action_spec: TensorSpec,
    *,
    actor_hidden_sizes: Sequence[int] = (400, 300),
    critic_state_hidden: int = 400,
    critic_hidden: int = 300,
    final_layer_init: float = 3e-3,
) -> tuple[TensorDictSequential, ValueOperator]:
    """Networks of Lillicrap et al. (2016), the report's reference [7] (no batch norm).

    Actor: ``observation → 400 → 300 → tanh(action)``; critic: :class:`PaperCritic`.
    Output layers start uniform in ``±final_layer_init`` as in the paper.

    Args:
        observation_dim: size of the flat observation.
        action_spec: the unbatched action spec (size and bounds of the action).
        actor_hidden_sizes: actor hidden widths. Defaults to ``(400, 300)``.
        critic_state_hidden: width of the critic's state-only layer. Defaults to ``400``.
        critic_hidden: width of the critic's joint layer. Defaults to ``300``.
        final_layer_init: bound of the uniform init of both output layers. Defaults to ``3e-3``.

    Returns:
        ``(actor, critic)``.
    """
    action_dim = action_spec.shape[-1]
    actor_net = MLP(
        in_features=observation_dim,
        out_features=action_dim,
        num_cells=list(actor_hidden_sizes),
        activation_class=nn.ReLU,
    )
    critic_net = PaperCritic(observation_dim, action_dim, critic_state_hidden, critic_hidden)
    with torch.no_grad():
        for layer in (actor_net[-1], critic_net.out):
            layer.weight.uniform_(-final_layer_init, final_layer_init)
            layer.bias.uniform_(-final_layer_init, final_layer_init)
    return _tanh_actor(actor_net, action_spec), ValueOperator(
        critic_net, in_keys=["observation", "action"]
    )
