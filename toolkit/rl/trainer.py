"""PPO training (rsl-rl's PPO, models and storage) over ``SearchVecEnv`` under a
curriculum: the one training loop, with episodes.csv, TensorBoard logs, atomic
checkpoints and resumption.

An iteration: every env takes ``num_steps_per_env`` steps with sampled actions (under
``torch.inference_mode``), returns are computed, PPO updates actor and critic. Time is
split into the simulator, inference (acting and storing) and the update.

Resumption restores parameters, optimiser, normalisers, curriculum levels and its
stream, counters and torch's random state; the envs restart their episodes (from a
seed derived from the run's seed and the iteration), so resuming one checkpoint twice
gives identical parameters.

Under torchrun each rank steps its own batch of envs (``toolkit.rl.distributed``);
rank 0 writes the run folder, and the counters (env-steps, episodes) are the job's.

Every checkpoint holds the state after a finished iteration, and only that: the state
is copied in memory when an iteration ends (its episodes.csv rows written), and a run
stopped inside an iteration (Ctrl-C, or a loss or parameter that is not finite) goes
back to that copy, writes it, and cuts episodes.csv to its rows, so the run continues
from it as from any checkpoint.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rsl_rl.algorithms import PPO

from toolkit.errors import AutosearchError
from toolkit.frontier.guide import FrontierGuide
from toolkit.rl import distributed
from toolkit.rl.checkpoint import LATEST, load_state, non_finite, save_checkpoint
from toolkit.rl.config import TrainConfig, rsl_rl_config
from toolkit.rl.curriculum import Curriculum, training_bank
from toolkit.rl.decision_env import DecisionVecEnv
from toolkit.rl.env import SearchVecEnv
from toolkit.rundir import truncate_episodes, write_episodes
from toolkit.sim.batch import BatchSim

#: Columns of a training run's episodes.csv (the data of the paper's Fig. 8).
TRAIN_COLUMNS = ("episode", "iteration", "env_steps", "wall_s", "world", "level", "search_speed", "search_rate",
                 "searched_m2", "coverage", "collision", "steps")


@dataclasses.dataclass
class IterationStats:
    """What one iteration reports (progress bars, logs, benchmarks)."""

    iteration: int
    env_steps: int
    episodes: int
    wall_s: float
    steps_per_s: float
    sim_s: float
    inference_s: float
    update_s: float
    search_speed: float
    """Mean A/T of the episodes finished in this iteration (NaN if none)."""
    search_rate: float
    """Mean search rate over the budget of those episodes (NaN if none)."""
    collisions: float
    """Fraction of them that ended in a collision (NaN if none)."""
    level: float
    """Mean curriculum level of the envs."""
    losses: dict[str, float]
    mean_reward: float = float("nan")
    """rsl-rl's ``Train/mean_reward``: mean return (the rewards PPO saw) of the last 100
    episodes that ended, staggered ones included (NaN before the first)."""
    mean_episode_length: float = float("nan")
    """rsl-rl's ``Train/mean_episode_length``: their mean length in steps."""
    parts: dict[str, float] = dataclasses.field(default_factory=dict)
    """Seconds of ``sim_s`` in each part of the env's step (``toolkit.rl.step_parts``)."""
    mean_std: float = float("nan")
    """rsl-rl's ``Policy/mean_std``: the mean spread of the action distribution."""


class Diverged(AutosearchError):
    """Training reached a loss or parameter that is not finite.

    Attributes:
        iteration: the iteration that produced it.
        what: what was not finite, in words.
        kept: the iteration of the state the run went back to (the last finite one).
    """

    def __init__(self, iteration: int, what: str, kept: int):
        self.iteration, self.what, self.kept = iteration, what, kept
        super().__init__(f"training diverged at iteration {iteration}: {what}; the run went back to iteration {kept}, "
                         "the last finite state")


class OutOfStep(AutosearchError):
    """The ranks of a torchrun job hold different parameters after an update."""


