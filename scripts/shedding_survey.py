"""Every stored run's shedding detection, re-analysed with the current rule.

For each run folder under ROOT with a summary.json and a force history (forces.csv or
forces.csv.gz), the lift over the summary's own averaging window goes through
:func:`taichi_sph.diagnostics.shedding` once with the rule that a St's uncertainty be at most half
of it and once without; runs where the lift shows a peak either way are listed, sorted by the
relative uncertainty (uncertainty / St), with what the current rule says.

    python scripts/shedding_survey.py assets [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from taichi_sph.diagnostics import shedding
from taichi_sph_apps.validation_io import load_forces


def survey_run(folder: Path) -> dict | None:
    """The run's St without and with the relative-uncertainty rule, or None without a history."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
        l_ref = summary["scene"]["body"]["diameter"]
        u_ref = summary["scene"]["inflow"]["velocity"]
        start, end = summary["average_from_s"], summary["average_to_s"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    forces = load_forces(folder) if start is not None else None
    if forces is None:
        return None
    time = forces["time"]
    sel = (time >= start - 1e-9) & (time <= end + 1e-9)
    loose = shedding(time[sel], forces["cl"][sel], l_ref, u_ref, max_relative_uncertainty=float("inf"))
    if loose["st"] is None:
        return None
    rule = shedding(time[sel], forces["cl"][sel], l_ref, u_ref)
    return {"run": str(folder), "st": loose["st"], "st_uncertainty": loose["st_uncertainty"],
            "relative_uncertainty": loose["st_uncertainty"] / loose["st"], "snr": loose["snr"],
            "periods": loose["frequency_hz"] * float(time[sel][-1] - time[sel][0]),
            "kept": rule["st"] is not None, "no_shedding": rule["no_shedding"]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("--json", type=Path, help="also write the rows to this file")
    args = parser.parse_args(argv)
    if not args.root.is_dir():
        print(f"error: {args.root} is not a folder", file=sys.stderr)
        return 2
    rows = [r for r in (survey_run(s.parent) for s in sorted(args.root.rglob("summary.json"))) if r]
    rows.sort(key=lambda r: r["relative_uncertainty"])
    print("| run | St | ± | relative | periods | peak / floor | current rule |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['run']} | {r['st']:.4f} | {r['st_uncertainty']:.4f} | {r['relative_uncertainty']:.2f} "
              f"| {r['periods']:.1f} | {r['snr']:.0f} | {'kept' if r['kept'] else r['no_shedding']} |")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
