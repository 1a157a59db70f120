"""How well the fluid-body pair sum integrates a known pressure over a circular body, on one
run's final particle positions.

The accurate scheme's pressure force on a body is the sum over fluid particles i and body
(dummy) particles j of m^2 (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij (the force that fluid i
exerts on the body; the same pairs push fluid i back). For a pressure field whose surface
integral is known it should give -integral of p n ds: zero for a uniform p, -G pi R^2 (along x)
for p = G (x - x_c). This script evaluates the sum with every density rho0 (the positions'
share alone), with the dummies' pressure either the field's own value at the dummy (the
quadrature alone) or the Shepard mean of the field over the dummy's fluid neighbours (as the
scheme's default wall pressure extrapolates it: quadrature and extrapolation).

    python scripts/pair_force_quadrature.py RUN_DIR [RUN_DIR ...] [--json FILE]

RUN_DIR holds the summary.json and final_state.npz of a run (what ``taichi-sph run`` writes).
The uniform field's error is given as a fraction of the push a uniform p exerts on one half of
the body (2 R p per unit depth), the linear field's as a fraction of its exact force.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def pair_sum(x_fluid, x_dummy, p_fluid, p_dummy, h, mass, rho0) -> np.ndarray:
    """sum_i sum_j m^2 (p_i + p_j) / rho0^2 grad_i W_ij over fluid i and dummies j within 2 h."""
    from taichi_sph.smoothing import kernel_gradients_np
    force = np.zeros(2)
    for xi, pi in zip(x_fluid, p_fluid):
        pair, grad = kernel_gradients_np(xi, x_dummy, h)
        force += (mass * mass / rho0 ** 2 * (pi + p_dummy[pair])[:, None] * grad).sum(0)
    return force


def shepard(x_dummy, x_fluid, p_fluid, h) -> np.ndarray:
    """Each dummy's Shepard mean of p over its fluid neighbours (NaN where it has none)."""
    from taichi_sph.smoothing import wendland_c2_np
    out = np.full(len(x_dummy), np.nan)
    for k, xj in enumerate(x_dummy):
        r = np.hypot(*(x_fluid - xj).T)
        near = r < 2 * h
        if near.any():
            w = wendland_c2_np(r[near] / h, h)
            out[k] = np.sum(w * p_fluid[near]) / np.sum(w)
    return out


def quadrature(x, kind, centre, radius, h, dp, mass, rho0) -> dict:
    """The pair sum's errors for p = 1 and p = x - x_c on these positions (see the module text)."""
    from taichi_sph.state import BODY, FLUID
    fluid = x[kind == FLUID]
    dummies = x[kind == BODY]
    fluid = fluid[np.hypot(*(fluid - centre).T) < radius + 2 * h + dp]
    dummies = dummies[np.hypot(*(dummies - centre).T) > radius - 2 * h - dp]
    out = {}
    fields = {"uniform": (lambda p: np.ones(len(p)), 0.0, 2.0 * radius),
              "linear": (lambda p: p[:, 0] - centre[0], -np.pi * radius ** 2, np.pi * radius ** 2)}
    for name, (field, exact, unit) in fields.items():
        for source in ("field", "shepard"):
            p_dummy = field(dummies) if source == "field" else shepard(dummies, fluid, field(fluid), h)
            keep = np.isfinite(p_dummy)
            f = pair_sum(fluid, dummies[keep], field(fluid), p_dummy[keep], h, mass, rho0)
            out[f"{name}, dummies' p from the {source}"] = {
                "fx": float(f[0]), "exact": exact, "error": float((f[0] - exact) / unit)}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    from taichi_sph.scene import scene_from_dict
    from taichi_sph_apps.validation_io import load_state
    results = {}
    for folder in args.runs:
        rec = load_state(folder)
        try:
            scene = scene_from_dict(json.loads((folder / "summary.json").read_text())["scene"])
        except (OSError, ValueError, KeyError):
            scene = None
        if rec is None or scene is None:
            print(f"pair_force_quadrature: error: {folder}: no readable summary.json and final_state.npz",
                  file=sys.stderr)
            return 2
        body = scene.bodies[0]
        if body.shape != "circle":
            print(f"pair_force_quadrature: error: {folder}: the first body is a {body.shape}, not a circle",
                  file=sys.stderr)
            return 2
        out = quadrature(rec["x"].astype(float), rec["kind"], np.array([body.center_x, body.center_y]),
                         0.5 * body.diameter, scene.h, scene.dp, scene.particle_mass, scene.fluid.rho0)
        results[str(folder)] = {"d_over_dp": body.diameter / scene.dp, "time_s": float(rec["time"]), **out}
        print(f"### {folder} (D/dp {body.diameter / scene.dp:g}, t = {float(rec['time']):.2f} s)\n")
        print("| field, dummies' pressure | F_x | exact | error |\n|---|---|---|---|")
        for name, r in out.items():
            unit = "of 2 R p" if name.startswith("uniform") else "of the exact"
            print(f"| {name} | {r['fx']:+.6f} | {r['exact']:+.6f} | {100 * r['error']:+.2f} % {unit} |")
        print()
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
