"""A stored run's coefficients again over a later averaging window, from its force history.

A run averages over the last ``output.average_window`` seconds. Where that window began before the
shedding had saturated (the lift still growing), the mean drag and the lift amplitude are
biased; this script re-summarises forces.csv (or forces.csv.gz) over t >= FROM with the run's own
diagnostics (taichi_sph.diagnostics: the mean C_D with half its halves' difference and its drift,
St with its uncertainty, the C_L amplitude in the shedding band) and gives their errors against
the reference the run was compared with (its summary's ``compared_with``).

    python scripts/rewindow.py --from 7 RUN_DIR [RUN_DIR ...] [--json FILE]
        [--earlier STORED_DIR]

Prints a Markdown table, one row per run: the stored window's values, then the later window's.
``--earlier`` (one run only) puts the force history of the run that RUN_DIR continues (a run
continued from its final state by ``scripts/checkpoint_from_final_state.py``, whose own history
restarts there) before RUN_DIR's first time, so that the later window may span both legs.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from taichi_sph.diagnostics import band_amplitude, drag_drift, shedding
from taichi_sph_apps.references import range_errors
from taichi_sph_apps.validation_io import load_forces


def window_values(forces: dict, start: float, end: float, l_ref: float, u_ref: float) -> dict:
    """C_D (mean, half the halves' difference, drift), St (with its uncertainty) and the C_L
    amplitude in the shedding band over start <= t <= end."""
    time = forces["time"]
    sel = (time >= start - 1e-9) & (time <= end + 1e-9)
    if sel.sum() < 32:
        raise ValueError(f"fewer than 32 samples in t = {start:g}-{end:g} s")
    uncertainty, drift = drag_drift(forces["cd"][sel])
    shed = shedding(time[sel], forces["cl"][sel], l_ref, u_ref)
    return {"from_s": float(time[sel][0]), "to_s": float(time[sel][-1]),
            "cd": float(np.mean(forces["cd"][sel])), "cd_uncertainty": uncertainty, "cd_drift": drift,
            "st": shed["st"], "st_uncertainty": shed["st_uncertainty"],
            "cl_amplitude_band": band_amplitude(time[sel], forces["cl"][sel], l_ref, u_ref)}


def errors(values: dict, reference: dict | None) -> dict:
    """Relative errors against a summary's ``compared_with`` ranges (nearer end, 0 inside); the C_L
    amplitude from the band's, as the run's own comparison (references.range_errors)."""
    return range_errors(values, (reference or {}).get("values") or {})


def joined_forces(earlier: dict, later: dict) -> dict:
    """The force history of a run (``later``) after that of the run it continues (``earlier``):
    the earlier rows before the later's first time; a gap of more than two of the earlier's
    samples between them is refused."""
    if not len(later["time"]):
        raise ValueError("the continued run has no force history")
    first = later["time"][0]
    keep = earlier["time"] < first - 1e-9
    if not keep.any():
        raise ValueError(f"the earlier history does not begin before t = {first:g} s")
    spacing = earlier["time"] if len(earlier["time"]) > 1 else later["time"]
    step = float(np.median(np.diff(spacing))) if len(spacing) > 1 else np.inf
    gap = first - earlier["time"][keep][-1]
    if gap > 2.0 * step + 1e-9:
        raise ValueError(f"the earlier history ends {gap:g} s before the continued run's begins")
    return {k: np.concatenate([earlier[k][keep], later[k]]) for k in ("time", "cd", "cl")}


def rewindow(folder: Path, start: float, earlier: Path | None = None) -> dict:
    summary = json.loads((folder / "summary.json").read_text())
    forces = load_forces(folder)
    if forces is None:
        raise ValueError("no forces.csv or forces.csv.gz")
    if earlier is not None:
        before = load_forces(earlier)
        if before is None:
            raise ValueError(f"--earlier {earlier}: no forces.csv or forces.csv.gz")
        forces = joined_forces(before, forces)
    scene = summary["scene"]
    l_ref, u_ref = scene["body"]["diameter"], scene["inflow"]["velocity"]
    end = float(forces["time"][-1])
    stored = window_values(forces, summary["average_from_s"], summary["average_to_s"], l_ref, u_ref)
    later = window_values(forces, start, end, l_ref, u_ref)
    reference = summary.get("compared_with")
    return {"run": str(folder), "reference": (reference or {}).get("name"),
            "stored": {**stored, "errors": errors(stored, reference)},
            "later": {**later, "errors": errors(later, reference)}}


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:+.1f} %"


def _num(x, fmt=".4f") -> str:
    return "–" if x is None else format(x, fmt)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python scripts/rewindow.py", description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--from", dest="start", type=float, required=True, metavar="T",
                   help="the later window's start, s (it ends where the record ends)")
    p.add_argument("--json", type=Path, help="also write the rows as JSON")
    p.add_argument("--earlier", type=Path, metavar="DIR",
                   help="the stored run that the one run given continues (its forces come first)")
    args = p.parse_args(argv)
    if args.earlier is not None and len(args.runs) != 1:
        print("rewindow: error: --earlier takes one run", file=sys.stderr)
        return 2
    rows = []
    for folder in args.runs:
        try:
            rows.append(rewindow(folder, args.start, args.earlier))
        except (OSError, ValueError, KeyError) as exc:
            print(f"rewindow: error: {folder}: {exc}", file=sys.stderr)
            return 2
    print("| run | window s | C_D | err | drift | St | err | C_L band amplitude | err |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        for label in ("stored", "later"):
            w = r[label]
            e = w["errors"]
            print(f"| {r['run'] if label == 'stored' else ''} | {w['from_s']:.1f}-{w['to_s']:.1f} | "
                  f"{w['cd']:.4f} ± {_num(w['cd_uncertainty'])} | {_pct(e.get('cd'))} | "
                  f"{_pct(w['cd_drift'])} | "
                  f"{_num(w['st'])} ± {_num(w['st_uncertainty'])} | {_pct(e.get('st'))} | "
                  f"{w['cl_amplitude_band']:.3f} | {_pct(e.get('cl_amplitude'))} |")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
