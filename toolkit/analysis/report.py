"""``autosearch report``: one Markdown file with our numbers beside the paper's, every
metric per method x world x setting, the figures (written beside the report, linked)
and the provenance of every input.

Figures are written first and the report last, each file atomically, so a report never
links a figure that is missing; every output path is checked before any is written.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.analysis import artifacts as artifacts_mod
from toolkit.analysis import compare as compare_mod
from toolkit.analysis import fig7 as fig7_mod
from toolkit.analysis import fig8 as fig8_mod
from toolkit.analysis import sensitivity as sens_mod
from toolkit.analysis.bootstrap import LEVEL, RESAMPLES, SEED
from toolkit.analysis.figures import check_figure_out, save_figure
from toolkit.analysis.metrics import Summary, episode_metrics
from toolkit.analysis.paper import DRL_MAX_NOTE, PAPER, PAPER_BOUND, PAPER_WHERE
from toolkit.analysis.runs import AnalysisRun, load_run, run_provenance, short
from toolkit.analysis.tables import describe_setting, groups, label_keys, setting_label, sim_key, summary_rows
from toolkit.errors import AutosearchError
from toolkit.provenance import git_commit
from toolkit.rundir import atomic_path, check_output, read_run


def _f(x: float | None, digits: int = 2) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _ci(s: Summary, digits: int = 2) -> str:
    return f"{_f(s.mean, digits)} [{_f(s.lo, digits)}, {_f(s.hi, digits)}]"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def _load(paths: Sequence[str | os.PathLike]) -> tuple[list[AnalysisRun], list[AnalysisRun]]:
    if not paths:
        raise AutosearchError("report needs at least one run folder")
    evals, trains = [], []
    seen = set()
    for p in paths:
        key = Path(p).resolve()
        if key in seen:
            raise AutosearchError(f"run folder {str(p)!r} is given twice: give each run once")
        seen.add(key)
        kind = read_run(p).kind
        if kind not in ("eval", "train"):
            raise AutosearchError(f"{str(p)!r} is a run of kind {kind!r}: report takes evaluation and training runs")
        (evals if kind == "eval" else trains).append(load_run(p, kind, "report"))
    return evals, trains


def _by_setting(runs: Sequence[AnalysisRun], drop: Sequence[str] = ()) -> dict[str, list[AnalysisRun]]:
    out: dict[str, list[AnalysisRun]] = {}
    for r in runs:
        out.setdefault(sim_key(r.sim, drop), []).append(r)
    return out


def plan(evals: Sequence[AnalysisRun], trains: Sequence[AnalysisRun]) -> dict[str, Any]:
    """Which figures the report draws, from which runs."""
    frontier = [r for r in evals if r.method in fig7_mod.METHODS]
    p: dict[str, Any] = {}
    # Fig. 7 on the first setting that has both frontier methods (the paper's protocol
    # when given first).
    for rs in _by_setting(frontier).values():
        if {r.method for r in rs} == set(fig7_mod.METHODS):
            p["fig7"] = rs
            break
    # The LiDAR study: a setting (LiDAR aside) with both methods at two LiDARs or more.
    def lidar(r: AnalysisRun) -> tuple:
        return tuple(r.sim[k] for k in sens_mod.VARIED)

    for rs in _by_setting(frontier, sens_mod.VARIED).values():
        both = [x for x in {lidar(r) for r in rs} if {r.method for r in rs if lidar(r) == x} == set(fig7_mod.METHODS)]
        if len(both) >= 2:
            p["sensitivity"] = [r for r in rs if lidar(r) in both]
            break
    p["compare"] = [rs for rs in _by_setting(evals).values() if len({r.method for r in rs}) >= 2]
    # Artifacts found over time: every setting whose runs all scored artifacts on a world that has some.
    p["artifacts"] = [rs for rs in _by_setting(evals).values()
                      if all(_has_artifacts(r) for r in rs) and any(_artifact_total(r) > 0 for r in rs)]
    if trains:
        worlds = {w for t in trains for w in t.worlds}
        p["fig8"] = (list(trains), [r for r in frontier if worlds & set(r.worlds)])
    return p


def write_report(paths: Sequence[str | os.PathLike], out: str | os.PathLike, force: bool = False) -> list[Path]:
    """Write the report and its figures; return the files written (report last)."""
    out = Path(out)
    if out.suffix.lower() != ".md":
        raise AutosearchError(f"--out {str(out)!r} must name a .md file (its figures are written beside it)")
    check_output(out, force=force, folder=False, inputs=paths, what="report")
    evals, trains = _load(paths)
    p = plan(evals, trains)
    figs = {}
    for name in ("fig7", "sensitivity", "fig8"):
        if name in p:
            figs[name] = out.with_name(f"{out.stem}_{name}.png")
    for k in range(len(p["compare"])):
        figs[f"compare{k}"] = out.with_name(f"{out.stem}_compare{k}.png")
    for k in range(len(p["artifacts"])):
        figs[f"artifacts{k}"] = out.with_name(f"{out.stem}_artifacts{k}.png")
    for f in figs.values():
        check_figure_out(f, force, inputs=paths)

    written: list[Path] = []
    keys = label_keys([r.sim for r in evals + trains])
    lines = _head(evals, trains)
    all_groups = groups(evals)
    rows = summary_rows(all_groups)
    # Beside the paper: the setting of Fig. 7 (the paper's protocol when given), else all.
    ref = sim_key(p["fig7"][0].sim) if "fig7" in p else None
    lines += _paper_table([r for g, r in zip(all_groups, rows) if ref is None or sim_key(g.sim) == ref], trains,
                          setting_label(p["fig7"][0].sim, keys) if "fig7" in p else "")
    lines += _metrics_table(rows)
    if "fig7" in p:
        data = fig7_mod.fig7_data(p["fig7"])
        written += save_figure(fig7_mod.draw_fig7(data), figs["fig7"], fig7_mod.sidecar(data, p["fig7"], "speed"))
        lines += ["", "## Fig. 7: search speed vs alpha", "",
                  f"Runs: {', '.join(r.label for r in p['fig7'])} "
                  f"({setting_label(p['fig7'][0].sim, keys) or 'one setting'}). Dashed: the paper's means.", "",
                  f"![Fig. 7]({figs['fig7'].name})"]
    if "sensitivity" in p:
        cells = sens_mod.sensitivity_cells(p["sensitivity"])
        written += save_figure(sens_mod.draw_sensitivity(cells), figs["sensitivity"],
                               sens_mod.sidecar(cells, p["sensitivity"], "rate"))
        lines += sensitivity_section(cells, figs["sensitivity"].name)
    for k, rs in enumerate(p["compare"]):
        data = compare_mod.compare_data(rs)
        f = figs[f"compare{k}"]
        written += save_figure(compare_mod.draw_compare(data), f, compare_mod.sidecar(data, rs))
        lines += ["", f"## Head to head: {setting_label(rs[0].sim, keys) or 'all runs'}", "",
                  f"Runs: {', '.join(r.label for r in rs)}.", "", f"![Head to head]({f.name})"]
    for k, rs in enumerate(p["artifacts"]):
        data = artifacts_mod.artifact_data(rs)
        f = figs[f"artifacts{k}"]
        written += save_figure(artifacts_mod.draw_artifacts(data), f, artifacts_mod.sidecar(data, rs))
        lines += ["", f"## Artifacts found over time: {setting_label(rs[0].sim, keys) or 'all runs'}", "",
                  "The SubT Challenge's score: artifacts whose cells the camera searched, median and interquartile "
                  f"band per method. Runs: {', '.join(r.label for r in rs)}.", "", f"![Artifacts found]({f.name})"]
    if "fig8" in p:
        t, refs = p["fig8"]
        data = fig8_mod.fig8_data(t, refs, window=min(1000, max(len(r.run) for r in t)))
        written += save_figure(fig8_mod.draw_fig8(data), figs["fig8"], fig8_mod.sidecar(data, t, refs))
        lines += ["", "## Fig. 8: search speed during training", "",
                  f"Runs: {', '.join(r.label for r in t)}; references: "
                  f"{', '.join(r.label for r in refs) or 'none'}. {DRL_MAX_NOTE[0].upper()}{DRL_MAX_NOTE[1:]}.", "",
                  f"![Fig. 8]({figs['fig8'].name})"]
    lines += _provenance(evals + trains, keys)
    with atomic_path(out) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    written.append(out)
    return written


def _has_artifacts(r: AnalysisRun) -> bool:
    return "artifacts_found" in r.run.curves and "artifacts_total" in r.run.columns


def _artifact_total(r: AnalysisRun) -> int:
    return int(np.max(r.run.columns["artifacts_total"])) if len(r.run) else 0


def _head(evals, trains) -> list[str]:
    return [
        "# autosearch report", "",
        f"Generated by autosearch at commit {git_commit() or 'unknown'} from {len(evals)} evaluation and "
        f"{len(trains)} training run(s), listed with their SHA-256 under Provenance.", "",
        "Metrics (toolkit/analysis/metrics.py): **search speed** A/T is the paper's m²/s, T the episode's own "
        "duration (it rewards ending early: a robot that sees 20 m² and collides at 1 s scores 20 m²/s); "
        "**search rate** A(T_end)/T_budget with T_budget = max_steps · dt, where an episode that ends early keeps "
        "its area (equal to A/T for episodes that reach the time limit). The **physical bound** is "
        "(π r² + 2 r v T)/T (camera range r, top speed v): "
        f"{PAPER_BOUND:.2f} m²/s at the paper's 5 m, 0.6 m/s and 500 s. Intervals: percentile bootstrap of the mean, "
        f"{RESAMPLES:,} resamples, seed {SEED}, {LEVEL:.0%}. SubT worlds are SubT layouts with schematic interiors.",
    ]


#: Training episodes averaged for the DRL row, as the paper's "last 50k episodes".
LAST_TRAINING = 50_000


def _paper_table(rows: list[dict[str, Any]], trains, setting: str) -> list[str]:
    body = []
    for method, (mean, mx) in PAPER.items():
        mine = [r for r in rows if r["method"] == method]
        body.append([f"**{short(method)}, paper**", PAPER_WHERE[method], f"{mean:.2f}", f"{mx:.2f}", "–", "–"])
        for r in mine:
            where = r["world"]
            body.append([f"{short(method)}, ours", where, _ci(r["speed"]), _f(r["speed"].max), _ci(r["rate"]),
                         str(r["episodes"])])
        if method == "ppo":
            for t in trains:  # the paper's DRL figure is a training average: ours likewise
                m = episode_metrics(t.run.columns, t.sim, "train")
                m = m.select(np.argsort(m.episode, kind="stable")[-LAST_TRAINING:])
                ws = t.worlds
                body.append([f"{short(method)}, ours (training)", f"{t.label}: last {len(m):,} episodes, "
                             f"{', '.join(ws) if len(ws) <= 3 else f'{len(ws)} worlds'}", _ci(Summary.of(m.speed)), _f(float(m.speed.max())),
                             _ci(Summary.of(m.rate)), str(len(m))])
            if not mine and not trains:
                body.append([f"{short(method)}, ours", "no run of a trained policy given", "–", "–", "–", "–"])
    out = ["", "## Ours beside the paper", "",
           "Search speed A/T (the paper's metric) and search rate over the budget, m²/s; mean [95 % CI]"
           + (f"; our runs of the Fig. 7 setting ({setting}), every other setting in the next table." if setting
              else "."), ""]
    out += _table(["method", "world", "A/T mean", "A/T max", "rate mean", "episodes"], body)
    out += ["", f"Note: {DRL_MAX_NOTE}."]
    return out


def _metrics_table(rows: list[dict[str, Any]]) -> list[str]:
    body = []
    for r in rows:
        o = r["oracle"]
        body.append([r["world"], r["kind"] or "–", r["name"], str(r["episodes"]), _ci(r["speed"]), _f(r["speed"].max),
                     _f(r["speed"].std), _ci(r["rate"]), _f(r["rate"].max), _f(r["rate"].std), _f(r["coverage"], 3),
                     str(r["collided"]), _f(r["rate_bound"]),
                     "–" if o is None else f"{_f(o['ratio'])} [{_f(o['lo'])}, {_f(o['hi'])}]",
                     _artifacts(r)])
    out = ["", "## Every metric, per world and method", "",
           "A/T: the paper's search speed; rate: A(T_end)/T_budget; both m²/s, mean [95 % CI], max, standard "
           "deviation. Coverage: mean fraction of the reachable free area. Collided: episodes that ended in a "
           "collision. Bound: mean rate over the physical bound at T_budget. Oracle: mean rate over that of "
           "oracle-camera-frontier on the same world and setting (LiDAR aside), [95 % CI]. Artifacts: mean found "
           "by the episode's end [95 % CI] of the world's total (the SubT Challenge's score; – for runs without "
           "artifacts).", ""]
    out += _table(["world", "kind", "method", "episodes", "A/T mean", "A/T max", "A/T std", "rate mean", "rate max",
                   "rate std", "coverage", "collided", "bound", "oracle", "artifacts"], body)
    return out


def _artifacts(row: dict[str, Any]) -> str:
    s, total = row["artifacts"], row["artifacts_total"]
    return "–" if s.n == 0 or total == 0 else f"{_ci(s, 1)} of {total}"


def sensitivity_table(cells: list[dict[str, Any]]) -> list[str]:
    """Rows: world kinds, all worlds, then single worlds; columns: LiDAR ranges; cells:
    CFE/MFE ratio [CI] (CFE mean / MFE mean)."""
    lidars = list(dict.fromkeys((c["lidar_range"], c["lidar_beams"]) for c in cells))
    one_count = len({b for _, b in lidars}) == 1
    order = {"kind": 0, "all": 1, "world": 2}
    names = sorted(dict.fromkeys((c["level"], c["set"]) for c in cells), key=lambda x: order[x[0]])
    body = []
    for level, name in names:
        row = [f"**{name}**" if level != "world" else name]
        for lr, b in lidars:
            c = next((c for c in cells if c["set"] == name and (c["lidar_range"], c["lidar_beams"]) == (lr, b)), None)
            row.append("–" if c is None else f"{_f(c['ratio'])} [{_f(c['lo'])}, {_f(c['hi'])}] "
                                              f"({_f(c['cfe'].mean)} / {_f(c['mfe'].mean)})")
        body.append(row)
    return _table(["world set"] + [f"LiDAR {lr:g} m" + ("" if one_count else f", {b} beams") for lr, b in lidars],
                  body)


def sensitivity_section(cells: list[dict[str, Any]], fig_name: str) -> list[str]:
    n = {c["set"]: c["cfe"].n for c in cells}
    paired = all(c["paired"] for c in cells)
    out = ["", "## When does the camera frontier beat the map frontier?", "",
           "CFE/MFE ratio of the mean search rate A(T_end)/T_budget, [95 % CI] "
           f"({'paired' if paired else 'unpaired'} bootstrap, stratified by world), and (CFE mean / MFE mean, "
           f"m²/s). The paper: 2.38 / 1.01 = {sens_mod.PAPER_RATIO:.2f}. Episodes per method: "
           + ", ".join(f"{k} {v}" for k, v in n.items() if k in {c['set'] for c in cells if c['level'] != 'world'})
           + ".", ""]
    out += sensitivity_table(cells)
    out += ["", f"![CFE/MFE sensitivity]({fig_name})"]
    return out


def _provenance(runs: Sequence[AnalysisRun], keys: Sequence[str]) -> list[str]:
    body = []
    for r in runs:
        p = run_provenance(r)
        body.append([p["path"], p["kind"], short(p["method"]), describe_setting(r.sim, r.alpha, keys) or "–", str(p["episodes"]),
                     str(p["seed"]), str(p["git_commit"]), p["sha256"]["episodes.csv"], p["sha256"]["manifest.json"]])
    out = ["", "## Provenance", ""]
    out += _table(["run", "kind", "method", "setting", "episodes", "seed", "git commit", "SHA-256 episodes.csv",
                   "SHA-256 manifest.json"], body)
    return out

