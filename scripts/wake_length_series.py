"""The steady wake's recirculation length over a run's particle series, not from one snapshot.

A run from before 2026-12-24 has its L/D only from the final state
(``taichi_sph_apps.analytic.wake_length``: where the centreline velocity, binned by dp, turns
positive). One snapshot of a particle field carries its disorder, and the crossing falls between
bins a dp (0.08 D at D/dp 12.5) apart, so a single value has a scatter that this script
measures: it applies the same function to every ``particles_NNNNNN.vtu`` of
``RUN_DIR/particles`` (``taichi-sph run --write-particles 1s``) from ``--from`` on, and prints
each snapshot's L/D, their mean, standard deviation and drift (the last third's mean minus the
first third's) and the L/D of their summed profile (the mean flow's, as ``run`` samples its
averaging window: taichi_sph_apps.wake_sampler), against the scene's reference where it has one
(``taichi_sph_apps.references.reference_for``: the unbounded range for the wide domain,
OpenFOAM's for the free-slip channel).

    python scripts/wake_length_series.py RUN_DIR [--from T] [--json FILE]

The scene is the run's summary.json's, or its checkpoint's while it runs.
"""
from __future__ import annotations

import argparse
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from taichi_sph.scene import SceneError, scene_from_dict
from taichi_sph_apps.particle_output import read_pvd
from taichi_sph_apps.references import range_error, reference_for
from taichi_sph_apps.wake_sampler import MeanProfile


def run_scene(folder: Path):
    """The scene of a run folder: its summary's, else its checkpoint's."""
    summary = folder / "summary.json"
    if summary.exists():
        return scene_from_dict(json.loads(summary.read_text())["scene"])
    from taichi_sph_apps.checkpoint import read_checkpoint
    header, _ = read_checkpoint(folder)
    return scene_from_dict(header["scene"])


def series(folder: Path) -> list[tuple[float, Path]]:
    """(time, file) of each particle snapshot in the run's particles.pvd, in time order."""
    pvd = folder / "particles" / "particles.pvd"
    if not pvd.exists():
        raise ValueError(f"{pvd} not found (run with --write-particles)")
    return sorted((t, pvd.parent / name) for t, name in read_pvd(pvd))


def snapshot_state(path: Path) -> dict:
    """Positions, velocities and kinds of one particle file."""
    import meshio
    mesh = meshio.read(path)
    return {"x": mesh.points[:, :2], "v": mesh.point_data["velocity"][:, :2],
            "kind": np.asarray(mesh.point_data["kind"]).astype(np.int32)}


def reference_range(scene) -> tuple[tuple[float, float], str] | None:
    """The wake-length range of the reference that matches the scene, and its name, or None."""
    ref = reference_for(scene)
    if ref is None or "wake_length" not in ref["values"]:
        return None
    return tuple(ref["values"]["wake_length"]), ref["name"]


def measure(folder: Path, start: float = 0.0) -> dict:
    scene = run_scene(folder)
    profile = MeanProfile(scene)
    rows = [(t, profile.add(snapshot_state(path))) for t, path in series(folder) if t >= start - 1e-9]
    values = np.array([v for _, v in rows if v is not None])
    if len(values) < 3:
        raise ValueError(f"fewer than 3 snapshots with a wake from t = {start:g} s")
    third = max(1, len(values) // 3)
    out = {"run": str(folder), "snapshots": [{"time_s": t, "wake_length": v} for t, v in rows],
           "mean": float(values.mean()), "std": float(values.std(ddof=1)),
           "drift": float(values[-third:].mean() - values[:third].mean()),
           "mean_flow": profile.mean_flow_length()}
    ref = reference_range(scene)
    if ref is not None:
        (lo, hi), name = ref
        out["reference"] = {"name": name, "range": [lo, hi], "error": range_error(out["mean"], lo, hi),
                            "error_mean_flow": range_error(out["mean_flow"], lo, hi)}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python scripts/wake_length_series.py",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--from", dest="start", type=float, default=0.0, metavar="T")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    try:
        out = measure(args.run, args.start)
    except (OSError, ValueError, KeyError, SceneError, ET.ParseError) as exc:
        print(f"wake_length_series: error: {exc}", file=sys.stderr)
        return 2
    print("| t (s) | L/D |\n|---|---|")
    for row in out["snapshots"]:
        v = row["wake_length"]
        print(f"| {row['time_s']:.3f} | {'–' if v is None else format(v, '.4f')} |")
    ref = out.get("reference")
    err = f", {100 * ref['error']:+.1f} % against {ref['name']} {ref['range']}" if ref else ""
    err_flow = ref.get("error_mean_flow") if ref else None
    err_flow = f" ({100 * err_flow:+.1f} %)" if err_flow is not None else ""
    mean_flow = out["mean_flow"]
    print(f"\nmean {out['mean']:.4f} ± {out['std']:.4f} (std of {len(out['snapshots'])} snapshots), "
          f"drift {out['drift']:+.4f}{err}; the mean flow's (the profiles summed, as `run` samples "
          f"its window): {'–' if mean_flow is None else format(mean_flow, '.4f')}{err_flow}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
