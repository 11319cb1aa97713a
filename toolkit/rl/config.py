"""``TrainConfig``: everything ``autosearch train`` runs, as typed settings loadable from
``data/configs/train_*.yaml``, saved resolved in the run folder, and turned into
rsl-rl's runner dict only at that boundary (``rsl_rl_config``)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from toolkit.errors import AutosearchError
from toolkit.frontier.guide import GuideConfig
from toolkit.memory import check_fits
from toolkit.rl.curriculum import CurriculumConfig
from toolkit.rl.selector_config import GROUPS as SELECTOR_GROUPS
from toolkit.rl.selector_config import critic_groups as selector_critic_groups
from toolkit.rl.selector_config import SelectorConfig, group_shapes
from toolkit.rollout.config import MAX_ENVS, read_yaml
from toolkit.settings import config_relative, from_mapping, merge, to_plain
from toolkit.sim import observation
from toolkit.sim.config import SimConfig

#: Activations rsl-rl builds (``rsl_rl.utils.resolve_nn_activation``), named here so a
#: config is checked without importing rsl-rl.
ACTIVATIONS = ("elu", "selu", "relu", "crelu", "lrelu", "tanh", "sigmoid", "softplus", "gelu", "swish", "mish",
               "identity")

#: The policy's observation crops: 16 x 16 cells of 0.5 m at scales 1 and 4 (8 m and
#: 32 m around the robot), chosen by measurement with ``bench train``.
POLICY_SIM = SimConfig(crop_size=16, crop_resolution=0.5, crop_scales=(1, 4))


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """rsl-rl PPO settings (see rsl_rl.algorithms.PPO)."""

    num_steps_per_env: int = 32
    """Steps each env takes per iteration (rollout length)."""
    num_learning_epochs: int = 2
    """Passes over each rollout."""
    num_mini_batches: int = 4
    """Mini-batches per pass."""
    learning_rate: float = 3e-4
    """Adam step size (start value with the adaptive schedule)."""
    schedule: str = "adaptive"
    """``adaptive`` (from the KL to desired_kl) or ``fixed``."""
    desired_kl: float = 0.01
    """Target KL of the adaptive schedule."""
    clip_param: float = 0.2
    """PPO ratio clipping."""
    gamma: float = 0.99
    """Discount per step (0.5 s)."""
    lam: float = 0.95
    """GAE lambda."""
    entropy_coef: float = 0.005
    """Entropy bonus (at the run's start, with ``entropy_coef_final``)."""
    entropy_coef_final: float | None = None
    """With a value, the entropy bonus falls linearly from ``entropy_coef`` to this
    over the run: by the wall time spent over ``time_limit_s`` where the run has one,
    else by the iterations done over ``iterations``. None: constant."""
    value_loss_coef: float = 1.0
    """Weight of the value loss."""
    max_grad_norm: float = 1.0
    """Gradient clipping."""

    def __post_init__(self) -> None:
        if self.schedule not in ("adaptive", "fixed"):
            raise AutosearchError(f"ppo.schedule {self.schedule!r}: use adaptive or fixed")
        for name in ("num_steps_per_env", "num_learning_epochs", "num_mini_batches"):
            if getattr(self, name) < 1:
                raise AutosearchError(f"ppo.{name} must be at least 1")
        if not 0 < self.gamma <= 1 or not 0 <= self.lam <= 1 or self.learning_rate <= 0:
            raise AutosearchError("ppo needs 0 < gamma <= 1, 0 <= lam <= 1 and a positive learning_rate")
        for name in ("clip_param", "desired_kl", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise AutosearchError(f"ppo.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("entropy_coef", "value_loss_coef"):
            if not getattr(self, name) >= 0:
                raise AutosearchError(f"ppo.{name} must be 0 or more, got {getattr(self, name)!r}")
        if self.entropy_coef_final is not None and not self.entropy_coef_final >= 0:
            raise AutosearchError(f"ppo.entropy_coef_final must be 0 or more (or left out: a constant bonus), got "
                                  f"{self.entropy_coef_final!r}")

    def entropy_at(self, progress: float) -> float:
        """The entropy bonus at ``progress`` (0 at the run's start, 1 at its end;
        clipped to [0, 1])."""
        if self.entropy_coef_final is None:
            return self.entropy_coef
        f = min(max(progress, 0.0), 1.0)
        return self.entropy_coef + f * (self.entropy_coef_final - self.entropy_coef)


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """The actor-critic (``toolkit.rl.models.SearchModel``)."""

    actions: str = "continuous"
    """``continuous`` (v, w) or ``discrete`` (RobLearn's 7 actions)."""
    distribution: str = "beta"
    """Continuous actions: ``beta`` (bounded, the default) or ``gaussian``."""
    init_std: float = 0.5
    """Gaussian: initial standard deviation in the policy's [-1, 1] range."""
    crop_encoder: str = "mlp"
    """``mlp``, ``cnn`` (the paper's camera input) or ``none``."""
    crop_dense: int = 64
    """Width of the crop encoder's output."""
    lidar_channels: tuple[int, int] = (8, 16)
    """Channels of the two 1-D convolutions over the scan."""
    lidar_dense: int = 64
    """Width of the LiDAR trunk's dense layer."""
    hidden_dims: tuple[int, ...] = (128, 128)
    """The head MLP of actor and critic."""
    activation: str = "elu"
    """Activation of every layer."""
    obs_normalization: bool = False
    """Normalise the scan and state by running statistics (from the dataset with a warm start)."""
    rnn: str = "none"
    """``gru`` or ``lstm``: a recurrent layer before the head (of the actor, and of the
    critic unless ``critic_rnn`` is false), a memory of the episode beyond the crops;
    ``none``: feed-forward."""
    rnn_hidden_dim: int = 128
    """Width of the recurrent layer's state."""
    critic_rnn: bool = True
    """With ``rnn``: the critic has the recurrent layer too; false: a feed-forward
    critic beside the recurrent actor, so the update runs one recurrent pass instead of
    two, and the loop runs faster (docs/results/2026-12-15-recurrent-policy.md).
    Ignored without ``rnn``."""

    def __post_init__(self) -> None:
        if self.actions not in ("continuous", "discrete"):
            raise AutosearchError(f"model.actions {self.actions!r}: use continuous or discrete")
        if self.distribution not in ("beta", "gaussian"):
            raise AutosearchError(f"model.distribution {self.distribution!r}: use beta or gaussian")
        if self.crop_encoder not in ("mlp", "cnn", "none"):
            raise AutosearchError(f"model.crop_encoder {self.crop_encoder!r}: use mlp, cnn or none")
        if self.rnn not in ("none", "gru", "lstm"):
            raise AutosearchError(f"model.rnn {self.rnn!r}: use none, gru or lstm")
        if self.activation not in ACTIVATIONS:
            raise AutosearchError(f"model.activation {self.activation!r}: use one of {', '.join(ACTIVATIONS)}")
        if not self.hidden_dims or min(self.hidden_dims) < 1:
            raise AutosearchError(f"model.hidden_dims {list(self.hidden_dims)}: give one or more layer widths, each at "
                                  "least 1")
        for name in ("crop_dense", "lidar_dense", "rnn_hidden_dim"):
            if getattr(self, name) < 1:
                raise AutosearchError(f"model.{name} must be at least 1, got {getattr(self, name)}")
        if min(self.lidar_channels) < 1:
            raise AutosearchError(f"model.lidar_channels {list(self.lidar_channels)}: each must be at least 1")
        if not self.init_std > 0:
            raise AutosearchError(f"model.init_std must be positive, got {self.init_std!r}")


@dataclasses.dataclass(frozen=True)
class WarmStartConfig:
    """Behaviour cloning on a rollout dataset before PPO (``--warm-start``)."""

    dataset: str | None = None
    """Dataset folder (``autosearch collect``); None: no warm start."""
    extra: tuple[str, ...] = ()
    """More dataset folders, trained on together with ``dataset``: e.g. DAgger rounds
    (``collect --method ppo --checkpoint RUN/checkpoints/bc.pt --expert camera-frontier``),
    where the target is the expert's action in place of the one taken."""
    epochs: int = 4
    """Passes over the dataset."""
    batch_size: int = 1024
    """Transitions per step."""
    learning_rate: float = 1e-3
    """Adam step size."""
    critic: bool = True
    """Also fit the critic to the dataset's discounted returns."""
    buffer_transitions: int = 65536
    """Shuffle buffer of the dataset reader."""
    seq_len: int = 64
    """Recurrent models: steps per training window (each begun from an empty memory)."""
    expert_decisions: int = 0
    """A learned frontier selector (``selector``): clone the planner's own choices
    online over this many decisions of every env (``toolkit.rl.selector_bc``), in place
    of a decision dataset (``collect --decisions``); 0: no online clone."""
    label_smoothing: float = 0.0
    """The selector's clone: the share of each target spread over all real candidates,
    so the clone stays unsure enough for PPO to try other choices (0: plain
    cross-entropy, a near-certain clone)."""

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 1 or self.learning_rate <= 0 or self.seq_len < 1:
            raise AutosearchError("warm_start needs epochs, batch_size and seq_len >= 1 and a positive learning_rate")
        if self.expert_decisions < 0 or not 0.0 <= self.label_smoothing < 1.0:
            raise AutosearchError("warm_start needs expert_decisions >= 0 and label_smoothing in [0, 1)")
        if self.extra and not self.dataset:
            raise AutosearchError("warm_start.extra needs warm_start.dataset: give the main dataset too")

    @property
    def enabled(self) -> bool:
        """A warm start is asked for (a dataset, or the selector's online clone)."""
        return bool(self.dataset or self.expert_decisions)

    @property
    def datasets(self) -> list[str]:
        """Every dataset of the warm start (none without one)."""
        return [self.dataset, *self.extra] if self.dataset else []


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """A PPO training run."""

    worlds: str = "data/worlds/procedural.h5"
    """Bank whose train split the curriculum uses."""
    subt_worlds: str | None = "data/worlds/subt.h5"
    """Bank of SubT layouts (the top level; mode ``paper``: its three worlds)."""
    envs: int = 1024
    """Environments stepped together."""
    iterations: int = 500
    """PPO iterations (each: ``ppo.num_steps_per_env`` steps of every env, then an update)."""
    seed: int = 0
    """Seed of the simulator, the curriculum, torch and the episode staggering."""
    reward_scale: float = 0.1
    """Factor on the reward (the paper's newly searched m² per second; -200 on collision)
    so values stay near 1 for PPO."""
    artifact_bonus: float = 0.0
    """Reward added per artifact found in a step (before ``reward_scale``, in the
    reward's units: 100 weighs an artifact like 50 m² searched in one 0.5 s step);
    0, the default, trains on area alone, as the paper did."""
    safety_stop: bool = False
    """Train behind the LiDAR safety stop (``toolkit.sim.safety``): the filter is part
    of the environment, and the policy keeps it when evaluated as ``ppo``."""
    stagger: bool = True
    """Begin the first episodes at random steps so envs do not finish together (those
    partial episodes are left out of episodes.csv and the curriculum)."""
    sim: SimConfig = POLICY_SIM
    """Robot, sensors, crops, episode length."""
    ppo: PPOConfig = dataclasses.field(default_factory=PPOConfig)
    """PPO settings."""
    model: ModelConfig = dataclasses.field(default_factory=ModelConfig)
    """The actor-critic."""
    curriculum: CurriculumConfig = dataclasses.field(default_factory=CurriculumConfig)
    """Which worlds each env runs on."""
    warm_start: WarmStartConfig = dataclasses.field(default_factory=WarmStartConfig)
    """Behaviour cloning before PPO."""
    guide: GuideConfig = dataclasses.field(default_factory=GuideConfig)
    """A frontier planner's way to its goal as four more ``state`` values
    (``toolkit.frontier.guide``); off by default."""
    selector: SelectorConfig = dataclasses.field(default_factory=SelectorConfig)
    """A learned frontier selector instead of the end-to-end policy: the policy chooses
    a planner's next waypoint among its candidates every ``selector.interval`` steps
    (``toolkit.rl.decisions``); ``model``'s crop, LiDAR and head settings and
    ``safety_stop`` do not apply (the planner's follower drives). Off by default."""
    checkpoint_every: int = 50
    """Write a checkpoint every this many iterations (and ``latest.pt`` each time)."""
    time_limit_s: float = 0.0
    """Stop (with a checkpoint) after this many seconds of training; 0: no limit."""

    def __post_init__(self) -> None:
        if self.envs < 1 or self.iterations < 0 or self.seed < 0 or self.checkpoint_every < 1:
            raise AutosearchError("train needs envs >= 1, iterations >= 0, seed >= 0 and checkpoint_every >= 1")
        if self.envs > MAX_ENVS:
            raise AutosearchError(f"envs {self.envs:,} (--envs) is over the limit of {MAX_ENVS:,} environments")
        batch = self.envs * self.ppo.num_steps_per_env
        if self.ppo.num_mini_batches > batch:
            raise AutosearchError(f"ppo.num_mini_batches ({self.ppo.num_mini_batches:,}) must not exceed the rollout's "
                                  f"{batch:,} transitions (envs x ppo.num_steps_per_env)")
        check_fits(self.rollout_bytes(), f"a rollout of {self.envs:,} envs x {self.ppo.num_steps_per_env:,} steps "
                   "(ppo.num_steps_per_env)", "lower ppo.num_steps_per_env or envs")
        if (self.model.actions == "discrete") != self.sim.discrete_actions:
            raise AutosearchError("model.actions 'discrete' needs sim.discrete_actions: true (and continuous needs "
                                  "false): set both")
        if self.sim.crop_size == 0 and self.model.crop_encoder != "none":
            raise AutosearchError("sim.crop_size is 0: set model.crop_encoder to none, or give crops")
        if self.reward_scale <= 0 or self.time_limit_s < 0:
            raise AutosearchError("reward_scale must be positive and time_limit_s non-negative")
        if self.model.rnn != "none" and self.ppo.num_mini_batches > self.envs:
            raise AutosearchError(f"ppo.num_mini_batches ({self.ppo.num_mini_batches}) must not exceed envs "
                                  f"({self.envs}) with a recurrent model: its update splits the envs into mini-batches")
        if self.model.rnn != "none" and self.warm_start.seq_len < 2:
            raise AutosearchError("warm_start.seq_len must be at least 2 with a recurrent model (steps per window)")
        if self.guide.enabled and self.sim.discrete_actions:
            raise AutosearchError("guide needs continuous actions (its planner drives (v, w)): set guide.method: none")
        if self.warm_start.expert_decisions and not self.selector.enabled:
            raise AutosearchError("warm_start.expert_decisions clones a selector's planner: set selector.method too")
        if self.selector.enabled and self.warm_start.dataset and self.warm_start.expert_decisions:
            raise AutosearchError("a selector clones its planner online (warm_start.expert_decisions) or from decision "
                                  "datasets (warm_start.dataset), not both: set warm_start.expert_decisions: 0 or "
                                  "remove the dataset")
        if self.selector.enabled and (self.guide.enabled or self.sim.discrete_actions or self.model.rnn != "none"):
            raise AutosearchError("selector: a planner drives (v, w) and the selector is feed-forward: set guide.method: "
                                  "none, sim.discrete_actions: false and model.rnn: none")
        if not self.artifact_bonus >= 0:
            raise AutosearchError(f"artifact_bonus must be 0 or more (reward per artifact found), got {self.artifact_bonus!r}")

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)

    def rollout_bytes(self) -> int:
        """About the bytes of PPO's rollout storage: actor and critic observations,
        actions, distribution parameters, values, returns and flags per transition."""
        shapes = (group_shapes(self.selector) if self.selector.enabled else
                  observation.group_shapes(self.sim, self.guide.dim))
        obs = sum(int(math.prod(shape)) for shape in shapes.values())
        return 4 * self.envs * self.ppo.num_steps_per_env * (2 * obs + 16)


#: Settings of a training config that name files (read beside the file, see
#: ``toolkit.settings.config_relative``).
PATH_KEYS = ("worlds", "subt_worlds", "warm_start.dataset", "warm_start.extra")


def load_train_config(path: str | Path | None, overrides: dict[str, Any] | None = None,
                      sets: dict[str, Any] | None = None) -> TrainConfig:
    """A TrainConfig from a YAML file (if given; its relative paths read beside it),
    ``sets`` (``--set KEY=VALUE``, nested) and top-level overrides (None values
    ignored); nested settings merge key by key."""
    data = config_relative(read_yaml(path, "training config"), path, PATH_KEYS) if path is not None else {}
    data = merge(merge(data, sets or {}, nulls=True), overrides or {})
    return from_mapping(TrainConfig, data, str(path) if path else "train settings")


def rsl_rl_config(cfg: TrainConfig) -> dict[str, Any]:
    """The rsl-rl runner dict (v5 layout) of ``cfg`` (a fresh dict: rsl-rl mutates it)."""
    m = cfg.model
    if m.actions == "discrete":
        dist = {"class_name": "toolkit.rl.distributions:CategoricalDistribution", "num_actions": 7}
    elif m.distribution == "beta":
        dist = {"class_name": "BetaDistribution", "action_range": (-1.0, 1.0)}
    else:
        dist = {"class_name": "GaussianDistribution", "init_std": m.init_std}
    model = {"class_name": "toolkit.rl.models:SearchModel", "hidden_dims": list(m.hidden_dims),
             "activation": m.activation, "obs_normalization": m.obs_normalization,
             "lidar_channels": list(m.lidar_channels), "lidar_dense": m.lidar_dense,
             "crop_encoder": m.crop_encoder, "crop_dense": m.crop_dense}
    feed_forward = dict(model)
    if m.rnn != "none":
        model.update(class_name="toolkit.rl.models:RecurrentSearchModel", rnn_type=m.rnn,
                     rnn_hidden_dim=m.rnn_hidden_dim)
    p = cfg.ppo
    groups = critic_groups = observation.policy_groups(cfg.sim)
    gamma = p.gamma
    if cfg.selector.enabled:
        sel = cfg.selector
        dist = {"class_name": "toolkit.rl.distributions:MaskedCategoricalDistribution",
                "num_candidates": sel.candidates}
        model = {"class_name": "toolkit.rl.selector:CandidateSelector", "dim": sel.dim, "heads": sel.heads,
                 "layers": sel.layers, "activation": m.activation, "obs_normalization": m.obs_normalization}
        feed_forward = model
        groups = SELECTOR_GROUPS
        critic_groups = selector_critic_groups(sel)
        gamma = p.gamma ** sel.interval  # a decision lasts interval steps
    return {
        "num_steps_per_env": p.num_steps_per_env,
        "save_interval": cfg.checkpoint_every,
        "obs_groups": {"actor": list(groups), "critic": list(critic_groups)},
        "algorithm": {"class_name": "PPO", "learning_rate": p.learning_rate, "num_learning_epochs": p.num_learning_epochs,
                      "num_mini_batches": p.num_mini_batches, "schedule": p.schedule, "desired_kl": p.desired_kl,
                      "clip_param": p.clip_param, "gamma": gamma, "lam": p.lam, "entropy_coef": p.entropy_coef,
                      "value_loss_coef": p.value_loss_coef, "max_grad_norm": p.max_grad_norm},
        "actor": {**model, "distribution_cfg": dist},
        "critic": dict(model) if m.critic_rnn else feed_forward,
    }
