"""A training run folder, from ``autosearch train``:

- ``manifest.json``: format ``autosearch.run``, kind ``train``, the resolved config,
  command, provenance, SHA-256 of the world banks and the warm-start dataset, status
  (``running``, ``finished``, ``interrupted``) and counters;
- ``config.yaml``: the resolved TrainConfig (load it with ``--config`` to rerun; a
  setting added since it was written takes today's default there, while ``--resume``
  and the checkpoints keep the old value: add ``guide.clearance: 0.02`` to rerun a
  guided run from before that setting);
- ``episodes.csv``: one row per finished training episode (``trainer.TRAIN_COLUMNS``);
- ``checkpoints/``: ``model_<iteration>.pt`` every ``checkpoint_every`` iterations and
  ``latest.pt``; ``bc.pt`` after a warm start;
- ``bc.csv``: the behaviour-cloning loss per batch (with a warm start);
- ``tb/``: TensorBoard logs.

The run folder has one writer (``toolkit.rundir.owned``): a second ``train`` (or
``--resume``) into it is refused at once. A new run is written in place (a killed run
can be resumed). Replacing an existing run (``force``) builds the new one under a
temporary name and swaps it in only when it finishes: if it is interrupted or fails,
it is discarded and the old run stays (``toolkit.rundir.building``).
"""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from toolkit.errors import AutosearchError
from toolkit.frontier.guide import saved_guide
from toolkit.provenance import file_sha256, provenance
from toolkit.rl import distributed
from toolkit.rl.checkpoint import LATEST, load_checkpoint
from toolkit.rl.config import TrainConfig
from toolkit.rundir import (EPISODES, Build, atomic_path, building, check_output, is_run, owned, read_run,
                            truncate_episodes, write_manifest)
from toolkit.settings import from_mapping


@dataclasses.dataclass
class TrainOutcome:
    path: Path
    iterations: int
    env_steps: int
    episodes: int
    wall_s: float
    status: str
    bc: Any = None


def _inputs(cfg: TrainConfig) -> list[str | None]:
    return [cfg.worlds, cfg.subt_worlds, *cfg.warm_start.datasets]


def _manifest(cfg: TrainConfig, status: str, trainer, argv, extra: dict | None = None) -> dict[str, Any]:
    inputs = {p: file_sha256(p) for p in (cfg.worlds, cfg.subt_worlds) if p}
    m = {"kind": "train", "config": cfg.to_dict(), "command": list(argv if argv is not None else sys.argv),
         "seed": cfg.seed, **provenance(), "world_banks_sha256": inputs, "status": status}
    if cfg.warm_start.dataset:
        from toolkit.dataset.files import locate

        m["warm_start_dataset_sha256"] = file_sha256(locate(cfg.warm_start.dataset).main)
        if cfg.warm_start.extra:
            m["warm_start_extra_sha256"] = [file_sha256(locate(d).main) for d in cfg.warm_start.extra]
    if trainer is not None:
        m.update(iterations=trainer.iteration, env_steps=trainer.env_steps, episodes=trainer.episodes,
                 wall_s=round(trainer.wall_s, 3), levels=[lv.name for lv in trainer.curriculum.levels])
    return {**m, **(extra or {})}


def resume_config(run: str | os.PathLike, iterations: int | None = None,
                  time_limit_s: float | None = None) -> tuple[TrainConfig, dict]:
    """The config and latest checkpoint of run folder ``run`` (``iterations``,
    ``time_limit_s``: new totals to reach)."""
    r = read_run(run)
    if r.kind != "train":
        raise AutosearchError(f"{str(run)!r} is a run of kind {r.kind!r}, not a training run: give a folder written "
                              "by 'autosearch train'")
    ckpt = load_checkpoint(Path(run) / "checkpoints" / LATEST)
    distributed.rank_state(ckpt, distributed.from_env())  # resumed by as many ranks as trained it
    saved = _settings(ckpt["config"], f"{ckpt['path']} config")
    own = _settings(r.manifest.get("config"), f"{run} manifest config", strict=False)
    if own is not None and _totals_aside(own) != _totals_aside(saved):
        a, b = _totals_aside(own), _totals_aside(saved)
        keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        raise AutosearchError(f"{ckpt['path']!r} is not this run's checkpoint: its settings differ from the run's "
                              f"manifest ({', '.join(keys)}): put back the run's own latest.pt (or copy one of its "
                              "checkpoints/model_*.pt there)")
    data = saved.to_dict()
    if iterations is not None:
        data["iterations"] = iterations
    if time_limit_s is not None:
        data["time_limit_s"] = time_limit_s
    return from_mapping(TrainConfig, data, f"{run} config"), ckpt


