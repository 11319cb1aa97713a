"""The paper's actor-critic (its Fig. 2) as an rsl-rl model.

- LiDAR trunk, RobLearn's GA3C: two 1-D convolutions over the 360° scan (circular
  padding: the scan wraps around), then a dense layer.
- Camera and map encoder over the egocentric crops of the searched layer and the LiDAR
  map (every scale a channel pair): ``mlp`` (flatten, one dense layer) or ``cnn`` (two
  strided convolutions, the paper's camera input); the default is chosen by measurement
  (``autosearch bench train``).
- The latents are joined with the last action and the elapsed time, then an MLP head
  gives the action distribution's parameters (actor) or the value (critic).

Observation groups (``toolkit.sim.observation``): ``lidar`` [N, beams], ``crops``
[N, C, S, S], ``state`` [N, 3 + G]. With ``obs_normalization`` the 1-D inputs (scan and state) are
normalised by running statistics before the encoders.

``RecurrentSearchModel`` puts a GRU or LSTM between the joined latents and the head, so
the policy can remember where it has been (rooms it searched, doors it went through)
beyond what its crops show. rsl-rl drives its hidden state: reset per env on episode
ends, saved per step for the update, which replays each rollout's trajectories from
the saved states.
"""

from __future__ import annotations

import copy

import torch
import torch.nn as nn
from rsl_rl.models import MLPModel
from rsl_rl.modules import RNN
from rsl_rl.utils import resolve_nn_activation
from tensordict import TensorDict

from toolkit.sim.observation import CROPS, LIDAR, STATE


