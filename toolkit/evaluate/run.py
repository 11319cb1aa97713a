"""``eval_run``: one evaluation from its config to its run folder (every refusal, the
worlds, the episodes, the folder), the one entry that ``autosearch eval`` and
``autosearch reproduce`` call, as ``toolkit.rl.run.train_run`` is for training."""

from __future__ import annotations

import os
from collections.abc import Callable

from toolkit.errors import AutosearchError
from toolkit.evaluate.config import EvalConfig
from toolkit.evaluate.rundir import check_eval_out, write_run
from toolkit.evaluate.runner import EvalResult, run_eval
from toolkit.rundir import owned


def check_label(label: str | None) -> None:
    """Refuse a label that tables and figures could not show."""
    if label is not None and (not label.strip() or len(label) > 100 or not label.isprintable()):
        raise AutosearchError("--label must be 1 to 100 printable characters")


def eval_run(cfg: EvalConfig, out: str | os.PathLike, force: bool = False, label: str | None = None,
             argv: list[str] | None = None, on_plan: Callable[[int], None] | None = None,
             on_episode: Callable[[dict], None] | None = None) -> EvalResult:
    """Evaluate ``cfg`` into the run folder ``out`` (``force``: replace a run folder
    there; ``label``: what tables call the method). ``on_plan(episodes)`` is called
    once the worlds are loaded, ``on_episode(row)`` after each episode. The folder is
    written once every episode is done; ``KeyboardInterrupt`` is re-raised with a note
    saying that nothing was written."""
    check_label(label)
    check_eval_out(out, force, cfg)
    with owned(out, "run folder"):  # one writer: a second eval into it is refused at once
        check_eval_out(out, force, cfg)  # again, now that it is ours
        return _eval_into(cfg, out, force, label, argv, on_plan, on_episode)


def _eval_into(cfg: EvalConfig, out: str | os.PathLike, force: bool, label: str | None, argv: list[str] | None,
               on_plan: Callable[[int], None] | None, on_episode: Callable[[dict], None] | None) -> EvalResult:
    bank = cfg.load_worlds()
    if on_plan is not None:
        on_plan(len(cfg.shard_range(cfg.episodes * len(bank))))
    try:
        result = run_eval(cfg, bank, on_episode=on_episode)
        write_run(out, cfg, result, force, argv=argv, label=label)
    except KeyboardInterrupt as exc:
        exc.add_note(f"nothing was written: a run folder is written once all its episodes are done, and "
                     f"{str(out)!r} was left as it was")
        raise
    return result
