"""No slip on a spinning wall, against the exact solution, at several resolutions.

A cylinder (D = 0.2 m) spun impulsively at the spin ratio alpha = omega D / (2 U) in fluid at rest,
in a periodic box 5 D wide (the spin-up test of tests/test_bodies.py), run for ``--time`` seconds
at each D/dp. The flow has an exact axisymmetric solution, v_theta(r, t) from
:func:`taichi_sph_apps.analytic.spin_up_profile` (Batchelor 1967). Two measures, each against it:

- the fluid's mean azimuthal velocity in fixed physical shells r - R in [k, k + 1] x D/8
  (k = 0 .. 3), weighted by r, as a fraction of the surface speed omega R: the shell's lag;
- the angular momentum the wall has put into the fluid, sum over fluid particles of m (x - c) x v,
  over the exact rho int 2 pi r^2 v_theta dr from R outwards: the share of the wall's torque,
  integrated over the run, that the SPH passes on.

Where the lag and the momentum deficit shrink as dp does, the no-slip wall converges, and a
spinning body's Magnus lift (which that near-wall swirl carries) with it. Prints Markdown;
``--json FILE`` writes the numbers.

    python scripts/spin_up_study.py --d-over-dp 8 16 32 --json OUT.json
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

BOX = {"inflow.profile": "none", "domain.periodic_x": "true", "domain.side_walls": "periodic",
       "domain.length": "1.0", "domain.width": "1.0", "body.diameter": "0.2",
       "body.center_x": "0.5", "body.center_y": "0.5", "start.damping_steps": "0", "start.ramp_steps": "0",
       "scheme": "accurate"}
DIAMETER = 0.2
SHELLS = 4            # shells of D/8 from the surface, out to about 1.5 diffusion lengths at 0.5 s
SHELL = DIAMETER / 8


def box_scene(d_over_dp: float, spin: float):
    """The spin-up box at D/dp = ``d_over_dp`` (the scene's own checks apply: SceneError)."""
    from taichi_sph.scene import load_scene
    return load_scene(None, {**BOX, "dp": repr(DIAMETER / d_over_dp), "body.spin": repr(spin)})


def spin_up(scene, spin: float, seconds: float) -> dict:
    """One run of the spin-up box ``scene`` (:func:`box_scene`): the shells' lags and the
    angular-momentum ratio after ``seconds``."""
    from taichi_sph.simulation import Simulation
    from taichi_sph.state import FLUID
    from taichi_sph_apps.analytic import spin_up_profile

    sim = Simulation(scene)
    steps = int(round(seconds / sim.dt))
    start = time.perf_counter()
    sim.run_steps(steps)
    wall = time.perf_counter() - start
    snap = sim.snapshot()
    fluid = snap["kind"] == FLUID
    x = snap["x"][fluid].astype(np.float64) - 0.5
    v = snap["v"][fluid].astype(np.float64)
    r = np.hypot(x[:, 0], x[:, 1])
    radius, nu = DIAMETER / 2, scene.viscosity
    surface_speed = 2.0 * scene.u_ref * spin / DIAMETER * radius   # omega R, omega = 2 alpha U / D
    v_theta = (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]) / r
    # one solve of the exact profile, read at the particles and on the grid of the momentum integral
    # (the annulus R .. the box's inscribed circle, 0.5 m, beyond which the exact swirl is below 1e-6
    # of the surface speed at these times)
    grid = np.linspace(radius, 0.5, 4001)
    exact = spin_up_profile(np.concatenate([r, grid]), radius, surface_speed, nu, sim.time)
    exact_v, exact_grid = exact[: len(r)], exact[len(r):]
    lags = []
    for k in range(SHELLS):
        shell = (r >= radius + k * SHELL) & (r < radius + (k + 1) * SHELL)
        lags.append(float((np.average(exact_v[shell], weights=r[shell])
                           - np.average(v_theta[shell], weights=r[shell])) / surface_speed))
    # angular momentum: SPH over the fluid particles (m r v_theta), exact over the annulus
    sph_l = float(scene.particle_mass * np.sum(r * v_theta))
    integrand = 2.0 * math.pi * grid**2 * exact_grid
    exact_l = float(scene.fluid.rho0 * np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(grid)))
    return {"d_over_dp": scene.l_ref / scene.dp, "dp": scene.dp, "particles": int(sim.particle_count),
            "steps": steps,
            "time_s": float(sim.time), "wall_s": wall, "shell_lag": lags,
            "angular_momentum_ratio": sph_l / exact_l}


def order(coarse: float, fine: float, ratio: float) -> float | None:
    """The observed order p of a deficit that falls from ``coarse`` to ``fine`` as dp falls by
    ``ratio``: coarse / fine = ratio^p."""
    if coarse <= 0 or fine <= 0:
        return None
    return math.log(coarse / fine) / math.log(ratio)


def markdown(rows: list[dict], spin: float, seconds: float) -> str:
    head = " | ".join(f"lag, shell {k}" for k in range(SHELLS))
    lines = [f"Spin-up at alpha = {spin:g}, t = {seconds:g} s: lag = (exact - SPH) / (omega R), shells of "
             f"D/8 from the surface; L = the fluid's angular momentum over the exact",
             "", f"| D/dp | particles | steps | wall s | {head} | 1 - L_SPH / L_exact |",
             "|" + "---|" * (5 + SHELLS)]
    for row in rows:
        lag = " | ".join(f"{value:+.4f}" for value in row["shell_lag"])
        lines.append(f"| {row['d_over_dp']:g} | {row['particles']} | {row['steps']} | {row['wall_s']:.0f} "
                     f"| {lag} | {1.0 - row['angular_momentum_ratio']:+.4f} |")
    for a, b in zip(rows, rows[1:]):
        p = order(1.0 - a["angular_momentum_ratio"], 1.0 - b["angular_momentum_ratio"],
                  b["d_over_dp"] / a["d_over_dp"])
        text = f"{p:.2f}" if p is not None else "n/a (the deficit changes sign or vanishes)"
        lines.append(f"\nD/dp {a['d_over_dp']:g} to {b['d_over_dp']:g}: the momentum deficit's "
                     f"observed order {text}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--d-over-dp", type=float, nargs="+", default=[8.0, 16.0, 32.0])
    parser.add_argument("--spin", type=float, default=0.5, help="alpha = omega D / (2 U)")
    parser.add_argument("--time", type=float, default=0.5, help="seconds of spin-up")
    parser.add_argument("--arch", default="cpu")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    from taichi_sph.scene import SceneError
    scenes = []
    for n in sorted(args.d_over_dp):
        try:
            scenes.append(box_scene(n, args.spin))
        except SceneError as exc:
            print(f"spin_up_study: D/dp {n:g}: {exc}", file=sys.stderr)
            return 2
        if abs(5.0 * n - round(5.0 * n)) > 1e-6:   # the 1 m box is 5 D wide
            print(f"spin_up_study: D/dp {n:g} must divide the 1 m box (D = {DIAMETER} m): "
                  f"{5.0 * n:g} spacings across it", file=sys.stderr)
            return 2
    from taichi_sph.runtime import init_taichi
    init_taichi(args.arch)
    rows = [spin_up(scene, args.spin, args.time) for scene in scenes]
    print(markdown(rows, args.spin, args.time), end="")
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"spin": args.spin, "time_s": args.time, "rows": rows}, out, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