class CircularConv1d(nn.Module):
    """A 1-D convolution with circular padding, computed as one dense matrix product.

    Same parameters and result as ``nn.Conv1d(c_in, c_out, k, stride, padding=k // 2,
    padding_mode="circular")`` followed by ``flatten(1)``, on flattened [N, c_in * L]
    inputs (channel-major). On a 36-beam scan PyTorch's convolution costs far more in
    per-call overhead than in arithmetic on a CPU; the circulant matrix (built from the
    kernel every call, a few thousand multiplies) turns it into one fast matmul.
    """

    def __init__(self, c_in: int, c_out: int, kernel: int, stride: int, length: int):
        super().__init__()
        self.c_in, self.c_out, self.length = c_in, c_out, length
        self.out_length = (length + 2 * (kernel // 2) - kernel) // stride + 1
        ref = nn.Conv1d(c_in, c_out, kernel, stride)  # PyTorch's initialisation
        self.weight = nn.Parameter(ref.weight.detach().clone())
        self.bias = nn.Parameter(ref.bias.detach().clone())
        pos = (torch.arange(self.out_length)[:, None] * stride + torch.arange(kernel)[None, :] - kernel // 2) % length
        onehot = torch.zeros(self.out_length, kernel, length)
        onehot.scatter_(2, pos[..., None], 1.0)
        self.register_buffer("onehot", onehot, persistent=False)

    @property
    def output_dim(self) -> int:
        return self.c_out * self.out_length

    def dense_weight(self) -> torch.Tensor:
        """[c_out * L_out, c_in * L]: entry (c o, i l) = sum_k w[c, i, k] [l = pos(o, k)]."""
        w = torch.einsum("cik,okl->coil", self.weight, self.onehot)
        return w.reshape(self.c_out * self.out_length, self.c_in * self.length)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        bias = self.bias.repeat_interleave(self.out_length)
        return torch.addmm(bias, x, self.dense_weight().t())


class LidarTrunk(nn.Module):
    """[N, beams] scan -> [N, dense] (conv k5 s2, conv k3 s2, both circular, dense)."""

    def __init__(self, beams: int, channels: tuple[int, int], dense: int, activation: str):
        super().__init__()
        c1, c2 = channels
        self.conv1 = CircularConv1d(1, c1, 5, 2, beams)
        self.conv2 = CircularConv1d(c1, c2, 3, 2, self.conv1.out_length)
        self.act = resolve_nn_activation(activation)
        self.dense = nn.Linear(self.conv2.output_dim, dense)
        self.output_dim = dense

    def forward(self, scan: torch.Tensor) -> torch.Tensor:
        x = self.act(self.conv1(scan))
        x = self.act(self.conv2(x))
        return self.act(self.dense(x))


class CropEncoder(nn.Module):
    """[N, C, S, S] crops -> [N, dense]: ``mlp`` flattens, ``cnn`` convolves first."""

    def __init__(self, channels: int, size: int, kind: str, dense: int, activation: str):
        super().__init__()
        act = resolve_nn_activation(activation)
        if kind == "mlp":
            self.net = nn.Sequential(nn.Flatten(), nn.Linear(channels * size * size, dense), act)
        elif kind == "cnn":
            conv = nn.Sequential(nn.Conv2d(channels, 16, 3, stride=2, padding=1), act,
                                 nn.Conv2d(16, 32, 3, stride=2, padding=1), act, nn.Flatten())
            with torch.no_grad():
                flat = conv(torch.zeros(1, channels, size, size)).shape[1]
            self.net = nn.Sequential(conv, nn.Linear(flat, dense), act)
        else:
            raise ValueError(f"unknown crop encoder {kind!r}: use mlp or cnn")
        self.output_dim = dense

    def forward(self, crops: torch.Tensor) -> torch.Tensor:
        return self.net(crops)


class SearchModel(MLPModel):
    """rsl-rl model: LiDAR trunk + crop encoder + state, then the MLP head.

    Args (beyond ``MLPModel``'s): ``lidar_channels``, ``lidar_dense``: the trunk;
    ``crop_encoder`` ("mlp" or "cnn", or "none" to ignore the crops), ``crop_dense``.
    """

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (256, 128),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
        lidar_channels: tuple[int, int] | list[int] = (16, 32),
        lidar_dense: int = 128,
        crop_encoder: str = "mlp",
        crop_dense: int = 128,
    ) -> None:
        groups = obs_groups[obs_set]
        missing = [g for g in (LIDAR, STATE) if g not in groups]
        if missing:
            raise ValueError(f"SearchModel needs observation groups {missing} in obs_groups[{obs_set!r}]")
        # Encoders are built first (MLPModel asks for the latent size) and registered
        # after its __init__, which starts the module afresh.
        self._beams = int(obs[LIDAR].shape[-1])
        lidar = LidarTrunk(self._beams, tuple(lidar_channels), lidar_dense, activation)
        self.use_crops = crop_encoder != "none" and CROPS in groups
        crops = None
        if self.use_crops:
            c, s = int(obs[CROPS].shape[1]), int(obs[CROPS].shape[2])
            crops = CropEncoder(c, s, crop_encoder, crop_dense, activation)
        crop_dim = crops.output_dim if crops is not None else 0
        self._features_dim = lidar.output_dim + crop_dim + int(obs[STATE].shape[-1])
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization,
                         distribution_cfg)
        self.lidar = lidar
        if crops is not None:
            self.crops = crops

    def _get_obs_dim(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str):
        """The normalised 1-D inputs: the scan and the state."""
        return [LIDAR, STATE], int(obs[LIDAR].shape[-1] + obs[STATE].shape[-1])

    def _get_latent_dim(self) -> int:
        return self._features_dim

    def get_latent(self, obs: TensorDict, masks=None, hidden_state=None) -> torch.Tensor:
        return self.features(obs)

    def features(self, obs: TensorDict) -> torch.Tensor:
        """[*B, features]: the LiDAR trunk's, the crop encoder's and the state, joined.
        ``obs`` has any batch shape: [N] when acting, [T, envs] when a feed-forward
        critic is updated beside a recurrent actor (rsl-rl unpads the trajectories)."""
        lead = obs.batch_size
        if len(lead) != 1:
            return self.features(obs.reshape(-1)).reshape(*lead, -1)
        flat = self.obs_normalizer(torch.cat([obs[LIDAR], obs[STATE]], dim=-1))
        parts = [self.lidar(flat[:, : self._beams])]
        if self.use_crops:
            parts.append(self.crops(obs[CROPS]))
        parts.append(flat[:, self._beams:])
        return torch.cat(parts, dim=-1)

    def input_weight(self) -> torch.Tensor:
        """[out, features]: the weights that read ``features``."""
        return self.mlp[0].weight

    def silence_last_inputs(self, n: int) -> None:
        """Zero the weights from the last ``n`` features (the end of ``state``): a warm
        start on data without the guide left them at their random start, and PPO
        then begins from the cloned policy unchanged, whatever those inputs hold."""
        with torch.no_grad():
            self.input_weight()[:, self._features_dim - n:] = 0.0

    def as_jit(self) -> nn.Module:
        return ExportModel(self)

    def as_onnx(self) -> nn.Module:
        return ExportModel(self)


class RecurrentSearchModel(SearchModel):
    """``SearchModel`` with a recurrent layer (GRU or LSTM) between the joined latents
    and the head.

    Args (beyond ``SearchModel``'s): ``rnn_type`` ("gru" or "lstm"), ``rnn_hidden_dim``,
    ``rnn_num_layers``.

    Acting (``masks`` None): ``obs`` is [N] and the hidden state of the last call is
    used and replaced. Updating: ``obs`` is [T, B] padded trajectories, ``masks`` [T, B]
    their valid steps and ``hidden_state`` the saved states at their starts; the result
    is unpadded to [T, envs, ...] (rsl-rl's recurrent storage layout).
    """

    is_recurrent: bool = True

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 rnn_type: str = "gru", rnn_hidden_dim: int = 128, rnn_num_layers: int = 1, **kwargs) -> None:
        if rnn_type not in ("gru", "lstm"):
            raise ValueError(f"unknown rnn_type {rnn_type!r}: use gru or lstm")
        self._rnn_dim = int(rnn_hidden_dim)  # the head's input (MLPModel asks before the RNN exists)
        super().__init__(obs, obs_groups, obs_set, output_dim, **kwargs)
        self.rnn = RNN(self._features_dim, rnn_hidden_dim, rnn_num_layers, rnn_type)

    def _get_latent_dim(self) -> int:
        return self._rnn_dim

    def get_latent(self, obs: TensorDict, masks=None, hidden_state=None) -> torch.Tensor:
        if masks is None:
            return self.rnn(self.features(obs)).squeeze(0)
        return self.rnn(self.features(obs), masks, hidden_state)

    def input_weight(self) -> torch.Tensor:
        return self.rnn.rnn.weight_ih_l0

    def reset(self, dones: torch.Tensor | None = None, hidden_state=None) -> None:
        self.rnn.reset(dones, hidden_state)

    def get_hidden_state(self):
        return self.rnn.hidden_state

    def detach_hidden_state(self, dones: torch.Tensor | None = None) -> None:
        self.rnn.detach_hidden_state(dones)

    def as_jit(self) -> nn.Module:
        return RecurrentExportModel(self)

    def as_onnx(self) -> nn.Module:
        return RecurrentExportModel(self)


