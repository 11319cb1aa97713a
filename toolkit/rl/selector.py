"""The learned frontier selector's actor-critic: attention over the planner's
candidates, as an rsl-rl model.

Observation groups (batch first, float32):

- ``candidates`` [N, K, F]: each candidate's features (the decision env's
  ``CANDIDATE_FEATURES``), K the most a decision shows;
- ``candidate_mask`` [N, K]: 1 for a real candidate, 0 for padding (every row holds
  at least one real candidate);
- ``decision`` [N, G]: what holds for the whole decision (elapsed fraction, area
  searched so far, ...);
- ``privileged`` [N, P], where the model's groups name it (a privileged critic's):
  ground truth appended to the decision's features.

Every candidate becomes a token (an MLP of its features), the decision one more
token; layers of self-attention mix them, padding masked out, with no positional
encoding: the model is the same function of the candidates in any order (its logits
permute with them, its value does not change). The actor's pointer head scores each
candidate token (``MaskedCategoricalDistribution``); the critic reads the decision
token after attention. With ``obs_normalization``, candidate features (real ones only)
and decision features are normalised by running statistics.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn
from rsl_rl.modules import EmpiricalNormalization
from rsl_rl.utils import resolve_class, resolve_nn_activation
from tensordict import TensorDict

from toolkit.rl.selector_config import CANDIDATES, DECISION, MASK, PRIVILEGED


class SetAttentionLayer(nn.Module):
    """``nn.TransformerEncoderLayer(dim, heads, 2 dim, dropout 0, batch_first,
    norm_first)`` (the same parameters under the same names, the same function),
    written out so that its exports take any number of tokens: torch's own bakes the
    traced token count into its reshapes."""

    def __init__(self, dim: int, heads: int):
        super().__init__()
        self.heads = heads
        self.self_attn = nn.MultiheadAttention(dim, heads, batch_first=True)  # holds the projections
        self.linear1 = nn.Linear(dim, 2 * dim)
        self.linear2 = nn.Linear(2 * dim, dim)
        self.norm1 = nn.LayerNorm(dim)
        self.norm2 = nn.LayerNorm(dim)

    def forward(self, x: torch.Tensor, pad: torch.Tensor) -> torch.Tensor:
        attn = self.self_attn
        n, h = x.shape[0], self.heads
        q, k, v = nn.functional.linear(self.norm1(x), attn.in_proj_weight, attn.in_proj_bias).chunk(3, dim=-1)
        q, k, v = (t.reshape(n, -1, h, t.shape[-1] // h).transpose(1, 2) for t in (q, k, v))
        scores = q @ k.transpose(-1, -2) / math.sqrt(q.shape[-1])
        scores = scores.masked_fill(pad[:, None, None, :], float("-inf"))
        mixed = (scores.softmax(dim=-1) @ v).transpose(1, 2).reshape(n, -1, x.shape[-1])
        x = x + attn.out_proj(mixed)
        return x + self.linear2(torch.relu(self.linear1(self.norm2(x))))


class SetEncoder(nn.Module):
    """(candidates [N, K, F], mask [N, K], decision [N, G]) -> (candidate tokens
    [N, K, D], decision token [N, D])."""

    def __init__(self, features: int, decision: int, dim: int, heads: int, layers: int, activation: str):
        super().__init__()
        act = resolve_nn_activation(activation)
        self.embed = nn.Sequential(nn.Linear(features, dim), act, nn.Linear(dim, dim))
        self.embed_decision = nn.Sequential(nn.Linear(decision, dim), act, nn.Linear(dim, dim))
        self.layers = nn.ModuleList(SetAttentionLayer(dim, heads) for _ in range(layers))

    def forward(self, cand: torch.Tensor, mask: torch.Tensor, decision: torch.Tensor):
        tokens = torch.cat([self.embed_decision(decision).unsqueeze(1), self.embed(cand)], dim=1)
        pad = torch.cat([torch.zeros_like(mask[:, :1], dtype=torch.bool), mask < 0.5], dim=1)
        for layer in self.layers:
            tokens = layer(tokens, pad)
        return tokens[:, 1:], tokens[:, 0]


class CandidateSelector(nn.Module):
    """rsl-rl model over a decision's candidates: the actor (a distribution over the
    candidates: ``MaskedCategoricalDistribution``) or the critic (no distribution, one
    value).

    Args: ``obs``, ``obs_groups``, ``obs_set``, ``output_dim`` as rsl-rl passes them;
    ``dim`` (token width), ``heads``, ``layers`` (self-attention), ``activation``,
    ``obs_normalization``, ``distribution_cfg``.
    """

    is_recurrent: bool = False

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 dim: int = 64, heads: int = 4, layers: int = 2, activation: str = "elu",
                 obs_normalization: bool = False, distribution_cfg: dict | None = None) -> None:
        super().__init__()
        groups = obs_groups[obs_set]
        missing = [g for g in (CANDIDATES, MASK, DECISION) if g not in groups]
        if missing:
            raise ValueError(f"CandidateSelector needs observation groups {missing} in obs_groups[{obs_set!r}]")
        self.privileged = PRIVILEGED in groups
        self.obs_groups = [CANDIDATES, MASK, DECISION] + ([PRIVILEGED] if self.privileged else [])
        k, f = int(obs[CANDIDATES].shape[1]), int(obs[CANDIDATES].shape[2])
        g = int(obs[DECISION].shape[-1]) + (int(obs[PRIVILEGED].shape[-1]) if self.privileged else 0)
        self.num_candidates = k
        self.obs_normalization = obs_normalization
        self.cand_normalizer = EmpiricalNormalization(f) if obs_normalization else nn.Identity()
        self.decision_normalizer = EmpiricalNormalization(g) if obs_normalization else nn.Identity()
        self.encoder = SetEncoder(f, g, dim, heads, layers, activation)
        act = resolve_nn_activation(activation)
        if distribution_cfg is not None:
            cls, cfg = resolve_class(distribution_cfg)
            self.distribution = cls(output_dim, **cfg)
            self.head = nn.Sequential(nn.Linear(dim, dim), act, nn.Linear(dim, 1))
            nn.init.orthogonal_(self.head[-1].weight, gain=0.01)  # near-uniform first choices
            nn.init.zeros_(self.head[-1].bias)
        else:
            self.distribution = None
            self.head = nn.Sequential(nn.Linear(dim, dim), act, nn.Linear(dim, output_dim))

    def _decision(self, obs: TensorDict) -> torch.Tensor:
        """The decision token's features: the decision's, then the privileged ones."""
        return torch.cat([obs[DECISION], obs[PRIVILEGED]], dim=-1) if self.privileged else obs[DECISION]

    def _inputs(self, obs: TensorDict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        return self.cand_normalizer(obs[CANDIDATES]), obs[MASK], self.decision_normalizer(self._decision(obs))

    def scores(self, obs: TensorDict) -> torch.Tensor:
        """The actor's output [N, 2K]: each candidate's logit, then the mask."""
        tokens, _ = self.encoder(*self._inputs(obs))
        return torch.cat([self.head(tokens).squeeze(-1), obs[MASK]], dim=-1)

    def forward(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state=None,
                stochastic_output: bool = False) -> torch.Tensor:
        if self.distribution is None:
            _, decision = self.encoder(*self._inputs(obs))
            return self.head(decision)
        out = self.scores(obs)
        if stochastic_output:
            self.distribution.update(out)
            return self.distribution.sample()
        return self.distribution.deterministic_output(out)

    # --- rsl-rl's model interface --------------------------------------------------------
    def reset(self, dones=None, hidden_state=None) -> None:
        pass

    def get_hidden_state(self):
        return None

    def detach_hidden_state(self, dones=None) -> None:
        pass

    @property
    def output_mean(self) -> torch.Tensor:
        return self.distribution.mean

    @property
    def output_std(self) -> torch.Tensor:
        return self.distribution.std

    @property
    def output_entropy(self) -> torch.Tensor:
        return self.distribution.entropy

    @property
    def output_distribution_params(self) -> tuple[torch.Tensor, ...]:
        return self.distribution.params

    def get_output_log_prob(self, outputs: torch.Tensor) -> torch.Tensor:
        return self.distribution.log_prob(outputs)

    def get_kl_divergence(self, old_params, new_params) -> torch.Tensor:
        return self.distribution.kl_divergence(old_params, new_params)

    def update_normalization(self, obs: TensorDict) -> None:
        """Running statistics of the real candidates' and the decision's features."""
        if self.obs_normalization:
            self.cand_normalizer.update(obs[CANDIDATES][obs[MASK] > 0.5])
            self.decision_normalizer.update(self._decision(obs))

    def as_onnx(self) -> nn.Module:
        return SelectorExport(self)

    def as_jit(self) -> nn.Module:
        return SelectorExport(self)


class SelectorExport(nn.Module):
    """The deterministic selector as a plain module: ``(candidates [N, K, F], mask
    [N, K], decision [N, G]) -> chosen index [N, 1]`` (float), for any K."""

    def __init__(self, model: CandidateSelector):
        super().__init__()
        import copy

        self.cand_normalizer = copy.deepcopy(model.cand_normalizer)
        self.decision_normalizer = copy.deepcopy(model.decision_normalizer)
        self.encoder = copy.deepcopy(model.encoder)
        self.head = copy.deepcopy(model.head)

    def forward(self, candidates: torch.Tensor, mask: torch.Tensor, decision: torch.Tensor) -> torch.Tensor:
        tokens, _ = self.encoder(self.cand_normalizer(candidates), mask, self.decision_normalizer(decision))
        logits = self.head(tokens).squeeze(-1).masked_fill(mask < 0.5, float("-inf"))
        return logits.argmax(dim=-1, keepdim=True).float()
