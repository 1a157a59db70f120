"""Write the validation report: evaluate the cases, draw the plots, write report.md and validation.json.

A thin entry over the modules that do the work, each with one job:
:mod:`~taichi_sph_apps.validation_io` reads the case outputs, :mod:`~taichi_sph_apps.validation_eval`
and :mod:`~taichi_sph_apps.validation_eval_accurate` compute the numbers,
:mod:`~taichi_sph_apps.validation_plots` draws the figures, :mod:`~taichi_sph_apps.validation_markdown`
and :mod:`~taichi_sph_apps.validation_markdown_accurate` write the text.

``python -m taichi_sph_apps.validation_report DIR`` rewrites DIR/report.md from a stored
DIR/validation.json, without the case folders and without running anything.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .machine import machine_description
from .outputs import write_atomic, write_json
from .validation_eval import evaluate_paper, report_context, window_statistics
from .validation_bodies import render_bodies
from .validation_eval_accurate import (ACCURATE_GROUPS, TARGETS, ablation_verdict, equal_time_comparison,
                                       evaluate_accurate)
from .validation_io import CaseOutputs, git_revision, group_cases, load_validation
from .validation_markdown import misses, render_paper
from .validation_markdown_accurate import misses_accurate, render_accurate
from .validation_plots import make_plots

__all__ = ["ACCURATE_GROUPS", "TARGETS", "CaseOutputs", "ablation_verdict", "equal_time_comparison",
           "evaluate", "git_revision", "make_plots", "misses", "misses_accurate", "render_accurate",
           "render_report", "rerender", "window_statistics", "write_report"]


def evaluate(cases, results: dict, out: Path) -> dict:
    """All numbers of the report, from the case outputs, and the context its prose quotes."""
    by_group = group_cases(cases)
    io = CaseOutputs(results, out)
    data = evaluate_paper(by_group, cases, results, io)
    if any(g in by_group for g in ACCURATE_GROUPS):
        data["accurate"] = evaluate_accurate(by_group, io, data["ladder"])
    data["context"] = report_context(cases)
    return data


def render_report(data: dict, machine: str, revision: str, quick: bool, plots: list[str]) -> str:
    """report.md: sections 1-5 (the paper scheme), then section 6 where the set has the accurate scheme."""
    acc = data.get("accurate")
    more = misses_accurate(acc, data.get("context")) if acc else []
    lines = render_paper(data, machine, revision, quick, plots, more)
    if acc:
        lines += render_accurate(data, plots)
        if acc.get("bodies"):
            lines += render_bodies(acc["bodies"])
    return "\n".join(lines)


def write_report(cases, results: dict, out: Path, quick: bool) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    machine = machine_description()
    revision = git_revision()
    data = evaluate(cases, results, out)
    data["machine"] = machine
    data["revision"] = revision
    data["quick"] = quick
    plots = make_plots(data, out, machine)
    write_json(out / "validation.json", data)
    write_atomic(out / "report.md", render_report(data, machine, revision, quick, plots))
    return out / "report.md"


def rerender(folder: Path, cases=None) -> Path:
    """Rewrite folder/report.md from folder/validation.json (its machine, revision and numbers), with the
    plots found beside it; a validation.json without the prose's context gets it from ``cases`` (default:
    the case list of its set) and is rewritten with it."""
    from .validation_cases import build_cases
    data = load_validation(folder / "validation.json")
    if "context" not in data:
        if cases is None:
            cases = build_cases(quick=bool(data.get("quick")))
        data["context"] = report_context(cases)
        write_json(folder / "validation.json", data)
    plots = sorted(p.name for p in folder.glob("*.png"))
    text = render_report(data, data["machine"], data["revision"], data["quick"], plots)
    write_atomic(folder / "report.md", text)
    return folder / "report.md"


def add_runs(folder: Path, run_folders: list[Path]) -> list[str]:
    """Fill accurate-ladder levels of folder/validation.json from finished run folders
    (:func:`~taichi_sph_apps.validation_eval_accurate.add_runs_to_data`), record them in
    ``added_runs``, redraw the plots and rewrite report.md."""
    from .validation_cases import build_cases
    from .validation_eval_accurate import add_runs_to_data
    data = load_validation(folder / "validation.json")
    cases = build_cases(quick=bool(data.get("quick")))
    filled = add_runs_to_data(data, run_folders, cases)
    added = {a["case"]: a for a in data.get("added_runs", [])}
    for name, run in zip(filled, run_folders):
        added[name] = {"case": name, "folder": str(run)}
    data["added_runs"] = sorted(added.values(), key=lambda a: a["case"])
    if "context" not in data:
        data["context"] = report_context(cases)
    make_plots(data, folder, data["machine"])
    write_json(folder / "validation.json", data)
    rerender(folder)
    return filled


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m taichi_sph_apps.validation_report",
                                description="rewrite DIR/report.md from DIR/validation.json (runs nothing)")
    p.add_argument("folder", type=Path)
    p.add_argument("--add-run", type=Path, action="append", default=[], metavar="RUN_DIR",
                   help="a finished `taichi-sph run --out RUN_DIR` (or a sweep's case folder) of an "
                        "accurate-ladder, accurate wide-domain or body case's scene: its row goes into "
                        "the report")
    args = p.parse_args(argv)
    if not (args.folder / "validation.json").is_file():
        print(f"validation_report: error: {args.folder}: no validation.json "
              "(taichi-sph validate writes one)", file=sys.stderr)
        return 2
    if args.add_run:
        from .validation_eval_accurate import RunFolderError
        try:
            filled = add_runs(args.folder, args.add_run)
        except RunFolderError as exc:
            print(f"validation_report: error: {exc}", file=sys.stderr)
            return 2
        print(f"added {', '.join(filled)}")
    print(f"wrote {rerender(args.folder)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
