"""Where the background pressure's share of the body force comes from, read off one final state.

The share is the sum over fluid particles i and body (dummy) particles j of the pair force
m_i m_j P_b (1/rho_i^2 + 1/rho_j^2) grad_i W_ij that P_b alone gives (the accurate scheme's
momentum equation, recorded per step as ``cd_background``). It vanishes for a uniform density
and a particle set that is the same all round the body. This script splits the share of one
instant into:

- the part with the fluid's 1/rho_i^2 and the part with the dummies' 1/rho_j^2;
- the "geometric" sum, every density set to rho0: what the particle positions alone give;
- the share by the angle of the fluid particle around the body, with the gap between the body's
  surface and the nearest fluid particles in each sector.

A circular body only (the gap is measured from its radius); the first body of the scene.

    python scripts/background_share_decomposition.py RUN_DIR [RUN_DIR ...]

RUN_DIR holds the summary.json and final_state.npz of a run of the accurate scheme (what
``taichi-sph run`` writes at the end). The state is the one after the last step, so its share
differs from the last row of the force history by the step's change (0.8 % at 2D-2, D/dp 30).
Prints Markdown.
"""
import json
import sys
from pathlib import Path

import numpy as np

from taichi_sph.scene import scene_from_dict
from taichi_sph.smoothing import kernel_gradients_np
from taichi_sph.state import BODY, FLUID
from taichi_sph_apps.validation_io import load_state

SECTOR_DEG = 30


def decompose(folder: Path) -> dict:
    rec = load_state(folder)
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        summary = None
    if rec is None or summary is None:
        raise ValueError(f"{folder}: no readable summary.json and final_state.npz")
    scene = scene_from_dict(summary["scene"])
    body = scene.bodies[0]
    if body.shape != "circle":
        raise ValueError(f"{folder}: the first body is a {body.shape}, not a circle")
    x, rho, kind = rec["x"].astype(float), rec["rho"].astype(float), rec["kind"]
    rho0, dp, h = scene.fluid.rho0, scene.dp, scene.h
    mass = scene.particle_mass   # the scheme's m, fluid and dummies alike
    p_b = scene.background_pressure
    q_ref = 0.5 * rho0 * scene.u_ref ** 2 * body.diameter     # force of C_D = 1
    centre = np.array([body.center_x, body.center_y])
    radius = body.diameter / 2
    dummies = np.flatnonzero(kind == BODY)
    fluid = np.flatnonzero(kind == FLUID)
    r_fluid = np.hypot(*(x[fluid] - centre).T)
    angle = np.degrees(np.arctan2(*(x[fluid] - centre).T[::-1]))   # 0 = downstream
    near = r_fluid < radius + 2 * h + dp
    parts = {name: np.zeros(2) for name in ("fluid 1/rho_i^2", "dummies' 1/rho_j^2", "geometric (rho0)")}
    n_sectors = 180 // SECTOR_DEG
    by_sector = np.zeros(n_sectors)
    for i, a in zip(fluid[near], angle[near]):
        pair, grad = kernel_gradients_np(x[i], x[dummies], h)      # grad_i W_ij
        on_body_i = mass * mass * p_b * grad.sum(0)            # minus the force on fluid i, per 1/rho^2
        from_fluid = on_body_i / rho[i] ** 2
        from_dummies = mass * mass * p_b * (grad / rho[dummies[pair]][:, None] ** 2).sum(0)
        parts["fluid 1/rho_i^2"] += from_fluid
        parts["dummies' 1/rho_j^2"] += from_dummies
        parts["geometric (rho0)"] += 2.0 * on_body_i / rho0 ** 2
        by_sector[min(int(abs(a) // SECTOR_DEG), n_sectors - 1)] += (from_fluid + from_dummies)[0]
    gap = (r_fluid - radius) / dp
    sectors = []
    for k in range(n_sectors):
        s = (np.abs(angle) >= k * SECTOR_DEG) & (np.abs(angle) < (k + 1) * SECTOR_DEG) & near
        sectors.append({"from_deg": k * SECTOR_DEG, "share_cd": by_sector[k] / q_ref,
                        "min_gap": float(gap[s].min()), "first_layer_gap": float(gap[s & (gap < 1)].mean())})
    total = parts["fluid 1/rho_i^2"] + parts["dummies' 1/rho_j^2"]
    return {"folder": str(folder), "d_over_dp": body.diameter / dp,
            "time_s": float(rec["time"]),
            "p_b_over_rho_u2": p_b / (rho0 * scene.u_ref ** 2),
            "share": total / q_ref, "parts": {k: v / q_ref for k, v in parts.items()},
            "one_sided_push_cd": 2 * p_b / (rho0 * scene.u_ref ** 2), "sectors": sectors}


def main(folders: list[Path]) -> int:
    for folder in folders:
        try:
            out = decompose(folder)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(f"### {out['folder']} (D/dp {out['d_over_dp']:g}, t = {out['time_s']:.2f} s, "
              f"P_b = {out['p_b_over_rho_u2']:.2f} rho U^2)\n")
        print(f"P_b's share at this instant: C_D {out['share'][0]:+.4f}, C_L {out['share'][1]:+.4f}; "
              f"P_b alone pushes each half of the body with C_D {out['one_sided_push_cd']:.2f}.\n")
        print("| part | C_D | C_L |\n|---|---|---|")
        for name, v in out["parts"].items():
            print(f"| {name} | {v[0]:+.4f} | {v[1]:+.4f} |")
        print("\n| sector (deg from downstream) | share C_D | nearest fluid gap / dp "
              "| first-layer gap / dp |")
        print("|---|---|---|---|")
        for s in out["sectors"]:
            print(f"| {s['from_deg']}-{s['from_deg'] + SECTOR_DEG} | {s['share_cd']:+.4f} | "
                  f"{s['min_gap']:.3f} | {s['first_layer_gap']:.3f} |")
        print()
    return 0


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print("usage: python scripts/background_share_decomposition.py RUN_DIR [RUN_DIR ...]",
              file=sys.stderr)
        sys.exit(2)
    sys.exit(main([Path(a) for a in sys.argv[1:]]))
