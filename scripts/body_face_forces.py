"""Where on a body its drag comes from: the time-mean pressure and viscous force on each side of
one body (front, top, rear, bottom), from the force every fluid particle exerts on the body's
particles (the `body_force_i` the force sum adds up), summed by side and averaged over the steps
after --from; and each side's parts in --bins bins along it (x for the top and bottom, y for the
front and rear: where along a square's side its viscous drag comes from).

    python scripts/body_face_forces.py SCENE.toml --from 25 [--set KEY=VALUE ...] [--every 20]
                                       [--json FILE] [--out RUN_FOLDER] [--bins 10] [--layer 1]

A fluid particle belongs to the side it faces: the side of the body's axis-aligned box (the
body frame's, for a rotated body) whose outward direction is nearest to the particle's direction
from the body's centre, scaled by the box's half-extents (for a square, the nearest face; for a
circle, the quarter around the axis). The four sides' sums add up to the body's force history
(the script prints both). Coefficients on the scene's U and D, as taichi-sph reports them.

Why: on a no-slip wall the viscous normal stress 2 mu du_n/dn vanishes (du_n/dn = -du_t/dt = 0
there, by continuity), so a continuum's viscous drag on a square comes from its top and bottom
faces only; a viscous x-force on the front or rear face is the discretisation's (the grid
solution books one of the same size: scripts/openfoam_square_channel.py wall-shear), and the
sides' bins show where along them the shear differs.

The surface pressure: the time-mean pressure of the fluid particles in the layer next to the body
(signed distance from its outline at most --layer dp), binned by the angle about the body's
centre (5-degree bins, 0 the rear, 180 the front), as C_p = p / (1/2 rho U^2). A weakly
compressible code's pressure carries a level of its own (its background pressure, the density
the inflow and outflow settle at), so the profile is compared with another code's after both are
referred to their own front stagnation pressure (:func:`referenced_profile`); for a circle,
:func:`quarter_pressure_drag` then integrates each quarter's share of the pressure drag from it,
which a constant pressure level does not move (the per-side force sums above do move with it),
and :func:`quarter_pressure_lift` each quarter's share of the pressure lift.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

SIDES = ("front", "top", "rear", "bottom")
ANGLE_BIN_DEG = 5.0          # the surface pressure profile's bins (edges at multiples of it)
N_ANGLE_BINS = int(360.0 / ANGLE_BIN_DEG)
STAGNATION_DEG = (170.0, 190.0)   # the front bins whose mean is the profile's reference
# each quarter's angles (degrees about the centre, 0 the rear) as the sides above assign a circle
QUARTER_DEG = {"rear": (-45.0, 45.0), "top": (45.0, 135.0), "front": (135.0, 225.0),
               "bottom": (225.0, 315.0)}


def angle_bin(local: np.ndarray) -> np.ndarray:
    """The 5-degree bin (0 .. 71, bin k over [5k, 5k + 5) degrees from the +x axis,
    counter-clockwise) of body-frame points."""
    angle = np.degrees(np.arctan2(local[:, 1], local[:, 0])) % 360.0
    return np.minimum((angle / ANGLE_BIN_DEG).astype(int), N_ANGLE_BINS - 1)


def bin_centres_deg() -> np.ndarray:
    return (np.arange(N_ANGLE_BINS) + 0.5) * ANGLE_BIN_DEG


def referenced_profile(cp: np.ndarray) -> np.ndarray:
    """A 5-degree C_p profile less its front stagnation value (the mean of its bins within
    STAGNATION_DEG): C_p(theta) - C_p(front), free of the pressure's level."""
    centres = bin_centres_deg()
    front = (centres > STAGNATION_DEG[0]) & (centres < STAGNATION_DEG[1])
    return cp - np.mean(cp[front])


