"""Export a trained policy (ONNX or TorchScript) for use outside this toolkit.

The file takes the observation as a Gymnasium env (``toolkit.gym_env``) returns it and
a dataset stores it, and returns the action the simulator takes, safety stop included
where the policy has one (``toolkit.rl.exported`` says how): feed it what the env gives,
step the env with what it returns. A policy trained behind the safety stop keeps it
(``safety=False`` drops it, on request only); ``safety=True`` adds it to another (as
``--method ppo-safe`` runs). The file says all this: ONNX in its ``doc_string`` and its
metadata ``autosearch`` (JSON), TorchScript in a JSON sidecar (``OUT.json``), with
the simulator settings.

The output is named for its format (``.onnx``, ``.pt``); a TorchScript file and its
sidecar are one output, checked and written together (``toolkit.rundir.atomic_files``),
and ``--force`` replaces only exports.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import torch

from toolkit.errors import AutosearchError
from toolkit.rl.checkpoint import is_torchscript, load_checkpoint
from toolkit.rl.env import observation_buffer
from toolkit.rl.exported import MEMORY, ObservationPolicy
from toolkit.rl.method import build_actor, checkpoint_guide
from toolkit.rl.selector_config import (CANDIDATES, DECISION, DECISION_FEATURES, MASK, checkpoint_selector,
                                        group_shapes)
from toolkit.rundir import atomic_files, check_output
from toolkit.settings import to_plain
from toolkit.sim import observation
from toolkit.sim.config import SimConfig
from toolkit.sim.safety import SafetyStop


#: The file name each format is written under.
SUFFIX = {"onnx": ".onnx", "torchscript": ".pt"}


def sidecar(out: str | os.PathLike) -> Path:
    """The JSON file beside a TorchScript export."""
    return Path(f"{out}.json")


def check_export_out(checkpoint: str | os.PathLike, out: str | os.PathLike, fmt: str, force: bool = False) -> list[Path]:
    """Every refusal for an export's files (``out``, and a TorchScript file's sidecar),
    before any work; returns them."""
    if fmt not in SUFFIX:
        raise AutosearchError(f"--format {fmt!r}: use onnx or torchscript")
    out = Path(out)
    if out.suffix != SUFFIX[fmt]:
        named = next((f for f, suffix in SUFFIX.items() if suffix == out.suffix), None)
        fix = f", or give --format {named}" if named else ""
        raise AutosearchError(f"--out {str(out)!r}: {fmt} exports are named *{SUFFIX[fmt]}: name it so{fix}")
    paths = [out, sidecar(out)] if fmt == "torchscript" else [out]
    kinds = {out: (_is_export, ""), sidecar(out): (_is_sidecar, f" (it is written beside {out.name})")}
    return [check_output(p, force=force, folder=False, inputs=[checkpoint], replaceable=kinds[p][0],
                         what="policy export", hint=kinds[p][1]) for p in paths]


def _is_export(path: Path) -> bool:
    """A file ``export-policy`` writes (what ``--force`` may replace)."""
    if path.suffix == SUFFIX["torchscript"]:
        return is_torchscript(path)
    try:
        import onnx

        model = onnx.load(str(path), load_external_data=False)
    except Exception:  # noqa: BLE001 - any file onnx cannot parse is not an export
        return False
    return any(entry.key == "autosearch" for entry in model.metadata_props)


def _is_sidecar(path: Path) -> bool:
    try:
        info = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(info, dict) and {"inputs", "output", "sim_config"} <= set(info)


def export_policy(checkpoint: str | os.PathLike, out: str | os.PathLike, fmt: str, safety: bool | None = None,
                  force: bool = False) -> dict:
    """Write the policy of ``checkpoint`` to ``out`` (``fmt`` onnx or torchscript) and
    return what the file records; ``safety`` None: the stop where it was trained with one;
    ``force``: replace an export there."""
    targets = check_export_out(checkpoint, out, fmt, force)
    ckpt = load_checkpoint(checkpoint)
    sim = SimConfig.from_dict(ckpt["config"]["sim"])
    selector = checkpoint_selector(ckpt)
    if selector.enabled:
        if safety:
            raise AutosearchError("a frontier selector chooses waypoints, its planner drives: it has no (v, w) for a "
                                  "safety stop to filter; leave out --safety-stop")
        return _export_selector(ckpt, selector, sim, targets, fmt)
    trained_safe = bool(ckpt["config"].get("safety_stop", False))
    safe = trained_safe if safety is None else safety
    if safe and sim.discrete_actions:
        raise AutosearchError("the safety stop filters (v, w): a policy of discrete actions has none to export; "
                              "leave out --safety-stop")
    guide = checkpoint_guide(ckpt)
    actor = build_actor(ckpt, observation_buffer(sim, 1, guide_dim=guide.dim), 1 if sim.discrete_actions else 2)
    module = ObservationPolicy(actor.as_onnx().eval(), sim, guide.enabled, SafetyStop(sim) if safe else None).eval()
    example = _example(module, sim, guide.dim)
    outputs = ["action"] + ([MEMORY + "_out"] if module.recurrent else [])
    info = _info(module, example, sim, ckpt, guide, safe, trained_safe)
    axes = {k: {1 if k == MEMORY else 0: "batch"} for k in module.names}
    axes.update({"action": {0: "batch"}, MEMORY + "_out": {1: "batch"}} if module.recurrent else
                {"action": {0: "batch"}})
    _write(module, example, module.names, outputs, axes, info, targets, fmt)
    return info


def _write(module, example, names, outputs, axes, info: dict, targets: list[Path], fmt: str) -> None:
    """``module`` traced on ``example`` into ``targets`` (ONNX with ``info`` in its
    metadata, or TorchScript with a JSON sidecar), all or nothing."""
    with atomic_files(targets) as tmps:
        tmp = tmps[targets[0]]
        if fmt == "onnx":
            torch.onnx.export(module, example, str(tmp), input_names=names, output_names=outputs,
                              dynamic_axes=axes, opset_version=18, dynamo=False)
            import onnx

            model = onnx.load(str(tmp))
            model.doc_string = info["doc"]
            entry = model.metadata_props.add()
            entry.key, entry.value = "autosearch", json.dumps(info)
            onnx.save(model, str(tmp))
        else:
            torch.jit.trace(module, example).save(str(tmp))
            tmps[targets[1]].write_text(json.dumps(info, indent=1))


def _example(module: ObservationPolicy, sim: SimConfig, guide_dim: int) -> tuple[torch.Tensor, ...]:
    """Zero inputs of batch 2 (a batch of 1 would let the tracer fold the batch axis)."""
    fields = observation.fields(sim, stored=True)
    shapes = {k: (f.shape, getattr(torch, f.dtype)) for k, f in fields.items()}
    shapes[observation.GUIDE] = ((guide_dim,), torch.float32)
    if module.recurrent:
        shapes[MEMORY] = (module.policy.memory_shape(2), torch.float32)
    return tuple(torch.zeros(shapes[k][0] if k == MEMORY else (2, *shapes[k][0]), dtype=shapes[k][1])
                 for k in module.names)


def _info(module: ObservationPolicy, example, sim: SimConfig, ckpt: dict, guide, safe: bool, trained_safe: bool) -> dict:
    inputs = {k: {"shape": ["batch", *x.shape[1:]] if k != MEMORY else [x.shape[0], "batch", x.shape[2]],
                  "dtype": str(x.dtype).removeprefix("torch.")} for k, x in zip(module.names, example)}
    action = ({"shape": ["batch"], "dtype": "int64", "meaning": "index of the discrete action (toolkit.sim.constants."
               "DISCRETE_ACTIONS)"} if sim.discrete_actions else
              {"shape": ["batch", 2], "dtype": "float32", "meaning": f"(v m/s, w rad/s), v in [{sim.v_min:g}, "
               f"{sim.v_max:g}], w in [-{sim.w_max:g}, {sim.w_max:g}]"})
    levels = observation.crop_levels(sim.crop_pooling)
    stop = ("the LiDAR safety stop is applied (the policy was trained behind it)" if safe and trained_safe else
            "the LiDAR safety stop is applied (added at export, as --method ppo-safe)" if safe else
            "no safety stop (dropped at export: the policy was trained behind one)" if trained_safe else
            "no safety stop")
    doc = (f"autosearch search policy (checkpoint iteration {int(ckpt['iter'])}). Inputs: the observation as the "
           f"Gymnasium env autosearch/Search-v0 returns it and datasets store it: "
           + ", ".join(f"{k} {v['dtype']} {v['shape']}" for k, v in inputs.items())
           + f"; map and searched are uint8 codes (value x {levels['map']} and x {levels['searched']}), the rest "
           "float32 as observed" + ("; guide: the frontier guide's values (toolkit.frontier.guide)" if guide.enabled
                                    else "") + ("; memory: zeros at an episode's start, then memory_out"
                                                if module.recurrent else "")
           + f". Output action: {action['meaning']}, what the env steps with; {stop}.")
    return {"inputs": inputs, "output": action, "crop_levels": levels, "safety_stop": safe,
            "trained_with_safety_stop": trained_safe, "sim_config": sim.to_dict(),
            "checkpoint_iteration": int(ckpt["iter"]), "guide": to_plain(guide) if guide.enabled else None,
            "memory": inputs[MEMORY]["shape"] if module.recurrent else None, "doc": doc}


def _export_selector(ckpt: dict, selector, sim: SimConfig, targets: list[Path], fmt: str) -> dict:
    """A frontier selector's export: ``(candidates [batch, K, F], candidate_mask [batch,
    K], decision [batch, G]) -> choice [batch, 1]`` (the index of the most likely real
    candidate, float), K any number of candidates."""
    from tensordict import TensorDict

    from toolkit.frontier.decision import candidate_features

    features = list(candidate_features(selector.far_utility))
    shapes = group_shapes(selector)
    obs = TensorDict({k: torch.zeros(2, *v) for k, v in shapes.items()}, batch_size=[2])
    obs[MASK][:, 0] = 1.0
    module = build_actor(ckpt, obs, 1).as_onnx().eval()
    names = [CANDIDATES, MASK, DECISION]
    example = tuple(obs[k] for k in names)
    inputs = {CANDIDATES: {"shape": ["batch", "candidates", len(features)], "dtype": "float32",
                           "features": features},
              MASK: {"shape": ["batch", "candidates"], "dtype": "float32", "meaning": "1 a real candidate, 0 padding"},
              DECISION: {"shape": ["batch", len(DECISION_FEATURES)], "dtype": "float32",
                         "features": list(DECISION_FEATURES)}}
    output = {"shape": ["batch", 1], "dtype": "float32", "meaning": "index of the chosen candidate"}
    doc = (f"autosearch frontier selector (checkpoint iteration {int(ckpt['iter'])}): chooses "
           f"{selector.method}'s next waypoint among its candidates (toolkit.frontier.decision): inputs "
           + ", ".join(f"{k} {v['shape']}" for k, v in inputs.items())
           + "; output the index of the chosen candidate, as a float.")
    info = {"inputs": inputs, "output": output, "selector": to_plain(selector), "sim_config": sim.to_dict(),
            "checkpoint_iteration": int(ckpt["iter"]), "doc": doc}
    axes = {CANDIDATES: {0: "batch", 1: "candidates"}, MASK: {0: "batch", 1: "candidates"}, DECISION: {0: "batch"},
            "choice": {0: "batch"}}
    _write(module, example, names, ["choice"], axes, info, targets, fmt)
    return info