def _settings(data: Any, where: str, strict: bool = True) -> TrainConfig | None:
    """A saved config as a TrainConfig, a setting added since taking its old value
    (``strict`` False: None where it cannot be read, e.g. a manifest of an old run)."""
    if not isinstance(data, dict):
        if strict:
            raise AutosearchError(f"{where} is not a mapping of settings")
        return None
    data = dict(data)
    if isinstance(data.get("guide"), dict):  # trained before a guide setting existed: its old value
        data["guide"] = saved_guide(data["guide"])
    try:
        return from_mapping(TrainConfig, data, where)
    except AutosearchError:
        if strict:
            raise
        return None


def _totals_aside(cfg: TrainConfig) -> dict[str, Any]:
    """The settings that make a run what it is: all but the totals ``--resume`` may change."""
    return {k: v for k, v in cfg.to_dict().items() if k not in ("iterations", "time_limit_s")}


def check_train_out(cfg: TrainConfig, out: str | os.PathLike, force: bool) -> Path:
    """Every refusal for a new run's ``--out`` and its warm start, before any work."""
    path = check_output(out, force=force, inputs=_inputs(cfg), replaceable=is_run, what="run folder")
    if cfg.warm_start.dataset:
        from toolkit.rl.bc import check_guide, check_steps, check_valid

        check_valid(cfg.warm_start.datasets)
        if cfg.selector.enabled:
            from toolkit.rl.selector_bc import check_datasets

            check_datasets(cfg.warm_start.datasets, cfg.selector, cfg.sim)
        else:
            check_steps(cfg.warm_start.datasets)
            check_guide(cfg.warm_start.datasets, cfg.guide, cfg.model.obs_normalization)
    return path


def train_run(cfg: TrainConfig, out: str | os.PathLike, force: bool = False, resume: dict | None = None,
              device: str = "cpu", argv: list[str] | None = None,
              on_iteration: Callable | None = None, on_bc: Callable | None = None,
              on_start: Callable[[], Any] | None = None) -> TrainOutcome:
    """Train ``cfg`` into the run folder ``out`` (or continue ``resume``, the latest
    checkpoint of the run at ``out``), holding it for the run's life. ``on_start()`` is
    called once every refusal has passed, before any work."""
    from toolkit.rl.trainer import Trainer

    ranks = distributed.from_env()
    if ranks is not None and not ranks.lead:  # only rank 0 writes the run folder
        trainer = Trainer(cfg, None, device=device, resume=resume, log=False)
        if resume is None and cfg.warm_start.enabled:
            warm_start(trainer, cfg, None)
        try:
            trainer.train(max(cfg.iterations - trainer.iteration, 0), on_iteration=on_iteration)
        except KeyboardInterrupt as exc:
            exc.add_note(f"rank {ranks.rank} stopped; rank 0 keeps the run folder")
            raise
        return TrainOutcome(Path(out), trainer.iteration, trainer.env_steps, trainer.episodes, trainer.wall_s,
                            "finished")
    out = Path(out)
    if resume is None:
        check_train_out(cfg, out, force)
    with owned(out, "run folder"):
        if resume is None:  # again, now that it is ours: another command may have written it meanwhile
            check_output(out, force=force, inputs=_inputs(cfg), replaceable=is_run, what="run folder")
        else:
            _check_unchanged(resume)
        if on_start is not None:
            on_start()
        with building(out, in_place=resume is not None) as build:
            return _train_into(build, cfg, resume, device, argv, on_iteration, on_bc)


def _check_unchanged(resume: dict) -> None:
    """Refuse a resume whose checkpoint was replaced while the run folder was not ours."""
    now = load_checkpoint(resume["path"])
    if (now["iter"], now["infos"]) != (resume["iter"], resume["infos"]):
        raise AutosearchError(f"{resume['path']!r} changed since it was read (another command trained the run on): "
                              "run the command again")