class Trainer:
    """A training run in folder ``run_dir`` (episodes.csv, checkpoints/, tb/).

    Args:
        cfg: the resolved settings.
        run_dir: the run folder (created by the caller, see ``toolkit.rl.run``).
        device: where the networks live (``cpu`` or ``cuda[:k]``; under torchrun ``cuda``
            is the local rank's GPU); the simulator stays on the CPU.
        resume: a checkpoint dict (``load_checkpoint``) to continue from.
        log: write episodes.csv, TensorBoard and checkpoints (False for benchmarks).
    """

    def __init__(self, cfg: TrainConfig, run_dir: Path | None, device: str = "cpu",
                 resume: dict[str, Any] | None = None, log: bool = True):
        self.cfg = cfg
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.log = log and run_dir is not None
        self.ranks = distributed.from_env()
        rank, self.world = (self.ranks.rank, self.ranks.world_size) if self.ranks else (0, 1)
        if self.ranks:
            device = distributed.device_for(self.ranks, device)
            distributed.join(self.ranks, device)
        self.log = self.log and rank == 0  # one rank writes the run folder
        self.device = device
        own = distributed.rank_state(resume, self.ranks) if resume else None
        counters = resume["infos"] if resume else {}
        self.iteration = int(resume["iter"]) if resume else 0
        self.env_steps = int(counters.get("env_steps", 0))
        self.episodes = int(counters.get("episodes", 0))
        self.wall_s = float(counters.get("wall_s", 0.0))
        # every rank and every resume point gets its own streams
        seed = int(np.random.SeedSequence([cfg.seed, rank, self.iteration]).generate_state(1, np.uint32)[0])
        torch.manual_seed(seed)
        self.bank = training_bank(cfg.worlds, cfg.subt_worlds, cfg.curriculum)
        self.curriculum = Curriculum(self.bank, cfg.curriculum, cfg.envs, cfg.seed + rank)
        if resume:
            self.curriculum.load_state(own["curriculum"])
        self.sim = BatchSim(self.bank, cfg.sim, num_envs=cfg.envs, seed=seed, reset_hook=self.curriculum)
        if cfg.selector.enabled:
            self.env = DecisionVecEnv(self.sim, cfg.selector, cfg.reward_scale, device, cfg={"train": cfg.to_dict()})
        else:
            guide = FrontierGuide(self.sim, cfg.guide) if cfg.guide.enabled else None
            self.env = SearchVecEnv(self.sim, cfg.reward_scale, device, cfg={"train": cfg.to_dict()},
                                    safety=cfg.safety_stop, artifact_bonus=cfg.artifact_bonus, guide=guide)
        if cfg.stagger:
            rng = np.random.default_rng(seed)
            every = self.env.sim_steps_per_step  # episodes begin on the decisions' clock
            self.sim.stagger(rng.integers(0, cfg.sim.max_steps // every, cfg.envs) * every)
            self.env.restart_observations()
        self.rl_cfg = rsl_rl_config(cfg)
        runner_cfg = copy.deepcopy(self.rl_cfg)
        runner_cfg["multi_gpu"] = self.ranks.rsl_rl() if self.ranks else None
        self.alg: PPO = PPO.construct_algorithm(self.env.get_observations(), self.env, runner_cfg, device)
        if resume:
            self.load_weights(resume, optimizer=True)
            torch.set_rng_state(own["torch_rng"])
        self._rank_states: list[dict] | None = None
        """Every rank's curriculum and random state when the last iteration ended (torchrun)."""
        if self.ranks:
            self.alg.broadcast_parameters()
            self._rank_states = self.ranks.gather(self._own_state())
        self.obs_shapes = {k: list(v.shape[1:]) for k, v in self.env.get_observations().items()}
        self._rows: list[dict] = []
        self._return = np.zeros(cfg.envs)
        self._length = np.zeros(cfg.envs, np.int64)
        self.recent: deque[tuple[float, int]] = deque(maxlen=100)
        """(return, length) of the last 100 episodes that ended, as rsl-rl's logger keeps them."""
        self.last_parts: dict[str, float] = {}
        """Seconds of the last rollout's env steps in each of their parts."""

    # --- state ---------------------------------------------------------------------------
    def load_weights(self, ckpt: dict[str, Any], optimizer: bool = False, critic: bool = True) -> None:
        """Parameters (and normalisers) from a checkpoint, checked shape by shape."""
        where = ckpt.get("path", "checkpoint")
        load_state(self.alg.actor, ckpt["actor_state_dict"], "actor", where)
        if critic and "critic_state_dict" in ckpt:
            load_state(self.alg.critic, ckpt["critic_state_dict"], "critic", where)
        if optimizer:  # a copy: the optimiser updates its state tensors in place
            self.alg.optimizer.load_state_dict(copy.deepcopy(ckpt["optimizer_state_dict"]))
            self.alg.learning_rate = float(ckpt["learning_rate"])
            for group in self.alg.optimizer.param_groups:
                group["lr"] = self.alg.learning_rate

    def payload(self) -> dict[str, Any]:
        return {
            "config": self.cfg.to_dict(), "rsl_rl": self.rl_cfg, "obs_shapes": self.obs_shapes,
            "actor_state_dict": self.alg.actor.state_dict(), "critic_state_dict": self.alg.critic.state_dict(),
            "optimizer_state_dict": self.alg.optimizer.state_dict(), "learning_rate": float(self.alg.learning_rate),
            "iter": self.iteration, "infos": {"env_steps": self.env_steps, "episodes": self.episodes, "wall_s": self.wall_s},
            "curriculum": self.curriculum.state(), "torch_rng": torch.get_rng_state(),
            **({"ranks": self._rank_states} if self.ranks else {}),
        }

    def _own_state(self) -> dict[str, Any]:
        return {"curriculum": self.curriculum.state(), "torch_rng": torch.get_rng_state()}

    def restore(self, payload: dict[str, Any]) -> None:
        """Go back to ``payload`` (a copy of ``payload()`` made when an iteration ended)."""
        self.load_weights(payload, optimizer=True)
        self.iteration = int(payload["iter"])
        counters = payload["infos"]
        self.env_steps, self.episodes, self.wall_s = (int(counters["env_steps"]), int(counters["episodes"]),
                                                      float(counters["wall_s"]))
        own = distributed.rank_state(payload, self.ranks)
        self.curriculum.load_state(own["curriculum"])
        torch.set_rng_state(own["torch_rng"])
        self._rank_states = payload.get("ranks")

    def check_finite(self, what: str, losses: dict[str, float] | None = None) -> str | None:
        """What of the losses and the actor's and critic's state is not finite, in
        words (None: all finite); ``what`` names the step that made them."""
        bad = sorted(k for k, v in (losses or {}).items() if not math.isfinite(v))
        if bad:
            return f"{what} gave a loss that is not finite ({', '.join(f'{k} {losses[k]}' for k in bad)})"
        for name, module in (("actor", self.alg.actor), ("critic", self.alg.critic)):
            tensors = non_finite(module.state_dict())
            if tensors:
                return f"{what} left the {name}'s {', '.join(tensors[:3])} not finite (NaN or infinity)"
        return None

    def save(self, name: str | None = None) -> Path | None:
        """``checkpoints/model_<iteration>.pt`` (or ``name``) and ``latest.pt``."""
        if not self.log:
            return None
        folder = self.run_dir / "checkpoints"
        folder.mkdir(exist_ok=True)
        payload = self.payload()
        path = save_checkpoint(folder / (name or f"model_{self.iteration:06d}.pt"), payload)
        save_checkpoint(folder / LATEST, payload)
        return path

    # --- the loop ------------------------------------------------------------------------
    def _record(self, records: list[dict]) -> None:
        """Curriculum updates and episodes.csv rows of finished episodes (numbered when
        the iteration ends, ``_end_iteration``)."""
        levels = self.curriculum.level.copy()
        self.curriculum.update(records)
        for r in records:
            if not r["full"]:
                continue  # a staggered first episode: shorter budget, left out
            self._rows.append({
                "episode": None, "iteration": self.iteration, "env_steps": self.env_steps,
                "wall_s": round(self.wall_s, 3), "world": self.bank[r["world"]].name, "level": int(levels[r["env"]]),
                "search_speed": r["search_speed"], "search_rate": r["search_rate"], "searched_m2": r["searched_m2"],
                "coverage": r["coverage"], "collision": r["collision"], "steps": r["steps"],
            })

    def collect(self) -> tuple[float, list[dict]]:
        """One rollout into PPO's storage, returns computed: (simulator seconds,
        records of the episodes that finished); the seconds of the step's parts in
        ``last_parts``."""
        env, alg = self.env, self.alg
        env.parts.take()  # what was summed before this rollout (resets, restarts)
        sim_s = 0.0
        done_records: list[dict] = []
        obs = env.get_observations()
        with torch.inference_mode():
            for _ in range(self.rl_cfg["num_steps_per_env"]):
                actions = alg.act(obs)
                ts = time.perf_counter()
                obs, rewards, dones, extras = env.step(actions.to("cpu"))
                sim_s += time.perf_counter() - ts
                alg.process_env_step(obs, rewards, dones, extras)
                self._count_returns(rewards, dones)
                self.env_steps += env.num_envs * env.sim_steps_per_step * self.world
                if env.finished:
                    done_records += env.finished
                    self._record(env.finished)
                    env.finished = []
            alg.compute_returns(obs)
        self.last_parts = env.parts.take()
        return sim_s, done_records

    def _count_returns(self, rewards: torch.Tensor, dones: torch.Tensor) -> None:
        self._return += rewards.cpu().numpy()
        self._length += 1
        ended = dones.cpu().numpy().astype(bool)
        if ended.any():
            self.recent.extend(zip(self._return[ended].tolist(), self._length[ended].tolist()))
            self._return[ended] = 0.0
            self._length[ended] = 0

    def progress(self) -> float:
        """How far the run is: the wall time spent over ``time_limit_s`` where it has
        one, else the iterations done over ``iterations`` (under torchrun rank 0's
        clock, which every rank holds after an iteration, so all ranks agree)."""
        if self.cfg.time_limit_s:
            return self.wall_s / self.cfg.time_limit_s
        return self.iteration / max(self.cfg.iterations, 1)

    def run_iteration(self) -> IterationStats:
        env, alg = self.env, self.alg
        alg.entropy_coef = self.cfg.ppo.entropy_at(self.progress())
        t0 = time.perf_counter()
        sim_s, done_records = self.collect()
        t1 = time.perf_counter()
        losses = alg.update()
        t2 = time.perf_counter()
        self.iteration += 1
        self.wall_s += t2 - t0
        full = [r for r in done_records if r["full"]]

        def mean(key: str) -> float:
            return float(np.mean([r[key] for r in full])) if full else float("nan")

        steps = self.rl_cfg["num_steps_per_env"] * env.num_envs * env.sim_steps_per_step * self.world
        return IterationStats(
            iteration=self.iteration, env_steps=self.env_steps, episodes=self.episodes, wall_s=self.wall_s,
            steps_per_s=steps / (t2 - t0), sim_s=sim_s, inference_s=t1 - t0 - sim_s, update_s=t2 - t1,
            search_speed=mean("search_speed"), search_rate=mean("search_rate"), collisions=mean("collision"),
            level=float(self.curriculum.level.mean()), losses=losses, parts=self.last_parts,
            mean_reward=float(np.mean([r for r, _ in self.recent])) if self.recent else float("nan"),
            mean_episode_length=float(np.mean([n for _, n in self.recent])) if self.recent else float("nan"),
            mean_std=float(alg.get_policy().output_std.detach().mean()))

    def train(self, iterations: int, on_iteration: Callable[[IterationStats], None] | None = None,
              writer=None) -> list[IterationStats]:
        """Run ``iterations`` iterations (or until ``time_limit_s``), appending to
        episodes.csv every iteration and checkpointing every ``checkpoint_every``. A
        Ctrl-C, or a loss or parameter that is not finite (``Diverged``), stops the run
        at the last finished iteration (see the module doc) and checkpoints it."""
        history = []
        csv_path = self.run_dir / "episodes.csv" if self.log else None
        target = self.iteration + iterations
        if self.log and not csv_path.exists():  # a run stopped in its first iteration is still a readable run
            write_episodes(csv_path, TRAIN_COLUMNS, [])
        finished = copy.deepcopy(self.payload())
        try:
            while self.iteration < target:
                stats = self.run_iteration()
                rows, problem, stop = self._end_iteration(stats.losses)
                if problem is not None:
                    diverged = self.iteration
                    self._stop_at(finished)
                    raise Diverged(diverged, problem, self.iteration)
                stats.episodes = self.episodes
                if self.log:
                    write_episodes(csv_path, TRAIN_COLUMNS, rows, append=True)
                finished = copy.deepcopy(self.payload())  # the iteration has ended, its rows are on disk
                history.append(stats)
                if self.log:
                    if writer is not None:
                        self.write_scalars(writer, stats)
                    if self.iteration % self.cfg.checkpoint_every == 0:
                        self.save()
                if on_iteration is not None:
                    on_iteration(stats)
                if stop:
                    break
        except KeyboardInterrupt:
            self._stop_at(finished)
            raise
        except OutOfStep:
            self._stop_at(finished)
            raise
        except RuntimeError as exc:  # under torchrun: another rank left inside a collective
            if not self.ranks:
                raise
            self._stop_at(finished)
            raise AutosearchError(f"rank {self.ranks.rank}: another rank of the job stopped "
                                  f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__}); the run went "
                                  f"back to iteration {self.iteration}, the last finished one") from None
        if history and self.iteration % self.cfg.checkpoint_every != 0:
            self.save()
        return history

    def _end_iteration(self, losses: dict[str, float]) -> tuple[list[dict], str | None, bool]:
        """The iteration's episodes.csv rows (numbered, every rank's), what is not finite
        (None: nothing) and whether to stop for the time limit; under torchrun shared
        by every rank (see ``toolkit.rl.distributed``)."""
        problem = self.check_finite("the update", losses)
        stop = bool(self.cfg.time_limit_s and self.wall_s >= self.cfg.time_limit_s)
        rows, self._rows = self._rows, []
        if self.ranks:
            every = self.ranks.gather({"rows": rows, "problem": problem, "stop": stop, "wall_s": self.wall_s,
                                       "state": self._own_state(),
                                       "digest": distributed.digest(self.alg.actor, self.alg.critic)})
            problem = "; ".join(f"rank {r}: {m['problem']}" for r, m in enumerate(every) if m["problem"]) or None
            if problem is None and len({m["digest"] for m in every}) > 1:
                raise OutOfStep(f"the ranks' parameters differ after iteration {self.iteration}: the job's ranks "
                                "must run the same torch, rsl-rl and settings on the same kind of device")
            stop = every[0]["stop"]  # rank 0's clock decides
            self.wall_s = every[0]["wall_s"]  # and stamps every rank's rows
            rows = [row for m in every for row in m["rows"]]
            self._rank_states = [m["state"] for m in every]
        for row in rows:
            row["episode"] = self.episodes
            self.episodes += 1
        return rows, problem, stop

    def _stop_at(self, finished: dict[str, Any]) -> None:
        """Go back to the state of the last finished iteration, checkpoint it and cut
        episodes.csv to its rows."""
        self.restore(finished)
        self._rows = []
        if self.log:
            self.save()
            truncate_episodes(self.run_dir / "episodes.csv", self.episodes)

    def write_scalars(self, writer, s: IterationStats) -> None:
        it = s.iteration
        for key, value in s.losses.items():
            writer.add_scalar(f"Loss/{key}", value, it)
        writer.add_scalar("Loss/learning_rate", self.alg.learning_rate, it)
        writer.add_scalar("Loss/entropy_coef", self.alg.entropy_coef, it)
        writer.add_scalar("Perf/steps_per_s", s.steps_per_s, it)
        for key in ("sim_s", "inference_s", "update_s"):
            writer.add_scalar(f"Perf/{key}", getattr(s, key), it)
        for name, seconds in s.parts.items():
            writer.add_scalar(f"Perf/{name}_s", seconds, it)
        # rsl-rl's own names, where its users (and their dashboards) look
        writer.add_scalar("Perf/total_fps", int(s.steps_per_s), it)
        writer.add_scalar("Perf/collection_time", s.sim_s + s.inference_s, it)
        writer.add_scalar("Perf/learning_time", s.update_s, it)
        writer.add_scalar("Policy/mean_std", s.mean_std, it)
        if self.recent:
            writer.add_scalar("Train/mean_reward", s.mean_reward, it)
            writer.add_scalar("Train/mean_episode_length", s.mean_episode_length, it)
        for key in ("search_speed", "search_rate", "collisions"):
            if np.isfinite(getattr(s, key)):
                writer.add_scalar(f"Episode/{key}", getattr(s, key), it)
        writer.add_scalar("Curriculum/mean_level", s.level, it)
        for k, count in enumerate(self.curriculum.histogram()):
            writer.add_scalar(f"Curriculum/level_{k}", int(count), it)
