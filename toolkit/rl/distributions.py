"""Categorical distributions for rsl-rl (which has none): RobLearn's 7 discrete
actions, and a masked categorical over a variable set of candidates (the learned
frontier selector's choice of waypoint).

rsl-rl stores sampled actions as float ``[N, A]``; here ``A = 1`` and the value is the
index as a float. ``log_prob`` casts it back to an index.
"""

from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.modules.distribution import Distribution
from torch.distributions import Categorical


class _Index(Distribution):
    """What the two categoricals share: one index per row, stored as a float [N, 1],
    sampled, scored and compared through torch's ``Categorical`` over ``update``'s logits."""

    def __init__(self, output_dim: int) -> None:
        super().__init__(output_dim)
        if output_dim != 1:
            raise ValueError(f"a categorical choice is one index: output_dim must be 1, got {output_dim}")
        self._distribution: Categorical | None = None
        Categorical.set_default_validate_args(False)

    def sample(self) -> torch.Tensor:
        return self._distribution.sample().unsqueeze(-1).float()  # type: ignore[union-attr]

    @property
    def entropy(self) -> torch.Tensor:
        return self._distribution.entropy()  # type: ignore[union-attr]

    @property
    def params(self) -> tuple[torch.Tensor, ...]:
        return (self._distribution.logits,)  # type: ignore[union-attr]

    def log_prob(self, outputs: torch.Tensor) -> torch.Tensor:
        return self._distribution.log_prob(outputs.squeeze(-1).round().long())  # type: ignore[union-attr]

    def kl_divergence(self, old_params: tuple[torch.Tensor, ...], new_params: tuple[torch.Tensor, ...]) -> torch.Tensor:
        return torch.distributions.kl_divergence(Categorical(logits=old_params[0]), Categorical(logits=new_params[0]))


class CategoricalDistribution(_Index):
    """A categorical over ``num_actions`` choices; the MLP outputs their logits.

    Args:
        output_dim: the action dimension rsl-rl stores, 1 (the index).
        num_actions: number of discrete actions (7 for RobLearn's set).
    """

    def __init__(self, output_dim: int, num_actions: int = 7) -> None:
        super().__init__(output_dim)
        self.num_actions = int(num_actions)

    def update(self, mlp_output: torch.Tensor) -> None:
        self._distribution = Categorical(logits=mlp_output)

    def deterministic_output(self, mlp_output: torch.Tensor) -> torch.Tensor:
        """The most likely action, as a float index [N, 1]."""
        return mlp_output.argmax(dim=-1, keepdim=True).float()

    def as_deterministic_output_module(self) -> nn.Module:
        return _ArgmaxOutput()

    @property
    def input_dim(self) -> int:
        return self.num_actions

    @property
    def mean(self) -> torch.Tensor:
        """The expected action index (for logging; not an action)."""
        p = self._distribution.probs  # type: ignore[union-attr]
        idx = torch.arange(self.num_actions, dtype=p.dtype, device=p.device)
        return (p * idx).sum(-1, keepdim=True)

    @property
    def std(self) -> torch.Tensor:
        """The spread of the action index (rsl-rl logs its mean as ``Policy/mean_std``)."""
        p = self._distribution.probs  # type: ignore[union-attr]
        idx = torch.arange(self.num_actions, dtype=p.dtype, device=p.device)
        mean = (p * idx).sum(-1, keepdim=True)
        return ((p * (idx - mean) ** 2).sum(-1, keepdim=True)).sqrt()

    def init_mlp_weights(self, mlp: nn.Module) -> None:
        """Small last-layer weights: near-uniform initial choices."""
        last = [m for m in mlp.modules() if isinstance(m, nn.Linear)][-1]
        nn.init.orthogonal_(last.weight, gain=0.01)
        nn.init.zeros_(last.bias)


class _ArgmaxOutput(nn.Module):
    def forward(self, mlp_output: torch.Tensor) -> torch.Tensor:
        return mlp_output.argmax(dim=-1, keepdim=True).float()


class MaskedCategoricalDistribution(_Index):
    """A categorical over up to ``num_candidates`` choices, some of which are padding.

    The model's output is ``[N, 2K]``: the K logits, then the K mask values (1 a real
    candidate, 0 padding). Padding gets probability 0 (its logit the dtype's most
    negative number, finite so that stored parameters and KL terms stay finite), so it
    is never sampled, chosen or counted in the entropy; every row must hold at least one
    real candidate. Stored actions are the chosen index as a float ``[N, 1]``.

    Args:
        output_dim: the action dimension rsl-rl stores, 1 (the index).
        num_candidates: K, the candidates a decision shows at most.
    """

    def __init__(self, output_dim: int, num_candidates: int) -> None:
        super().__init__(output_dim)
        self.num_candidates = int(num_candidates)

    @staticmethod
    def masked_logits(output: torch.Tensor) -> torch.Tensor:
        """[..., K] logits with padding at the dtype's most negative number, from the
        model's [..., 2K] output."""
        k = output.shape[-1] // 2
        return output[..., :k].masked_fill(output[..., k:] < 0.5, torch.finfo(output.dtype).min)

    def update(self, mlp_output: torch.Tensor) -> None:
        self._distribution = Categorical(logits=self.masked_logits(mlp_output))

    def deterministic_output(self, mlp_output: torch.Tensor) -> torch.Tensor:
        """The most likely real candidate, as a float index [N, 1]."""
        return self.masked_logits(mlp_output).argmax(dim=-1, keepdim=True).float()

    def as_deterministic_output_module(self) -> nn.Module:
        return _MaskedArgmaxOutput()

    @property
    def input_dim(self) -> int:
        return 2 * self.num_candidates

    @property
    def mean(self) -> torch.Tensor:
        """The probability of the most likely candidate (for logging; not an action)."""
        return self._distribution.probs.max(dim=-1, keepdim=True).values  # type: ignore[union-attr]

    @property
    def std(self) -> torch.Tensor:
        """1 minus that probability: how spread the choice is (rsl-rl logs its mean as
        ``Policy/mean_std``)."""
        return 1.0 - self.mean

    def init_mlp_weights(self, mlp: nn.Module) -> None:
        """The selector's pointer head starts near-uniform (``selector`` does it)."""


class _MaskedArgmaxOutput(nn.Module):
    def forward(self, output: torch.Tensor) -> torch.Tensor:
        return MaskedCategoricalDistribution.masked_logits(output).argmax(dim=-1, keepdim=True).float()
