"""Every stored run's shedding detection, re-analysed with the current rules.

For each run folder under ROOT with a summary.json and a force history (forces.csv or
forces.csv.gz), the lift of each body (its ``*_cl`` column, or ``cl`` for one body) over the
summary's own averaging window goes through :func:`taichi_sph.diagnostics.shedding` twice: without
the test that the St's uncertainty be at most half of it (one frequency across the window), and
with it (the current detection). Bodies whose lift shows a peak without that test are listed,
sorted by that relative uncertainty, with what the current detection says. A heaving body's St
comes from its vortex lift, which the history does not hold: those runs are left out.

    python scripts/shedding_survey.py assets [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from taichi_sph.diagnostics import MAX_ST_RELATIVE_UNCERTAINTY, shedding
from taichi_sph.scene import scene_from_dict
from taichi_sph_apps.validation_io import body_columns, force_columns


def _lifts(folder: Path) -> dict[str, np.ndarray] | None:
    """time and each body's C_L column of a run's force history, or None without one."""
    columns = force_columns(folder)
    if columns is None or "time" not in columns:
        return None
    return {"time": columns["time"], **body_columns(columns, "cl")}


def survey_run(folder: Path) -> list[dict]:
    """One row per body whose lift shows a peak without the relative-uncertainty test."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
        scene = scene_from_dict(summary["scene"])
        start, end = float(summary["average_from_s"]), float(summary["average_to_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return []
    lifts = _lifts(folder)
    if lifts is None or any(b.heave_amplitude for b in scene.bodies):
        return []
    time = lifts.pop("time")
    sel = (time >= start - 1e-9) & (time <= end + 1e-9)
    rows = []
    diameters = {name: b.diameter for name, b in zip(scene.body_names, scene.bodies)}
    for name, cl in lifts.items():
        l_ref = diameters.get(name, scene.l_ref)
        loose = shedding(time[sel], cl[sel], l_ref, scene.u_ref, max_relative_uncertainty=np.inf)
        if loose["st"] is None:
            continue
        rule = shedding(time[sel], cl[sel], l_ref, scene.u_ref)
        rows.append({"run": str(folder), "body": name, "st": loose["st"],
                     "st_uncertainty": loose["st_uncertainty"], "snr": loose["snr"],
                     "relative_uncertainty": loose["st_uncertainty"] / loose["st"],
                     "periods": loose["frequency_hz"] * float(time[sel][-1] - time[sel][0]),
                     "kept": rule["st"] is not None, "no_shedding": rule["no_shedding"]})
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("--json", type=Path, help="also write the rows to this file")
    args = parser.parse_args(argv)
    if not args.root.is_dir():
        print(f"error: {args.root} is not a folder", file=sys.stderr)
        return 2
    rows = [r for s in sorted(args.root.rglob("summary.json")) for r in survey_run(s.parent)]
    rows.sort(key=lambda r: r["relative_uncertainty"])
    print(f"| run | body | St | ± | ± / St (test: {MAX_ST_RELATIVE_UNCERTAINTY:g}) | periods | peak / floor "
          "| current detection |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['run']} | {r['body']} | {r['st']:.4f} | {r['st_uncertainty']:.4f} "
              f"| {r['relative_uncertainty']:.2f} | {r['periods']:.1f} | {r['snr']:.0f} "
              f"| {'kept' if r['kept'] else r['no_shedding']} |")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