class ExportModel(nn.Module):
    """The deterministic policy as a plain module: ``(lidar, crops, state) -> action``
    (continuous: the mean in [-1, 1]²; discrete: the action index as a float)."""

    def __init__(self, model: SearchModel):
        super().__init__()
        self.beams = model._beams
        self.obs_normalizer = copy.deepcopy(model.obs_normalizer)
        self.lidar = copy.deepcopy(model.lidar)
        self.use_crops = model.use_crops
        self.crops = copy.deepcopy(model.crops) if model.use_crops else nn.Identity()
        self.mlp = copy.deepcopy(model.mlp)
        self.head = model.distribution.as_deterministic_output_module() if model.distribution is not None \
            else nn.Identity()

    def features(self, lidar: torch.Tensor, crops: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        flat = self.obs_normalizer(torch.cat([lidar, state], dim=-1))
        parts = [self.lidar(flat[:, : self.beams])]
        if self.use_crops:
            parts.append(self.crops(crops))
        parts.append(flat[:, self.beams:])
        return torch.cat(parts, dim=-1)

    def forward(self, lidar: torch.Tensor, crops: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return self.head(self.mlp(self.features(lidar, crops, state)))


class RecurrentExportModel(ExportModel):
    """The deterministic recurrent policy as a plain module with its memory made
    explicit: ``(lidar, crops, state, memory) -> (action, memory)``, ``memory`` float32
    [layers, N, hidden] for a GRU and [2 * layers, N, hidden] (h over c) for an LSTM;
    zeros at an episode's start (``memory_shape``)."""

    def __init__(self, model: RecurrentSearchModel):
        super().__init__(model)
        self.rnn = copy.deepcopy(model.rnn.rnn)
        self.lstm = isinstance(self.rnn, nn.LSTM)

    def memory_shape(self, n: int) -> tuple[int, int, int]:
        return ((2 if self.lstm else 1) * self.rnn.num_layers, n, self.rnn.hidden_size)

    def forward(self, lidar: torch.Tensor, crops: torch.Tensor, state: torch.Tensor,
                memory: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.features(lidar, crops, state).unsqueeze(0)
        if self.lstm:
            h, c = memory.chunk(2, dim=0)
            x, (h, c) = self.rnn(x, (h.contiguous(), c.contiguous()))
            memory = torch.cat([h, c], dim=0)
        else:
            x, memory = self.rnn(x, memory)
        return self.head(self.mlp(x.squeeze(0))), memory