def quarter_pressure_drag(cp: np.ndarray) -> dict:
    """Each quarter's share of a circle's pressure C_D from its C_p profile (5-degree bins):
    C_D,p = -(1/2) integral of C_p cos(theta) d theta (the force -p n R d theta on U^2 D / 2),
    bin by bin; the quarters' sum is the pressure C_D, which a constant in C_p leaves alone."""
    return _quarter_pressure_force(cp, lift=False)


def quarter_pressure_lift(cp: np.ndarray) -> dict:
    """The same for the pressure C_L: -(1/2) integral of C_p sin(theta) d theta per quarter (on
    a spinning cylinder, where along the surface its Magnus lift comes from); a constant in C_p
    moves the top and bottom quarters by -+ sqrt(2)/2 of it and leaves their sum alone."""
    return _quarter_pressure_force(cp, lift=True)


def _quarter_pressure_force(cp: np.ndarray, lift: bool) -> dict:
    angle = bin_centres_deg()
    centres, step = np.radians(angle), np.radians(ANGLE_BIN_DEG)
    bin_lo, bin_hi = centres - 0.5 * step, centres + 0.5 * step
    # the exact integral of cos (drag) or sin (lift) over each bin, C_p constant in it
    weight = (np.cos(bin_lo) - np.cos(bin_hi)) if lift else (np.sin(bin_hi) - np.sin(bin_lo))
    share = -0.5 * cp * weight
    out = {}
    for side, (lo, hi) in QUARTER_DEG.items():
        on = ((angle - lo) % 360.0) < (hi - lo)
        out[side] = float(share[on].sum())
    out["all"] = float(share.sum())
    return out


def side_of(local: np.ndarray, half_x: float, half_y: float) -> np.ndarray:
    """0 front (-x), 1 top (+y), 2 rear (+x), 3 bottom (-y) of points in the body frame, by the
    larger of |x| / half_x and |y| / half_y."""
    along_x = np.abs(local[:, 0]) / half_x >= np.abs(local[:, 1]) / half_y
    return np.where(along_x, np.where(local[:, 0] < 0, 0, 2), np.where(local[:, 1] > 0, 1, 3))


def bin_along(x: np.ndarray, half: float, bins: int) -> np.ndarray:
    """The bin (0 .. bins - 1) of each body-frame x in [-half, half], the ends taking what lies beyond."""
    return np.clip(((x + half) / (2.0 * half) * bins).astype(int), 0, bins - 1)


