"""Export a trained policy (ONNX or TorchScript) for use outside this toolkit.

The exported module takes the policy groups of ``toolkit.sim.observation``: ``lidar``
[N, beams], ``crops`` [N, 2K, S, S] and ``state`` [N, 3 + G] (float32 simulator values,
not a dataset's codes: ``observation.decode`` and ``observation.groups`` turn a stored
observation into them; a policy trained with a frontier guide takes its G values, which
the caller computes as ``toolkit.frontier.guide`` documents) and returns the deterministic
action: [N, 2] in [-1, 1]² (v = v_min + (a0 + 1) / 2 (v_max - v_min), w = a1 w_max) or
[N, 1] the index of a discrete action. A recurrent policy also takes and returns its
``memory`` (float32 [layers, N, hidden] for a GRU, [2 * layers, N, hidden] for an LSTM;
zeros at an episode's start); the caller keeps it between steps. The file's metadata
(ONNX) or a JSON sidecar (TorchScript) repeats this with the simulator settings.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import torch

from toolkit.rl.checkpoint import load_checkpoint
from toolkit.rl.env import observation_buffer
from toolkit.rl.method import build_actor, checkpoint_guide
from toolkit.rundir import atomic_path
from toolkit.settings import to_plain
from toolkit.sim.config import SimConfig
from toolkit.sim.observation import CROPS, LIDAR, STATE


#: Name of a recurrent policy's memory input (its output: ``memory_out``).
MEMORY = "memory"


def export_policy(checkpoint: str | os.PathLike, out: str | os.PathLike, fmt: str) -> dict:
    ckpt = load_checkpoint(checkpoint)
    sim = SimConfig.from_dict(ckpt["config"]["sim"])
    guide = checkpoint_guide(ckpt)
    obs = observation_buffer(sim, 1, guide_dim=guide.dim)
    actor = build_actor(ckpt, obs, 1 if sim.discrete_actions else 2)
    module = actor.as_onnx().eval()
    example = (obs[LIDAR], obs[CROPS], obs[STATE])
    inputs, outputs = [LIDAR, CROPS, STATE], ["action"]
    info = {"inputs": {k: list(obs[k].shape[1:]) for k in (LIDAR, CROPS, STATE)},
            "output": [1] if sim.discrete_actions else [2], "sim_config": sim.to_dict(),
            "checkpoint_iteration": int(ckpt["iter"]), "guide": to_plain(guide) if guide.enabled else None}
    if actor.is_recurrent:
        shape = module.memory_shape(1)
        example += (torch.zeros(shape),)
        inputs.append(MEMORY)
        outputs.append(MEMORY + "_out")
        info["memory"] = [shape[0], "batch", shape[2]]
    out = Path(out)
    with atomic_path(out) as tmp:
        if fmt == "onnx":
            axes = {k: {0: "batch"} for k in (LIDAR, CROPS, STATE, "action")}
            axes.update({k: {1: "batch"} for k in (MEMORY, MEMORY + "_out") if k in inputs + outputs})
            torch.onnx.export(module, example, str(tmp), input_names=inputs, output_names=outputs,
                              dynamic_axes=axes, opset_version=18, dynamo=False)
            import onnx

            model = onnx.load(str(tmp))
            entry = model.metadata_props.add()
            entry.key, entry.value = "autosearch", json.dumps(info)
            onnx.save(model, str(tmp))
        else:
            torch.jit.trace(module, example).save(str(tmp))
    if fmt == "torchscript":
        with atomic_path(out.with_suffix(out.suffix + ".json")) as tmp:
            tmp.write_text(json.dumps(info, indent=1))
    return info
