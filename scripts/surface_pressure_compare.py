"""Set the SPH's time-mean surface pressure on a circle beside a grid solution's: C_p less its
front stagnation value by angle, and each quarter's pressure and viscous C_D (and C_L, where
both files have it), from the JSON that
scripts/body_face_forces.py --json (the SPH) and scripts/openfoam_cylinders.py wall-shear --json
(OpenFOAM) write.

    python scripts/surface_pressure_compare.py SPH.json [SPH2.json ...] --grid FV.json [--grid ...]
                                               [--label NAME ...] [--png FILE] [--json FILE]
                                               [--no-fold]

The profiles are compared after each is referred to its own front stagnation value (see
body_face_forces.py: a weakly compressible code's pressure has a level of its own), and folded
about the axis (the mean of theta and 360 - theta), which averages the small asymmetry of an
off-centre body; the quarters are not folded. --no-fold keeps the whole circle, 0-360 degrees
(a spinning cylinder's profile is not symmetric: its lift is the difference of the halves).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from body_face_forces import SIDES  # noqa: E402


def load_profile(path: Path, body: str | None = None) -> dict:
    """{"angle_deg", "cp_minus_front", "pressure": {side: C_D}, "viscous": {side: C_D},
    "lift_pressure", "lift_viscous" (per side C_L, None where the file has none)} from either
    script's JSON (the first body of a grid solution's, or the one named)."""
    data = json.loads(path.read_text())
    if "sides" in data:   # body_face_forces.py
        sides = data["sides"]
        profile = sides.get("surface_pressure", {})
        viscous = {s: sides[s]["cd_viscous"] for s in SIDES}
        kind = "SPH"
    elif "bodies" in data:   # openfoam_cylinders.py wall-shear
        name = body or next(iter(data["bodies"]))
        sides = data["bodies"][name]
        profile = sides.get("surface_pressure", {})
        viscous = {s: sides[s]["cd_viscous"] for s in SIDES}
        kind = f"OpenFOAM N = {data.get('cells_around')}"
    else:
        raise ValueError(f"{path}: neither body_face_forces.py's nor openfoam_cylinders.py's JSON")
    if "quarter_cd_pressure" not in profile:
        raise ValueError(f"{path}: no surface pressure profile of a circle "
                         f"({profile.get('status', 'run without it')})")
    return {"kind": kind, "angle_deg": np.array(profile["angle_deg"]),
            "cp_minus_front": np.array(profile["cp_minus_front"]),
            "pressure": profile["quarter_cd_pressure"], "viscous": viscous,
            "lift_pressure": profile.get("quarter_cl_pressure"),
            "lift_viscous": ({s: sides[s]["cl_viscous"] for s in SIDES}
                             if all("cl_viscous" in sides[s] for s in SIDES) else None)}


def unfolded(profile: dict) -> tuple[np.ndarray, np.ndarray]:
    """The whole circle's angles and profile, as stored."""
    return profile["angle_deg"], profile["cp_minus_front"]


def print_quarters(title: str, labels: list[str], profiles: list[dict], parts) -> None:
    """A Markdown table of each quarter's coefficient per file and its difference from the last
    file's; ``parts`` holds (row name, the profiles' key, whether to add the quarters' sum)."""
    print(f"\n{title}\n")
    print("| quarter | " + " | ".join(labels) + " | " + " | ".join(f"{lab} − last" for lab in labels[:-1])
          + " |\n|---|" + "---|" * (2 * len(labels) - 1))
    for name, key, with_sum in parts:
        for side in SIDES + (("all",) if with_sum else ()):
            values = [p[key][side] if side in p[key] else sum(p[key].values()) for p in profiles]
            print(f"| {name} {side} | " + " | ".join(f"{v:+.4f}" for v in values) + " | "
                  + " | ".join(f"{v - values[-1]:+.4f}" for v in values[:-1]) + " |")


def folded(profile: dict) -> tuple[np.ndarray, np.ndarray]:
    """The angles 0-180 and the mean of the profile at theta and 360 - theta (bins mirror one
    another: bin k and bin 71 - k)."""
    half = len(profile["angle_deg"]) // 2
    rel = profile["cp_minus_front"]
    return profile["angle_deg"][:half], 0.5 * (rel[:half] + rel[::-1][:half])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sph", type=Path, nargs="+")
    parser.add_argument("--grid", type=Path, action="append", default=[], required=True)
    parser.add_argument("--label", action="append", default=[], help="a label per file, in order")
    parser.add_argument("--png", type=Path, default=None)
    parser.add_argument("--title", default="")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--no-fold", action="store_true", help="the whole circle, not folded about the axis")
    args = parser.parse_args(argv)
    paths = list(args.sph) + list(args.grid)
    try:
        profiles = [load_profile(p) for p in paths]
    except (OSError, ValueError, KeyError) as exc:
        print(f"surface_pressure_compare: error: {exc}", file=sys.stderr)
        return 2
    default_labels = [p["kind"] + f" ({path.stem})" for p, path in zip(profiles, paths)]
    labels = args.label + default_labels[len(args.label):]
    reference = profiles[-1]   # the finest grid solution given last
    shape = unfolded if args.no_fold else folded
    how = "the whole circle" if args.no_fold else "folded about the axis"
    print(f"C_p less its front stagnation value, {how} (theta 0 the rear, 180 the front)\n")
    print("| theta (deg) | " + " | ".join(labels) + " |\n|---|" + "---|" * len(labels))
    angle, _ = shape(reference)
    columns = [shape(p)[1] for p in profiles]
    for k in range(0, len(angle), 2):
        print(f"| {angle[k]:.1f} | " + " | ".join(f"{c[k]:+.3f}" for c in columns) + " |")
    print_quarters("Pressure C_D by quarter from the referred profile (and the viscous C_D by quarter)",
                   labels, profiles, (("pressure", "pressure", True), ("viscous", "viscous", False)))
    lifts = all(p["lift_pressure"] is not None and p["lift_viscous"] is not None for p in profiles)
    if lifts:
        print_quarters("Pressure C_L by quarter from the referred profile (and the viscous C_L by quarter)",
                       labels, profiles,
                       (("pressure", "lift_pressure", True), ("viscous", "lift_viscous", True)))
    if args.json is not None:
        args.json.write_text(json.dumps({
            "files": [str(p) for p in paths], "labels": labels, "angle_deg": list(angle),
            "cp_minus_front_folded": {lab: list(c) for lab, c in zip(labels, columns)},
            "quarter_cd_pressure": {lab: p["pressure"] for lab, p in zip(labels, profiles)},
            "quarter_cd_viscous": {lab: p["viscous"] for lab, p in zip(labels, profiles)},
            **({"quarter_cl_pressure": {lab: p["lift_pressure"] for lab, p in zip(labels, profiles)},
                "quarter_cl_viscous": {lab: p["lift_viscous"] for lab, p in zip(labels, profiles)}}
               if lifts else {}), "folded": not args.no_fold}, indent=1))
    if args.png is not None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7, 4.2))
        for lab, c in zip(labels, columns):
            ax.plot(angle, c, "-" if "OpenFOAM" in lab else "o-", ms=3, label=lab)
        ax.set_xlabel("angle from the rear stagnation point (deg)")
        ax.set_ylabel("C_p − C_p(front)")
        ax.set_xlim(0, 360 if args.no_fold else 180)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        if args.title:
            ax.set_title(args.title, fontsize=9)
        fig.tight_layout()
        fig.savefig(args.png, dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
