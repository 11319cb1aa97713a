"""The trained policy as one module of the observation a Gymnasium env or a dataset
holds: what ``export-policy`` traces to ONNX or TorchScript.

Inputs, in this order: the stored observation keys of ``toolkit.sim.observation``
(``last_action``, ``lidar``, ``map``, ``searched``, ``time``; the crops as uint8 codes,
as ``SearchEnv`` returns them and datasets store them), then ``guide`` (float32 [N, G]) for
a policy trained with a frontier guide, then ``memory`` for a recurrent one. The module
decodes the codes and joins the policy groups as ``observation.decode`` and
``observation.groups`` do, runs the actor's deterministic output, scales it to the
simulator's (v m/s, w rad/s) as ``toolkit.rl.env.policy_to_sim`` does and, with a stop,
filters it through the LiDAR safety stop (``SafetyStop``'s arithmetic on the scan, in
float64 as it computes). Output ``action``: float32 [N, 2] (v, w), or int64 [N] the index
of a discrete action; a recurrent policy also returns ``memory_out``.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from toolkit.sim import observation
from toolkit.sim.config import SimConfig
from toolkit.sim.constants import DISCRETE_ACTIONS
from toolkit.sim.safety import SafetyStop

#: Name of a recurrent policy's memory input (its output: ``memory_out``).
MEMORY = "memory"


class TorchSafetyStop(nn.Module):
    """``SafetyStop.__call__`` as torch operations, with the geometry of ``stop``:
    (lidar float32 [N, B], actions float64 [N, 2] (v, w)) -> the filtered float64 (v, w)."""

    def __init__(self, stop: SafetyStop):
        super().__init__()
        c = stop.config
        for name in ("_angle", "_left", "_right"):
            self.register_buffer(name.strip("_"), torch.as_tensor(getattr(stop, name)))
        self.reach, self.lidar_range, self.dt = float(stop.reach), float(c.lidar_range), float(c.dt)
        self.slow, self.w_max = float(stop.turn_below * c.v_max), float(c.w_max)
        # 0-d constants broadcast: a tensor shaped like the batch would be traced at the example's size
        for name, value in (("far", float("inf")), ("turn_left", self.w_max), ("turn_right", -self.w_max)):
            self.register_buffer(name, torch.tensor(value, dtype=torch.float64))

    def forward(self, lidar: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        v, w = actions[:, 0], actions[:, 1]
        d = lidar.double() * self.lidar_range
        angle = self.angle[None, :] - w[:, None] * (0.5 * self.dt)  # from the step's chord
        cos = torch.cos(angle)
        lateral = d * torch.abs(torch.sin(angle))
        inside = (cos > 1e-9) & (lateral < self.reach)
        allowed = d * cos - torch.sqrt(torch.clamp(self.reach**2 - lateral * lateral, min=0.0))
        travel = torch.where(inside, allowed, self.far).amin(dim=1).clamp(min=0.0)
        cap = travel / self.dt
        cut = v > cap
        v = torch.minimum(v, cap)
        stuck = (v < self.slow) & (torch.abs(w) < 0.5 * self.w_max) & cut
        scan = lidar.double()
        left = (scan * self.left).sum(dim=1) >= (scan * self.right).sum(dim=1)
        turn = torch.where(left, self.turn_left, self.turn_right)
        return torch.stack([v, torch.where(stuck, turn, w)], dim=1)


def input_names(sim: SimConfig, guided: bool, recurrent: bool) -> list[str]:
    """The module's inputs, in order."""
    return [*observation.fields(sim, stored=True), *([observation.GUIDE] if guided else []),
            *([MEMORY] if recurrent else [])]


class ObservationPolicy(nn.Module):
    """``policy`` (an ``ExportModel`` of the actor) behind the observation's decoding
    and the action's scaling, and the safety stop where ``stop`` is given."""

    def __init__(self, policy: nn.Module, sim: SimConfig, guided: bool, stop: SafetyStop | None = None):
        super().__init__()
        self.policy = policy
        self.recurrent = hasattr(policy, "memory_shape")
        self.names = input_names(sim, guided, self.recurrent)
        self.levels = {k: float(v) for k, v in observation.crop_levels(sim.crop_pooling).items()}
        self.discrete = sim.discrete_actions
        self.v_min, self.v_span, self.w_max = float(sim.v_min), float((sim.v_max - sim.v_min) / 2), float(sim.w_max)
        self.stop = TorchSafetyStop(stop) if stop is not None else None

    def groups(self, x: dict[str, torch.Tensor]) -> list[torch.Tensor]:
        """(lidar, crops, state), as ``observation.groups`` joins them."""
        out = []
        for group, keys in observation.GROUP_KEYS.items():
            parts = [x[k].float() / self.levels[k] if k in self.levels else x[k] for k in keys if k in x]
            out.append(torch.cat(parts, dim=1) if parts else x[observation.LIDAR].new_zeros(len(x[observation.LIDAR]), 0, 0, 0))
        return out

    def forward(self, *inputs: torch.Tensor):
        x = dict(zip(self.names, inputs))
        lidar, crops, state = self.groups(x)
        if self.recurrent:
            a, memory = self.policy(lidar, crops, state, x[MEMORY])
        else:
            a = self.policy(lidar, crops, state)
        if self.discrete:
            action = torch.round(a.reshape(-1)).clamp(0, len(DISCRETE_ACTIONS) - 1).long()
        else:
            a = a.double().clamp(-1.0, 1.0)
            action = torch.stack([self.v_min + (a[:, 0] + 1.0) * self.v_span, a[:, 1] * self.w_max], dim=1)
            if self.stop is not None:
                action = self.stop(lidar, action)
            action = action.float()
        return (action, memory) if self.recurrent else action