class FaceSums:
    """The running per-side sums of one body's pressure and viscous force (x, y)."""

    def __init__(self, body, body_index: int, start: float, scale: float, bins: int = 10,
                 layer: float = 0.0, cp_scale: float = 0.0):
        from taichi_sph.shapes import body_shape
        self.shape = body_shape(body)
        self.half = np.max(np.abs(self.shape.to_local(self.shape.outline())), axis=0)
        self.k, self.start, self.scale = body_index, start, scale
        self.bins = bins
        # side x bin along it (x for top and bottom, y for front and rear) x (p_x, p_y, v_x, v_y);
        # the sides' and the body's sums are its sums over bins and sides
        self.along = np.zeros((4, bins, 4))
        self.samples = 0
        # the surface pressure: per 5-degree bin, the sum of p and the count of the particles in the
        # layer (signed distance <= layer), over the samples; none where layer is 0
        self.layer, self.cp_scale = layer, cp_scale
        self.p_sum = np.zeros(N_ANGLE_BINS)
        self.p_count = np.zeros(N_ANGLE_BINS)

    def add(self, sim) -> None:
        if sim.time < self.start:
            return
        from taichi_sph.scheme_base import FORCE_PARTS
        from taichi_sph.state import FLUID
        n = sim.particle_count
        x = sim.state.p.x.to_numpy()[:n]
        kind = sim.state.p.kind.to_numpy()[:n]
        force = sim.scheme.body_force_i.to_numpy()[:n, FORCE_PARTS * self.k:FORCE_PARTS * self.k + 4]
        fluid = (kind == FLUID) & np.any(force != 0.0, axis=1)
        local = self.shape.to_local(x[fluid])
        side = side_of(local, self.half[0], self.half[1])
        for s in range(4):   # top and bottom binned by their particles' x, front and rear by y
            on = side == s
            axis = 0 if s in (1, 3) else 1
            b = bin_along(local[on, axis], self.half[axis], self.bins)
            np.add.at(self.along[s], b, force[fluid][on])
        if self.layer > 0.0:
            self._add_surface_pressure(sim, x, kind == FLUID, n)
        self.samples += 1

    def _add_surface_pressure(self, sim, x, fluid, n) -> None:
        near = fluid & (self.shape.signed_distance(x) <= self.layer)
        rho = sim.state.p.rho.to_numpy()[:n][near]
        pressure = sim.state.p_over_rho2.to_numpy()[:n][near] * rho * rho
        k = angle_bin(self.shape.to_local(x[near]))
        np.add.at(self.p_sum, k, pressure)
        np.add.at(self.p_count, k, 1.0)

    def table(self) -> dict:
        if not self.samples:
            return {"status": f"no step after t = {self.start:g}"}
        along = self.along / self.samples * self.scale
        mean = along.sum(axis=1)
        out = {side: {"cd_pressure": mean[s, 0], "cl_pressure": mean[s, 1], "cd_viscous": mean[s, 2],
                      "cl_viscous": mean[s, 3]} for s, side in enumerate(SIDES)}
        total = mean.sum(axis=0)
        out["all"] = {"cd_pressure": total[0], "cl_pressure": total[1], "cd_viscous": total[2],
                      "cl_viscous": total[3]}
        edges = np.linspace(-1.0, 1.0, self.bins + 1)
        out["along"] = {"x_over_side": list(0.5 * edges), "note": "bins of the body-frame x (top, "
                        "bottom: -0.5 the front corner) or y (front, rear: -0.5 the bottom corner) over "
                        "the side; particles beyond go to the end bins",
                        **{side: {"cd_viscous": list(along[s, :, 2]), "cd_pressure": list(along[s, :, 0])}
                           for s, side in enumerate(SIDES)}}
        out["samples"] = self.samples
        if self.layer > 0.0:
            out["surface_pressure"] = self.surface_pressure()
        return out

    def surface_pressure(self) -> dict:
        """The profile's bins: C_p, C_p less its front value, and the particle samples in each;
        for a circle each quarter's pressure C_D from the referenced profile, and from the
        unreferred one (with the run's own pressure level, as the side sums of the pair forces
        have it: the two side by side say where the pair sum differs from the near-wall
        pressure)."""
        if np.any(self.p_count == 0):
            return {"status": f"{int(np.sum(self.p_count == 0))} angle bins had no particle in the layer"}
        cp = self.p_sum / self.p_count * self.cp_scale
        rel = referenced_profile(cp)
        out = {"angle_deg": list(bin_centres_deg()), "cp": list(cp), "cp_minus_front": list(rel),
               "samples": list(self.p_count), "layer_m": self.layer,
               "note": "fluid particles within layer_m of the outline; angle about the centre, 0 the rear"}
        from taichi_sph.shapes import Circle
        if isinstance(self.shape, Circle):
            out["quarter_cd_pressure"] = quarter_pressure_drag(rel)
            out["quarter_cd_pressure_unreferred"] = quarter_pressure_drag(cp)
            out["quarter_cl_pressure"] = quarter_pressure_lift(rel)
        return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", type=Path)
    parser.add_argument("--from", dest="start", type=float, required=True, help="start of the average [s]")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--every", type=int, default=20, help="sample every this many steps")
    parser.add_argument("--body", type=int, default=0, help="which body (0 the first)")
    parser.add_argument("--bins", type=int, default=10, help="bins along the top and bottom sides")
    parser.add_argument("--layer", type=float, default=1.0,
                        help="the surface pressure's layer next to the body [dp]; 0 leaves it out")
    parser.add_argument("--arch", default="cpu")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None,
                        help="also write the run's summary.json, forces.csv and final state here")
    args = parser.parse_args(argv)
    import taichi_sph
    from taichi_sph.scene import SceneError, parse_overrides
    try:
        scene = taichi_sph.load_scene(args.scene, parse_overrides(args.overrides))
    except (SceneError, OSError) as exc:
        parser.error(str(exc))
    if not 0 <= args.body < len(scene.bodies):
        parser.error(f"--body {args.body}: the scene has {len(scene.bodies)} bodies")
    taichi_sph.init(args.arch)
    # on the chosen body's own diameter, as the run's per-body coefficients are
    scale = 1.0 / (0.5 * scene.fluid.rho0 * scene.u_ref ** 2 * scene.bodies[args.body].diameter)
    if args.bins < 1:
        parser.error(f"--bins {args.bins}: needs at least 1")
    if args.layer < 0.0:
        parser.error(f"--layer {args.layer}: needs 0 or more")
    sums = FaceSums(scene.bodies[args.body], args.body, args.start, scale, args.bins,
                    layer=args.layer * scene.dp, cp_scale=1.0 / (0.5 * scene.fluid.rho0 * scene.u_ref ** 2))
    summary = taichi_sph.run(scene, callback=sums.add, every=args.every, out=args.out)
    table = sums.table()
    bodies = summary.get("bodies") or []
    run = bodies[args.body] if len(bodies) > args.body else summary   # the chosen body's coefficients
    print(f"{scene.name}: per side of body {scene.body_names[args.body]}, t >= {args.start:g} s, "
          f"{table.get('samples', 0)} samples; run C_D {run.get('cd')}, pressure "
          f"{run.get('cd_pressure')}, viscous {run.get('cd_viscous')}\n")
    print("| side | C_D pressure | C_D viscous | C_L pressure | C_L viscous |\n|---|---|---|---|---|")
    for side in SIDES + ("all",):
        if side in table:
            r = table[side]
            print(f"| {side} | {r['cd_pressure']:.4f} | {r['cd_viscous']:.4f} | {r['cl_pressure']:.4f} | "
                  f"{r['cl_viscous']:.4f} |")
    if "along" in table:
        a, e = table["along"], table["along"]["x_over_side"]
        print("\n| x or y / side | top C_D viscous | bottom | front | rear |\n|---|---|---|---|---|")
        for k in range(args.bins):
            print(f"| {e[k]:+.2f} to {e[k + 1]:+.2f} | "
                  + " | ".join(f"{a[n]['cd_viscous'][k]:.4f}" for n in ("top", "bottom", "front", "rear"))
                  + " |")
    profile = table.get("surface_pressure", {})
    if "quarter_cd_pressure" in profile:
        q = profile["quarter_cd_pressure"]
        print("\nPressure C_D by quarter from the surface pressure referred to the front stagnation value: "
              + ", ".join(f"{side} {q[side]:+.4f}" for side in SIDES) + f"; all {q['all']:+.4f}")
        q = profile["quarter_cl_pressure"]
        print("Pressure C_L by quarter from the same profile: "
              + ", ".join(f"{side} {q[side]:+.4f}" for side in SIDES) + f"; all {q['all']:+.4f}")
        level = profile["quarter_cd_pressure_unreferred"]
        print("\n| side | pair force sum | near-wall pressure (the run's level) | difference |\n"
              "|---|---|---|---|")
        for side in SIDES + ("all",):
            print(f"| {side} | {table[side]['cd_pressure']:+.4f} | {level[side]:+.4f} | "
                  f"{table[side]['cd_pressure'] - level[side]:+.4f} |")
    elif "status" in profile:
        print(f"\nsurface pressure: {profile['status']}")
    if args.json is not None:
        run = {**{k: run.get(k) for k in ("cd", "cd_pressure", "cd_viscous", "st")},
               "status": summary.get("status")}
        args.json.write_text(json.dumps({"scene": str(args.scene), "overrides": args.overrides,
                                         "from": args.start, "sides": table, "run": run}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
