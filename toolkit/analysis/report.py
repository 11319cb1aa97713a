"""``autosearch report``: one Markdown file with our numbers beside the paper's, every
metric per method x world x setting, the figures (written beside the report, linked)
and the provenance of every input.

The report and its figures are written together or not at all
(``toolkit.rundir.atomic_files``): a report never links a missing figure, and a failing
``--force`` leaves the old report and its figures as they were. Every output path is
checked before any work.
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
from toolkit.analysis.figures import check_figure_out, figure_paths, sentence, write_figure
from toolkit.analysis.comparable import describe_worlds, differences
from toolkit.analysis.metrics import Summary, budget_s, episode_metrics
from toolkit.analysis.pairing import pair_episodes
from toolkit.analysis.paper import DRL_MAX_NOTE, PAPER, PAPER_BOUND, PAPER_WHERE, PAPER_WORLD, protocol_differences
from toolkit.analysis.runs import AnalysisRun, load_run, run_provenance, short, world_kinds
from toolkit.analysis.tables import (Group, alpha_label, describe_setting, groups, label_keys, paired_ratio,
                                     setting_label, sim_key, summary_rows)
from toolkit.methods import get_method, method_names
from toolkit.errors import AutosearchError
from toolkit.provenance import git_commit
from toolkit.rundir import atomic_files, check_output, read_run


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
    # Fig. 7 on a setting that has both frontier methods: the paper's world and protocol
    # where given, else the first.
    both = [rs for rs in _by_setting(frontier).values() if {r.method for r in rs} == set(fig7_mod.METHODS)]
    if both:
        p["fig7"] = next((rs for rs in both if all(r.worlds == [PAPER_WORLD] and not protocol_differences(r.sim)
                                                   for r in rs)), both[0])
    # The LiDAR study: a setting (LiDAR aside) with both methods at two LiDARs or more.
    def lidar(r: AnalysisRun) -> tuple:
        return tuple(r.sim[k] for k in sens_mod.VARIED)

    for rs in _by_setting(frontier, sens_mod.VARIED).values():
        both = [x for x in {lidar(r) for r in rs} if {r.method for r in rs if lidar(r) == x} == set(fig7_mod.METHODS)]
        if len(both) >= 2:
            p["sensitivity"] = [r for r in rs if lidar(r) in both]
            break
    # Head to head: every setting with two methods or more, of the runs with curves.
    curved = [r for r in evals if "searched_m2" in r.run.curves]
    p["compare"] = [rs for rs in _by_setting(curved).values() if len({r.method for r in rs}) >= 2]
    p["no_curves"] = [r for r in evals if r not in curved]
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

    # Every figure and the report in one set: all written, or none (a failing --force keeps the old report whole).
    targets = [f for fig in figs.values() for f in figure_paths(fig)] + [out]
    with atomic_files(targets) as tmp:
        keys = label_keys([r.sim for r in evals + trains])
        lines = _head(evals, trains) + _comparability(evals + trains)
        all_groups = groups(evals)
        rows = summary_rows(all_groups)
        lines += _paper_table(all_groups, rows, evals, trains, keys)
        lines += _metrics_table(rows)
        lines += _paired_section(evals, keys)
        figure_lines, written = _figures(p, figs, keys, tmp)
        lines += figure_lines
        lines += _provenance(evals + trains, keys)
        tmp[out].write_text("\n".join(lines) + "\n")
    written.append(out)
    return written


def _figures(p: dict[str, Any], figs: dict[str, Path], keys: Sequence[str],
             tmp: dict[Path, Path]) -> tuple[list[str], list[Path]]:
    """Draw the planned figures into their temporaries ``tmp``; return the report's
    sections that link them and the figure files."""
    lines: list[str] = []
    written: list[Path] = []
    if "fig7" in p:
        data = fig7_mod.fig7_data(p["fig7"])
        written += write_figure(fig7_mod.draw_fig7(data), figs["fig7"], fig7_mod.sidecar(data, p["fig7"], "speed"), tmp)
        dashed = ("Dashed: the paper's means." if data["paper"] else
                  f"The paper's means are not drawn: its Fig. 7 is of {PAPER_WORLD} under its protocol, and these "
                  "runs are not.")
        lines += ["", "## Fig. 7: search speed vs alpha", "",
                  f"Runs: {', '.join(r.label for r in p['fig7'])} "
                  f"({setting_label(p['fig7'][0].sim, keys) or 'one setting'}). {dashed}", *_notes(data["notes"]),
                  "", f"![Fig. 7]({figs['fig7'].name})"]
    if "sensitivity" in p:
        cells = sens_mod.sensitivity_cells(p["sensitivity"])
        written += write_figure(sens_mod.draw_sensitivity(cells), figs["sensitivity"],
                               sens_mod.sidecar(cells, p["sensitivity"], "rate"), tmp)
        lines += sensitivity_section(cells, figs["sensitivity"].name)
    for k, rs in enumerate(p["compare"]):
        data = compare_mod.compare_data(rs)
        f = figs[f"compare{k}"]
        written += write_figure(compare_mod.draw_compare(data), f, compare_mod.sidecar(data, rs), tmp)
        view = "a panel per world" if data["view"] == "world" else "pooled per world kind and over all worlds"
        lines += ["", f"## Head to head: {setting_label(rs[0].sim, keys) or 'all runs'}", "",
                  f"Runs: {', '.join(r.label for r in rs)}; {view}.", *_notes(data["notes"]), "",
                  f"![Head to head]({f.name})"]
    if p["no_curves"]:
        lines += ["", f"No head-to-head figure of {', '.join(r.label for r in p['no_curves'])}: no curves.h5 (the "
                      "area-vs-time curves 'autosearch eval' writes)."]
    for k, rs in enumerate(p["artifacts"]):
        data = artifacts_mod.artifact_data(rs)
        f = figs[f"artifacts{k}"]
        written += write_figure(artifacts_mod.draw_artifacts(data), f, artifacts_mod.sidecar(data, rs), tmp)
        lines += ["", f"## Artifacts found over time: {setting_label(rs[0].sim, keys) or 'all runs'}", "",
                  "The SubT Challenge's score: artifacts whose cells the camera searched, median and interquartile "
                  f"band per method. Runs: {', '.join(r.label for r in rs)}.", *_notes(data["notes"]), "",
                  f"![Artifacts found]({f.name})"]
    if "fig8" in p:
        t, refs = p["fig8"]
        data = fig8_mod.fig8_data(t, refs, window=min(1000, max(len(r.run) for r in t)))
        written += write_figure(fig8_mod.draw_fig8(data), figs["fig8"], fig8_mod.sidecar(data, t, refs), tmp)
        lines += ["", "## Fig. 8: search speed during training", "",
                  f"Runs: {', '.join(r.label for r in t)}; references: "
                  f"{', '.join(r.label for r in refs) or 'none'}. {sentence(DRL_MAX_NOTE)}", "",
                  f"![Fig. 8]({figs['fig8'].name})"]
    return lines, written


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


def _paper_table(all_groups: Sequence[Group], rows: list[dict[str, Any]], evals: Sequence[AnalysisRun],
                 trains: Sequence[AnalysisRun], keys: Sequence[str]) -> list[str]:
    """The paper's figures, and ours where they are comparable: runs on the paper's
    world under its protocol. Every method given has a row: one the paper did not run
    says so, one without a comparable run says why."""
    here = [(g, r) for g, r in zip(all_groups, rows) if g.world == PAPER_WORLD and not protocol_differences(g.sim)]
    given = list(dict.fromkeys([r.method for r in evals] + ["ppo"] * bool(trains)))
    body = []
    for method in list(PAPER) + [m for m in given if m not in PAPER]:
        if method in PAPER:
            mean, mx = PAPER[method]
            body.append([f"**{short(method)}, paper**", PAPER_WHERE[method], _paper_alpha(method), f"{mean:.2f}",
                         f"{mx:.2f}", "–", "–"])
        tag = "" if method in PAPER else " (not in the paper)"
        mine = [(g, r) for g, r in here if g.base_method == method]
        for g, r in mine:
            body.append([f"{short(g.method)}, ours{tag}", g.world,
                         describe_setting(g.sim, g.alpha, keys) or "–", _ci(r["speed"]), _f(r["speed"].max),
                         _ci(r["rate"]), str(r["episodes"])])
        if method == "ppo":
            for t in trains:  # the paper's DRL figure is a training average: ours likewise
                m = episode_metrics(t.run.columns, t.sim, "train")
                m = m.select(np.argsort(m.episode, kind="stable")[-LAST_TRAINING:])
                body.append([f"{short(method)}, ours (training)",
                             f"{t.label}: last {len(m):,} episodes, {describe_worlds(t.worlds, world_kinds(t))}",
                             setting_label(t.sim, protocol_differences(t.sim)) or "–", _ci(Summary.of(m.speed)),
                             _f(float(m.speed.max())), _ci(Summary.of(m.rate)), str(len(m))])
            if trains:
                continue
        if not mine:
            body.append([f"{short(method)}, ours{tag}", _why_not_here(method, evals), "–", "–", "–", "–", "–"])
    out = ["", "## Ours beside the paper", "",
           f"Search speed A/T (the paper's metric) and search rate over the budget, m²/s; mean [95 % CI]. The paper's "
           f"figures were measured on Urban Circuit Practice 03 under its protocol, so ours stand beside them only "
           f"from runs on {PAPER_WORLD} (its SubT layout, schematic interiors) under that protocol: "
           f"{PROTOCOL}.", ""]
    out += _table(["method", "world", "setting", "A/T mean", "A/T max", "rate mean", "episodes"], body)
    away = _left_out(evals)
    if away:
        out += ["", "Not comparable with the paper's figures, so not in this table (every metric is in the next): "
                + "; ".join(away) + "."]
    if trains:
        out += ["", "The paper's DRL figure is a training average on its three urban worlds (RobLearn), which are not "
                "public; ours (training) averages our training run's last episodes on its own worlds: indicative, "
                "not the same worlds."]
    out += ["", f"Note: {DRL_MAX_NOTE}."]
    return out


#: The paper's protocol in words (``paper.PAPER_SIM``).
PROTOCOL = ("1000 steps of 0.5 s from the world's start, a 5 m camera of 90°, a 100 m LiDAR and a 0.35 m robot; "
            "the setting column gives each run's alpha (the paper drew it per episode: CFE U(0.25, 0.75), "
            "MFE U(0, 1))")


def _paper_alpha(method: str) -> str:
    return (alpha_label(get_method(method).paper_alpha) or "–") if method in method_names() else "–"


def _why_not_here(method: str, evals: Sequence[AnalysisRun]) -> str:
    mine = [r for r in evals if r.method == method]
    if not mine:
        return "no run given"
    on = [r for r in mine if PAPER_WORLD in r.worlds]
    if not on:
        return f"no run on {PAPER_WORLD}: see the next table"
    return (f"run on {PAPER_WORLD} with {setting_label(on[0].sim, protocol_differences(on[0].sim))}, not the "
            "paper's protocol: see the next table")


def _left_out(evals: Sequence[AnalysisRun]) -> list[str]:
    """Each evaluation run none of whose episodes the paper table shows, and why."""
    out = []
    for r in evals:
        if PAPER_WORLD not in r.worlds:
            out.append(f"{r.label} ({short(r.display)} on {describe_worlds(r.worlds, world_kinds(r))})")
        elif protocol_differences(r.sim):
            out.append(f"{r.label} ({short(r.display)} with {setting_label(r.sim, protocol_differences(r.sim))})")
    return out


def _paired_section(evals: Sequence[AnalysisRun], keys: Sequence[str]) -> list[str]:
    """The paired ratio of the mean searched area of every two evaluation runs that ran
    the same episodes (``pairing.pair_episodes``) with the same budget."""
    if len(evals) < 2:
        return []
    metrics = [episode_metrics(r.run.columns, r.sim) for r in evals]
    body = []
    for i, (a, ma) in enumerate(zip(evals, metrics)):
        for b, mb in zip(evals[i + 1:], metrics[i + 1:]):
            p = pair_episodes(ma, mb)
            if not p or budget_s(a.sim) != budget_s(b.sim):
                continue
            r = paired_ratio(ma.area, mb.area, p, ma.world)
            body.append([_run_name(a, keys), _run_name(b, keys), str(len(set(ma.world.tolist()))), str(len(p.a)),
                         _f(float(ma.area.mean()), 0), _f(float(mb.area.mean()), 0),
                         f"{_f(r['ratio'])} [{_f(r['lo'])}, {_f(r['hi'])}]"])
    out = ["", "## Paired comparisons", ""]
    if not body:
        return out + ["No two of the evaluation runs ran the same episodes (the same worlds, seed, episode ids and "
                      "start poses, with one budget), so there is no paired ratio: evaluate the methods under one "
                      "config and seed for one."]
    out += ["Runs that ran the same episodes (the same worlds, seed, episode ids and start poses, with one budget): "
            "mean searched area A(T_end) of each (m²; an episode that ends early keeps its area) and their ratio "
            "A / B, [95 % CI] of a paired bootstrap stratified by world (each episode resampled with its pair, so the "
            "start-to-start variation leaves the interval).", ""]
    return out + _table(["run A", "run B", "worlds", "episodes", "A searched (m²)", "B searched (m²)", "A / B"], body)


def _run_name(r: AnalysisRun, keys: Sequence[str]) -> str:
    setting = describe_setting(r.sim, r.alpha, keys)
    return f"{short(r.display)}{f' ({setting})' if setting else ''}: {r.label}"


def _comparability(runs: Sequence[AnalysisRun]) -> list[str]:
    notes = differences(runs)
    if not notes:
        return []
    return ["", "## What differs among these runs", ""] + [f"- {sentence(n)}" for n in notes]


def _notes(notes: Sequence[str]) -> list[str]:
    """A figure's notes as paragraphs of its section."""
    return [line for n in notes for line in ("", f"Note: {sentence(n)}")]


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
        body.append([p["path"], p["kind"], short(p["method"]), describe_setting(r.sim, r.alpha, keys) or "–",
                     str(p["episodes"]), str(p["seed"]), str(p["git_commit"]), p["sha256"]["episodes.csv"],
                     p["sha256"]["manifest.json"]])
    out = ["", "## Provenance", ""]
    out += _table(["run", "kind", "method", "setting", "episodes", "seed", "git commit", "SHA-256 episodes.csv",
                   "SHA-256 manifest.json"], body)
    return out

