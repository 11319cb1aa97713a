"""``ppo.entropy_coef_final``: the entropy bonus falls linearly over the run, by
iterations or by the wall time of a run with a time limit; without it, constant."""

import pytest

from tests.rl.conftest import tiny_config
from toolkit.errors import AutosearchError
from toolkit.rl.config import PPOConfig
from toolkit.rl.trainer import Trainer


def test_the_bonus_by_hand():
    p = PPOConfig(entropy_coef=0.03, entropy_coef_final=0.01)
    # 0.03 + f (0.01 - 0.03): f = 0 -> 0.03, 0.5 -> 0.02, 0.75 -> 0.015, past the end -> 0.01
    assert [round(p.entropy_at(f), 12) for f in (-0.2, 0.0, 0.5, 0.75, 1.0, 1.3)] == [0.03, 0.03, 0.02, 0.015,
                                                                                     0.01, 0.01]
    assert PPOConfig(entropy_coef=0.03).entropy_at(0.9) == 0.03
    with pytest.raises(AutosearchError, match="ppo.entropy_coef_final must be 0 or more"):
        PPOConfig(entropy_coef_final=-0.1)


def test_the_trainer_sets_the_bonus_of_each_iteration_by_iterations_or_by_wall_time(banks):
    cfg = tiny_config(banks, iterations=4, ppo=PPOConfig(num_steps_per_env=4, num_mini_batches=2, entropy_coef=0.1,
                                                         entropy_coef_final=0.0))
    trainer = Trainer(cfg, None, log=False)
    seen = []
    for _ in range(4):
        trainer.run_iteration()
        seen.append(trainer.alg.entropy_coef)
    assert seen == pytest.approx([0.1, 0.075, 0.05, 0.025])  # iterations 0..3 of 4 done when each began
    timed = Trainer(tiny_config(banks, iterations=4, time_limit_s=100.0, ppo=cfg.ppo), None, log=False)
    timed.wall_s = 60.0  # 60 of 100 s spent (the iteration count no longer counts)
    timed.run_iteration()
    assert timed.alg.entropy_coef == pytest.approx(0.04)
