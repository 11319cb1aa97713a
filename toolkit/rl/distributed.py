"""Training on several processes under ``torchrun``: one simulator batch per rank, one
set of networks kept identical on every rank.

torchrun sets ``WORLD_SIZE``, ``RANK`` and ``LOCAL_RANK`` in each process; with
``WORLD_SIZE`` > 1 the trainer joins a process group, gloo on the CPU, NCCL on CUDA
(chosen by ``--device``), and rsl-rl's PPO averages the gradients over the ranks at every
mini-batch, so every rank takes the same optimiser step. What rsl-rl does not share, the
trainer shares once per iteration (``Ranks.gather``): the episodes that ended (rank 0
writes them all), whether to stop (a time limit is rank 0's clock; a non-finite loss on
any rank stops all), each rank's curriculum and random state (for the checkpoint, so a
resume gives every rank its own back), and a digest of the parameters, which must agree.
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import os
import signal
from typing import Any

import torch

from toolkit.errors import AutosearchError

#: How long a rank waits for the others in one collective: rank 0 alone runs the warm
#: start (behaviour cloning, minutes) while the others wait to receive its result.
TIMEOUT = datetime.timedelta(hours=2)


@dataclasses.dataclass(frozen=True)
class Ranks:
    """This process's place in a torchrun job of ``world_size`` processes."""

    rank: int
    local_rank: int
    world_size: int

    @property
    def lead(self) -> bool:
        """Rank 0: the one that writes the run folder and prints."""
        return self.rank == 0

    def rsl_rl(self) -> dict[str, int]:
        """rsl-rl's ``multi_gpu`` settings (it uses them for CPU ranks just as well)."""
        return {"global_rank": self.rank, "local_rank": self.local_rank, "world_size": self.world_size}

    def gather(self, obj: Any) -> list[Any]:
        """``obj`` of every rank, in rank order, on every rank."""
        out: list[Any] = [None] * self.world_size
        torch.distributed.all_gather_object(out, obj)
        return out


def from_env() -> Ranks | None:
    """The torchrun job this process belongs to (None: a single process)."""
    try:
        world = int(os.environ.get("WORLD_SIZE", "1"))
        rank, local = int(os.environ.get("RANK", "0")), int(os.environ.get("LOCAL_RANK", "0"))
    except ValueError:
        raise AutosearchError("WORLD_SIZE, RANK and LOCAL_RANK must be integers (torchrun sets them): unset them to "
                              "train in one process") from None
    if world <= 1:
        return None
    if not 0 <= rank < world or local < 0:
        raise AutosearchError(f"RANK {rank} (LOCAL_RANK {local}) does not fit WORLD_SIZE {world}: start the ranks "
                              "with torchrun")
    return Ranks(rank, local, world)


def device_for(ranks: Ranks, device: str) -> str:
    """The device of this rank: ``cpu``, or the GPU of its local rank (``cuda``)."""
    if device == "cpu":
        return device
    if device == "cuda":
        return f"cuda:{ranks.local_rank}"
    if device != f"cuda:{ranks.local_rank}":
        raise AutosearchError(f"--device {device} under torchrun: each rank takes the GPU of its local rank; give "
                              "--device cuda (or cpu)")
    return device


def join(ranks: Ranks, device: str) -> None:
    """Join the job's process group (gloo for CPU networks, NCCL for CUDA ones), once."""
    if torch.distributed.is_initialized():
        return
    cuda = device.startswith("cuda")
    if cuda:
        torch.cuda.set_device(int(device.split(":")[1]))
    torch.distributed.init_process_group(backend="nccl" if cuda else "gloo", rank=ranks.rank,
                                         world_size=ranks.world_size, timeout=TIMEOUT)
    # torchrun ends its workers with SIGTERM when one of them stops (a Ctrl-C reaches
    # them all as SIGINT): both stop a rank as a Ctrl-C does, at its last finished iteration
    signal.signal(signal.SIGTERM, signal.default_int_handler)


def digest(*modules: torch.nn.Module) -> str:
    """SHA-256 of the modules' state (parameters and buffers), to compare across ranks."""
    h = hashlib.sha256()
    for module in modules:
        for name, tensor in module.state_dict().items():
            h.update(name.encode())
            h.update(tensor.detach().cpu().numpy().tobytes())
    return h.hexdigest()


def rank_state(ckpt: dict[str, Any], ranks: Ranks | None) -> dict[str, Any]:
    """This rank's curriculum and random state in checkpoint ``ckpt``, which must come
    from a job of as many ranks."""
    saved = ckpt.get("ranks")
    had, has = len(saved) if saved else 1, ranks.world_size if ranks else 1
    if had != has:
        how = "in one process (without torchrun)" if had == 1 else f"under torchrun with {had} ranks in all"
        raise AutosearchError(f"{str(ckpt.get('path', 'the checkpoint'))!r} was trained by {had} rank(s) and this job "
                              f"has {has}: resume it {how}")
    return saved[ranks.rank] if saved else {"curriculum": ckpt["curriculum"], "torch_rng": ckpt["torch_rng"]}
