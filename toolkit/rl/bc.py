"""Behaviour cloning: a warm start for PPO from a rollout dataset (``autosearch collect``).

- Actor, continuous actions: maximum likelihood of the dataset's actions (mapped to the
  policy's [-1, 1]² range and pulled ``BOUNDARY_MARGIN`` inside it, since the frontier
  planners often act at the limits, where a Beta density vanishes); this fits the
  distribution's spread as well as its mean.
- Actor, discrete actions: cross-entropy to the nearest of RobLearn's 7 actions (in
  (v / v_max, w / w_max) space).
- Critic (optional): regression on each transition's discounted return in the dataset
  (rewards times the training reward scale, gamma of PPO; truncated episodes are not
  bootstrapped).
- With observation normalisation, the statistics are set from the dataset first.
- Several datasets (``warm_start.dataset`` and ``warm_start.extra``) are trained on
  together, their batches interleaved at random. On a dataset with an expert's labels
  (``collect --expert``: DAgger data, states the policy visited labelled by a planner)
  the actor's target is the expert's action; elsewhere the action taken.
- Recurrent models learn on windows of ``seq_len`` consecutive steps of one episode
  that do not overlap, begun at a random offset each epoch (so the steps an epoch leaves
  out at the episodes' ends change); a batch holds ``batch_size // seq_len`` windows.
  Each window begins from an empty memory: exact for a window at an episode's start,
  truncated for the others (what came before is not remembered).

- A guided policy (``TrainConfig.guide``) learns from the guide's values where the
  datasets hold them (``collect --guide``, the same guide settings), so it learns to
  follow the guide before PPO; on datasets without them it sees zeros there, and the
  weights reading them are zeroed after, so PPO begins from the cloned policy.

The dataset's observation spec (beams, crops, ranges, episode length) must match the
training simulator's; a mismatch is refused naming the fields.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable, Iterator, Sequence

import numpy as np
import torch
from tensordict import TensorDict

from toolkit.dataset.reader import RolloutReader
from toolkit.errors import AutosearchError
from toolkit.frontier.guide import GuideConfig
from toolkit.rl.env import sim_to_policy
from toolkit.settings import to_plain
from toolkit.sim import observation
from toolkit.sim.config import SimConfig
from toolkit.sim.constants import DISCRETE_ACTIONS

#: Continuous targets are kept this far inside [-1, 1] (a Beta density is 0 at the ends).
BOUNDARY_MARGIN = 0.02


@dataclasses.dataclass
class BCResult:
    """Loss per epoch (mean over its batches) and per batch, and the time taken."""

    actor_loss: list[float]
    critic_loss: list[float]
    batch_actor_loss: list[float]
    transitions: int
    seconds: float


def to_groups(obs: dict[str, np.ndarray], device: str = "cpu", guide_dim: int = 0) -> TensorDict:
    """A dataset batch's decoded observations as the env's observation groups
    (``observation.groups``); the ``guide_dim`` guide values that end ``state`` are
    ``obs["guide"]`` (the dataset's ``infos/guide``), or zero without it."""
    arrays = observation.groups(obs, obs.get("guide"), guide_dim)
    n = obs["lidar"].shape[0]
    return TensorDict({g: torch.from_numpy(a) for g, a in arrays.items()}, batch_size=[n], device=device)


def discrete_targets(actions: np.ndarray, config: SimConfig) -> np.ndarray:
    """Index of the nearest of the 7 discrete actions to each (v, w), int64 (N,)."""
    scale = np.array([config.v_max, config.w_max])
    table = DISCRETE_ACTIONS / scale
    a = np.asarray(actions, np.float64) / scale
    return np.argmin(((a[:, None, :] - table[None]) ** 2).sum(-1), axis=1)


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """float64 (N,): sum over t' >= t of gamma^(t' - t) rewards[t'] (no bootstrap)."""
    ret = np.zeros(len(rewards))
    acc = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = rewards[t] + gamma * acc
        ret[t] = acc
    return ret


def dataset_returns(reader: RolloutReader, gamma: float, reward_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """(returns float32 of every transition, episode by episode; offset int64 (K + 1,)
    of each episode's first transition in it)."""
    parts = [discounted_returns(reader.array(k, "rewards").astype(np.float64) * reward_scale, gamma)
             for k in range(len(reader))]
    offset = np.concatenate([[0], np.cumsum([len(p) for p in parts])]).astype(np.int64)
    return np.concatenate(parts).astype(np.float32), offset


def with_guide(batch: dict) -> dict[str, np.ndarray]:
    """A batch's observations, with its guide values (if read) among them."""
    return {**batch["observations"], "guide": batch["guide"]} if "guide" in batch else batch["observations"]


def time_major(obs: dict[str, np.ndarray], guide_dim: int = 0) -> TensorDict:
    """Windows of observations (B, L, ...) as observation groups [L, B] (rsl-rl's layout)."""
    b, length = obs["lidar"].shape[:2]
    flat = {k: np.swapaxes(v, 0, 1).reshape(length * b, *v.shape[2:]) for k, v in obs.items()}
    return to_groups(flat, guide_dim=guide_dim).reshape(length, b)


def empty_memory(model, b: int):
    """Zero hidden state of ``model``'s RNN for ``b`` sequences (a pair for an LSTM)."""
    rnn = model.rnn.rnn
    h = torch.zeros(rnn.num_layers, b, rnn.hidden_size)
    return (h, h.clone()) if isinstance(rnn, torch.nn.LSTM) else h


def forward(model, obs: TensorDict, **kwargs) -> torch.Tensor:
    """``model`` on observations [B] (feed-forward) or windows [L, B] (recurrent)."""
    if not model.is_recurrent:
        return model(obs, **kwargs)
    masks = torch.ones(obs.batch_size, dtype=torch.bool)
    return model(obs, masks=masks, hidden_state=empty_memory(model, obs.batch_size[1]), **kwargs)


def check_valid(datasets: Sequence[str | os.PathLike]) -> None:
    """Refuse a warm-start dataset that ``autosearch dataset validate`` rejects (values
    out of their spaces, NaN rewards, missing episodes, ...): behaviour cloning would
    learn from it without a word."""
    from toolkit.dataset.validate import validate

    for dataset in datasets:
        problems = validate(dataset).problems
        if problems:
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            raise AutosearchError(f"warm-start dataset {str(dataset)!r} is not valid: {problems[0]}{more}: "
                                  f"'autosearch dataset validate {dataset}' lists every problem; collect it again")


def check_steps(datasets: Sequence[str | os.PathLike]) -> None:
    """Refuse decision datasets (``collect --decisions``) for an end-to-end policy,
    which learns (v, w) at every step (metadata only)."""
    for dataset in datasets:
        with RolloutReader(dataset) as reader:
            if "decisions" in reader.metadata:
                raise AutosearchError(f"warm-start dataset {str(dataset)!r} holds a planner's decisions (collect "
                                      "--decisions), the warm start of a frontier selector (selector.method): give a "
                                      "dataset of steps, collected without --decisions")


def check_guide(datasets: Sequence[str | os.PathLike], guide: GuideConfig, normalize: bool) -> bool:
    """Whether the warm start of a policy with ``guide`` learns from the datasets' guide
    values (True) or sees zeros (False); refuses datasets of other guide settings, a
    mix of guided and unguided ones, and normalisation statistics of values they lack.
    Reads metadata only (``train`` checks it before any work)."""
    if not guide.enabled:
        return False
    want = to_plain(guide)
    held = []
    for dataset in datasets:
        with RolloutReader(dataset) as reader:
            have = reader.guide
        if have is not None and have != want:
            diff = ", ".join(f"{k} {have.get(k)!r} (dataset) vs {want.get(k)!r}" for k in sorted(set(have) | set(want))
                             if have.get(k) != want.get(k))
            raise AutosearchError(f"warm-start dataset {str(dataset)!r} holds another guide's values ({diff}): "
                                  "collect it with the training's guide settings, or train with the dataset's")
        held.append(have is not None)
    if any(held) and not all(held):
        raise AutosearchError("the warm-start datasets mix ones with guide values (collect --guide) and ones without: "
                              "collect them all with --guide, or none")
    if not any(held) and normalize:
        raise AutosearchError("guide with a warm start on datasets without guide values needs "
                              "model.obs_normalization: false (nothing to take their statistics from): collect the "
                              "datasets with --guide, or turn normalisation off")
    return all(held)


def mixed_batches(readers: Sequence[RolloutReader], fields: Sequence[Sequence[str]], seed: int,
                  **kwargs) -> Iterator[tuple[int, dict]]:
    """(reader index, batch) of every reader's ``iter_batches(fields=fields[i], **kwargs)``,
    interleaved at random in proportion to the batches each has left, so one pass over
    several datasets shuffles them together; seeded by ``seed``."""
    rng = np.random.default_rng([seed, len(readers)])
    streams = [iter(r.iter_batches(seed=seed + 1000 * i, fields=f, **kwargs))
               for i, (r, f) in enumerate(zip(readers, fields))]
    step = kwargs.get("batch_size", 256) * kwargs.get("seq_len", 1)
    left = np.array([np.ceil(r.transitions() / step) for r in readers], np.float64)  # about the batches left
    live = list(range(len(readers)))
    while live:
        weights = np.maximum(left[live], 1.0)
        i = live[int(rng.choice(len(live), p=weights / weights.sum()))]
        batch = next(streams[i], None)
        if batch is None:
            live.remove(i)
            continue
        left[i] -= 1
        yield i, batch


def _open_readers(datasets: Sequence[str | os.PathLike], sim_config: SimConfig, readers: list[RolloutReader]) -> None:
    """Open every dataset into ``readers`` (the caller closes them), refusing an empty one."""
    for dataset in datasets:
        readers.append(RolloutReader(dataset, sim_config=sim_config))
        if len(readers[-1]) == 0:
            raise AutosearchError(f"dataset {str(dataset)!r} has no episodes: collect some first")


def _fit_normalization(models, readers: Sequence[RolloutReader], extra: tuple[str, ...], guide_dim: int,
                       buffer_transitions: int) -> None:
    """Set the models' observation normalisation from every transition of the datasets."""
    for reader in readers:
        for batch in reader.iter_batches(batch_size=4096, shuffle=False, fields=("observations", *extra),
                                         buffer_transitions=buffer_transitions):
            groups = to_groups(with_guide(batch), guide_dim=guide_dim)
            for model in models:
                model.update_normalization(groups)


def _actor_targets(labels: np.ndarray, sim_config: SimConfig) -> torch.Tensor:
    """The actor's targets for (v, w) labels (N, 2): discrete indices as float (N, 1),
    or actions in the policy's range, pulled ``BOUNDARY_MARGIN`` inside it."""
    if sim_config.discrete_actions:
        return torch.as_tensor(discrete_targets(labels, sim_config), dtype=torch.float32)[:, None]
    a = np.clip(sim_to_policy(labels, sim_config), -1 + BOUNDARY_MARGIN, 1 - BOUNDARY_MARGIN)
    return torch.as_tensor(a, dtype=torch.float32)


def _batch_losses(actor, critic, batch: dict, target_key: str, returns: tuple[np.ndarray, np.ndarray] | None,
                  window: np.ndarray, sim_config: SimConfig, guide_dim: int):
    """(actor loss, critic loss or None, transitions) of one batch: the negative
    log-likelihood of the labels ``batch[target_key]`` and, with a ``critic``, the
    squared error to the discounted ``returns`` (returns, offset per episode). A
    recurrent actor reads windows ([L, B], as rsl-rl's trajectories)."""
    labels = batch[target_key]
    recurrent = actor.is_recurrent
    if recurrent:
        obs = time_major(with_guide(batch), guide_dim)
        actions = np.swapaxes(labels, 0, 1).reshape(-1, 2)
    else:
        obs = to_groups(with_guide(batch), guide_dim=guide_dim)
        actions = labels
    forward(actor, obs, stochastic_output=True)  # sets the distribution
    target = _actor_targets(actions, sim_config).reshape(*obs.batch_size, -1)
    loss_a = -actor.get_output_log_prob(target).mean()
    loss_c = None
    if critic is not None:
        ret, offset = returns
        idx = batch["index"]
        rows = offset[idx[:, 0]] + idx[:, 1]
        target_v = torch.as_tensor(ret[rows[None, :] + window[:, None]] if recurrent else ret[rows])
        loss_c = (forward(critic, obs).squeeze(-1) - target_v).pow(2).mean()
    return loss_a, loss_c, len(actions)


def behaviour_clone(actor, critic, datasets: str | Sequence[str], sim_config: SimConfig, epochs: int,
                    batch_size: int, learning_rate: float, fit_critic: bool, gamma: float, reward_scale: float,
                    seed: int = 0, buffer_transitions: int = 65536, normalize: bool = False, seq_len: int = 64,
                    on_batch: Callable[[int, int, float], None] | None = None,
                    guide: GuideConfig | None = None) -> BCResult:
    """Train ``actor`` (and ``critic``) on ``datasets`` (folders) together; see the module doc.
    ``guide``: the models' ``state`` ends in its values, the datasets' (``check_guide``)
    or zeros whose weights are zeroed after."""
    t0 = time.perf_counter()
    datasets = [datasets] if isinstance(datasets, (str, os.PathLike)) else list(datasets)
    guide = guide or GuideConfig()
    guide_dim = guide.dim
    guided = check_guide(datasets, guide, normalize)
    readers: list[RolloutReader] = []
    try:
        _open_readers(datasets, sim_config, readers)
        recurrent = actor.is_recurrent
        seq = seq_len if recurrent else 1
        longest = max(int(r.lengths.max()) for r in readers)
        if recurrent and (seq < 2 or longest < seq):
            raise AutosearchError(f"warm_start.seq_len {seq} for a recurrent model must be at least 2 and at most the "
                                  f"datasets' longest episode ({longest} steps)")
        # the expert's labels where a dataset has them (DAgger data), else the actions taken
        targets = ["expert_actions" if r.has_expert else "actions" for r in readers]
        extra = ("guide",) if guided else ()
        fields = [("observations", target, "index", *extra) for target in targets]
        if normalize:
            _fit_normalization([actor, critic] if fit_critic else [actor], readers, extra, guide_dim,
                               buffer_transitions)
        returns = [dataset_returns(r, gamma, reward_scale) for r in readers] if fit_critic else None
        params = list(actor.parameters()) + (list(critic.parameters()) if fit_critic else [])
        opt = torch.optim.Adam(params, lr=learning_rate)
        epoch_actor, epoch_critic, per_batch = [], [], []
        seen = 0
        actor.train()
        critic.train()
        window = np.arange(seq)
        for epoch in range(epochs):
            la, lc, nb = 0.0, 0.0, 0
            # the offset leaves the longest episode at least one window
            first = int(np.random.default_rng([seed, epoch]).integers(min(seq, longest - seq + 1)))
            for r, batch in mixed_batches(readers, fields, seed + epoch, batch_size=max(1, batch_size // seq),
                                          buffer_transitions=buffer_transitions, seq_len=seq, stride=seq,
                                          first=first):
                loss_a, loss_c, n = _batch_losses(actor, critic if fit_critic else None, batch, targets[r],
                                                  returns[r] if fit_critic else None, window, sim_config, guide_dim)
                loss = loss_a if loss_c is None else loss_a + loss_c
                if loss_c is not None:
                    lc += float(loss_c.detach())
                opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(params, 1.0)
                opt.step()
                la += float(loss_a.detach())
                nb += 1
                seen += n
                per_batch.append(float(loss_a.detach()))
                if on_batch is not None:
                    on_batch(epoch, nb, float(loss_a.detach()))
            epoch_actor.append(la / max(nb, 1))
            epoch_critic.append(lc / max(nb, 1) if fit_critic else float("nan"))
        if guide_dim and not guided:
            for model in (actor, critic):
                model.silence_last_inputs(guide_dim)
        return BCResult(epoch_actor, epoch_critic, per_batch, seen, time.perf_counter() - t0)
    finally:
        for reader in readers:
            reader.close()
