"""``Episode``: one episode's arrays, as stored (see ``schema`` for shapes and dtypes)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


@dataclasses.dataclass
class Episode:
    """An episode of N steps.

    Attributes:
        observations: key -> (N + 1, ...) stored observations (crops as uint8 codes).
        actions: float32 (N, 2) applied (v, w); int64 (N,) with discrete actions.
        rewards: float32 (N,).
        terminations: bool (N,): a collision ended the episode (last step only).
        truncations: bool (N,): the time limit ended it (last step only).
        infos: key -> (N + 1, ...) arrays (``schema.INFO_FIELDS``).
        attrs: scalar attributes (``seed``, ``episode_index``, ``world``, ``method``, ...);
            ``id`` and ``total_steps`` are set by the writer.
    """

    observations: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    infos: dict[str, np.ndarray]
    attrs: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.rewards.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array under its HDF5 path inside the episode group."""
        out = {f"observations/{k}": v for k, v in self.observations.items()}
        out.update(actions=self.actions, rewards=self.rewards, terminations=self.terminations,
                   truncations=self.truncations)
        out.update({f"infos/{k}": v for k, v in self.infos.items()})
        return out