def _train_into(build: Build, cfg: TrainConfig, resume: dict | None, device: str, argv, on_iteration,
                on_bc) -> TrainOutcome:
    """The run in ``build.folder``; ``build.keep()`` once it has something to keep: a
    new run a checkpoint, a replacement only a finished run."""
    from torch.utils.tensorboard import SummaryWriter

    from toolkit.rl.trainer import Diverged, Trainer

    folder, out = build.folder, build.path
    if resume is not None:
        truncate_episodes(folder / EPISODES, int(resume["infos"]["episodes"]))
    trainer = Trainer(cfg, folder, device=device, resume=resume)
    write_manifest(folder, _manifest(cfg, "running", trainer, argv))
    with atomic_path(folder / "config.yaml") as tmp:
        tmp.write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    bc = None
    if resume is None and cfg.warm_start.enabled:
        bc = warm_start(trainer, cfg, folder, on_bc)
    # a resumed run drops the events logged after its checkpoint (steps > iteration):
    # the checkpoint's own iteration stays
    writer = SummaryWriter(log_dir=str(folder / "tb"), purge_step=trainer.iteration + 1 if resume else None)
    status = "interrupted"
    try:
        trainer.train(max(cfg.iterations - trainer.iteration, 0), on_iteration=on_iteration, writer=writer)
        status = "finished"
    except Diverged as exc:
        status = "diverged"
        kept = (f"the new run was discarded and {str(out)!r} left as it was" if build.replacing else
                f"the run stopped there, {str(out / 'checkpoints' / LATEST)!r} holds iteration {exc.kept}, the last "
                "finite state")
        raise AutosearchError(f"training diverged at iteration {exc.iteration}: {exc.what}; {kept}: train again "
                              "with a lower ppo.learning_rate or ppo.max_grad_norm") from None
    except KeyboardInterrupt as exc:
        exc.add_note(f"{str(out)!r} was left as it was; the new run was discarded (run it again to replace the run)"
                     if build.replacing else
                     f"{str(out / 'checkpoints' / LATEST)!r} holds iteration {trainer.iteration}, the last one "
                     f"finished: continue with 'autosearch train --resume {out}'")
        raise
    finally:
        writer.close()
        write_manifest(folder, _manifest(cfg, status, trainer, argv))
        if status == "finished" or not build.replacing and (folder / "checkpoints" / LATEST).exists():
            build.keep()
    return TrainOutcome(out, trainer.iteration, trainer.env_steps, trainer.episodes, trainer.wall_s, status, bc)


def warm_start(trainer, cfg: TrainConfig, folder: Path | None, on_bc: Callable | None = None):
    """Behaviour cloning into the trainer's actor and critic; writes bc.csv and
    checkpoints/bc.pt (into ``folder``; None: nothing, a rank other than 0).

    Under torchrun every rank clones, from the same dataset and seed: rsl-rl's
    observation normalisers reduce their statistics over the ranks at every batch, so
    every rank must take the same batches; rank 0's result is then sent to all."""
    from toolkit.rl.bc import behaviour_clone
    from toolkit.rundir import write_episodes

    w = cfg.warm_start
    if cfg.selector.enabled and w.dataset:
        from toolkit.rl.selector_bc import clone_datasets

        result = clone_datasets(trainer, w.datasets, w.epochs, w.batch_size, w.learning_rate, w.critic, cfg.seed,
                                w.label_smoothing, cfg.reward_scale)
    elif cfg.selector.enabled:
        from toolkit.rl.selector_bc import clone_planner

        result = clone_planner(trainer, w.expert_decisions, w.epochs, w.batch_size, w.learning_rate, w.critic,
                               cfg.seed, w.label_smoothing)
    else:
        result = behaviour_clone(trainer.alg.actor, trainer.alg.critic, w.datasets, cfg.sim, w.epochs, w.batch_size,
                                 w.learning_rate, w.critic, cfg.ppo.gamma, cfg.reward_scale, seed=cfg.seed,
                                 buffer_transitions=w.buffer_transitions, normalize=cfg.model.obs_normalization,
                                 seq_len=w.seq_len, on_batch=on_bc, guide=cfg.guide)
    if folder is not None:
        write_episodes(folder / "bc.csv", ("batch", "actor_loss"),
                       [{"batch": k, "actor_loss": v} for k, v in enumerate(result.batch_actor_loss)])
    trainer.wall_s += result.seconds  # the warm start is training time (time_limit_s covers both)
    problem = trainer.check_finite("the warm start", {"actor": result.actor_loss[-1]} if result.actor_loss else None)
    if problem is not None:
        raise AutosearchError(f"{problem}: lower warm_start.learning_rate, or check the dataset with 'autosearch "
                              "dataset validate'")
    trainer.save("bc.pt")
    if trainer.ranks:
        trainer.alg.broadcast_parameters()  # rank 0's clone, should the ranks' differ in the last bit
    return result
