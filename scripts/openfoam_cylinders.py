"""A grid reference for a taichi-sph scene of circular cylinders in a channel (issue 14): the same
channel, bodies, inflow, walls and motion, solved with OpenFOAM's pimpleFoam on a structured
O-grid mesh, systematically refined. For the tandem cylinders and the rotating cylinder, whose
published values are for an unbounded domain (or were not found in a text we could read), this
gives a reference of exactly the confinement the SPH scene runs, computed outside the project's
code (OpenFOAM v1912, Debian's package `openfoam`), as ../shared/reference was.

    python scripts/openfoam_cylinders.py run SCENE.toml OUT --cells-around 96 [--set body.spin=1.5]
                                         [--t-end 37.5]
    python scripts/openfoam_cylinders.py summarise OUT [OUT ...] [--from 22.5] [--json FILE]
    python scripts/openfoam_cylinders.py run SCENE.toml OUT --cells-around 96 --wall-shear-from 22.5
    python scripts/openfoam_cylinders.py wall-shear OUT [--bins 10] [--json FILE]

What is taken from the scene: the channel (length, width; side walls free-slip -> OpenFOAM `slip`,
no-slip -> `noSlip`), the inflow at x = 0 (uniform U, or with `inflow.profile = "parabolic"` the
plane-Poiseuille profile 6 U y (W - y) / W^2 of mean U, as the SPH inflow's; p = 0 and
inletOutlet velocity at x = length), the viscosity (nu = U D / Re), and every body, which must
be a circle; all bodies on one line across the stream (the same centre y), each spinning at its
own omega = 2 U alpha / D (counter-clockwise for alpha > 0; OpenFOAM's `rotatingWallVelocity`).
The prescribed spin is applied from t = 0 (the SPH scene ramps it in; only the window after the
start-up is compared).

The mesh: around each cylinder a square box of half-side b (1.5 D, or half the gap to the next
cylinder when that is less) cut into four O-grid blocks, the circle's quarter arcs against the
box's sides, radially graded to a first cell of 0.96 D / N at the wall for N = --cells-around
cells around the circle; the rest of the channel in rectangular blocks, graded away from the
boxes. Every level keeps the base mesh's (N = 96) expansion ratios and scales every cell count
by N / 96, so the levels refine one another by the ratio of their N (Richardson over three).

`summarise` gives, per case and per body, mean C_D and mean C_L (each with its pressure and
viscous parts), the C_L amplitude and St (from that body's lift over whole periods after --from;
the mean alone when its lift does not oscillate), all on U and D as taichi-sph reports them, and the
Richardson extrapolation and observed order over the three finest levels.

`run --wall-shear-from T` also averages the wall shear stress on every cylinder from t = T;
`wall-shear` then gives each cylinder's time-mean viscous drag per quarter (front, top, rear,
bottom: the quarter around each axis, as scripts/body_face_forces.py assigns a circle's
particles) and in --bins bins along each quarter (x for the top and bottom, y for the front and
rear, over [-R, R]), to set beside body_face_forces.py's, and checks their sum against the
forces function object's viscous drag; and each quarter's viscous lift (on a spinning cylinder
the shear differs between the side moving with the stream and the side against it). It also gives
the time-mean surface pressure in body_face_forces.py's 5-degree bins (C_p on 1/2 U^2, and less
its front stagnation value) and each quarter's share of the pressure drag and of the pressure lift
from it, the comparison that a weakly compressible code's own pressure level does not spoil (see
body_face_forces.py).
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from body_face_forces import (ANGLE_BIN_DEG, SIDES, bin_along, bin_centres_deg,  # noqa: E402
                              quarter_pressure_drag, quarter_pressure_lift, referenced_profile, side_of)
from openfoam_case import (FV_SCHEMES, averaged_since, binned_integral, centres,  # noqa: E402
                           control_dict, face_edges, fv_solution, geometric_ratio, header, laminar_fluid,
                           latest_wall_shear_mean, load_forces, patch_face_centres, patch_values,
                           period_coefficients, read_scalars,
                           richardson_levels, run_solver, run_tool, steady_coefficients, vector_list,
                           wall_shear_mean, write_levels_json)

PROG = "openfoam_cylinders"
BASE_N = 96                 # cells around a circle in the base mesh
FIRST_CELL = 0.96           # the first radial cell at the wall, in D / N
BOX_HALF = 1.5              # the O-grid box's half-side, in D
RADIAL_GROWTH = 1.1         # the base mesh's cell-to-cell growth from the wall to the box
OUTER_GROWTH = 1.08         # the base mesh's cell-to-cell growth away from the boxes
OUTER_MAX = {"side": 0.5, "up": 0.5, "down": 0.25}   # and its largest cell there, in D


class CaseError(ValueError):
    """A scene that this script cannot mesh; the message is one line."""


def channel_from_scene(scene) -> dict:
    """The channel's geometry, flow and bodies from a loaded taichi_sph Scene."""
    if scene.inflow.profile not in ("uniform", "parabolic") or scene.domain.periodic_x:
        raise CaseError(f"needs a uniform or parabolic inflow, not {scene.inflow.profile!r}")
    if scene.domain.side_walls not in ("free_slip", "no_slip"):
        raise CaseError(f"side walls {scene.domain.side_walls!r}: only free_slip or no_slip")
    bodies = []
    for name, b in zip(scene.body_names, scene.bodies):
        if b.shape != "circle":
            raise CaseError(f"body {name!r} is a {b.shape}: only circles")
        if b.heave_amplitude > 0.0:
            raise CaseError(f"body {name!r} heaves: only fixed or spinning cylinders")
        bodies.append({"name": name, "x": b.center_x, "y": b.center_y, "d": b.diameter,
                       "omega": 2.0 * scene.u_ref * b.spin / b.diameter, "spin": b.spin})
    if not bodies:
        raise CaseError("the scene has no body")
    if len({round(b["y"], 12) for b in bodies}) != 1 or len({round(b["d"], 12) for b in bodies}) != 1:
        raise CaseError("the bodies must share one diameter and one centre y")
    bodies.sort(key=lambda b: b["x"])
    return {"length": scene.domain.length, "width": scene.domain.width,
            "walls": scene.domain.side_walls, "u": scene.u_ref, "nu": scene.viscosity,
            "profile": scene.inflow.profile,
            "d": bodies[0]["d"], "yc": bodies[0]["y"], "bodies": bodies}


def _cells(length: float, first: float, growth: float, largest: float) -> int:
    """Cells of a block of this length whose first cell is ``first`` and whose cells grow by
    ``growth`` up to ``largest`` (then even): the base mesh's count, at least one."""
    n, covered, cell = 0, 0.0, first
    while covered < length:
        covered += cell
        cell = min(cell * growth, largest)
        n += 1
    return max(1, n)


def block_mesh_dict(channel: dict, n_around: int) -> str:
    """The channel's blocks at N = n_around cells around each circle (a multiple of 4)."""
    if n_around % 4:
        raise CaseError("--cells-around must be a multiple of 4")
    d, yc, bodies = channel["d"], channel["yc"], channel["bodies"]
    r = 0.5 * d
    b = BOX_HALF * d
    for left, right in zip(bodies, bodies[1:]):
        if right["x"] - left["x"] <= d * 1.2:
            raise CaseError(f"bodies {left['name']!r} and {right['name']!r} are too close to mesh")
        b = min(b, 0.5 * (right["x"] - left["x"]))
    if bodies[0]["x"] - b <= 0 or bodies[-1]["x"] + b >= channel["length"] or yc - b <= 0 \
            or yc + b >= channel["width"]:
        raise CaseError("a body's O-grid box does not fit in the channel")
    scale = n_around / BASE_N
    n_t = n_around // 4
    # x columns: upstream, then per body its box and the gap to the next, then downstream
    xs = [0.0]
    kinds = []
    for k, body in enumerate(bodies):
        if body["x"] - b > xs[-1] + 1e-12:
            xs.append(body["x"] - b)
            kinds.append("up" if k == 0 else "gap")
        xs.append(body["x"] + b)
        kinds.append("box")
    xs.append(channel["length"])
    kinds.append("down")
    ys = [0.0, yc - b, yc + b, channel["width"]]
    box_cell = 2 * b / (BASE_N // 4)             # the base mesh's cell along a box side
    first_radial = FIRST_CELL * d / BASE_N

    def outer(length, kind):
        """(cells, expansion last/first) of an outer block growing away from the boxes."""
        if kind == "gap":
            n_base = max(1, round(length / box_cell))
            return max(1, round(n_base * scale)), 1.0
        n_base = _cells(length, box_cell, OUTER_GROWTH, OUTER_MAX[kind] * d)
        q = geometric_ratio(length, box_cell, n_base)
        return max(1, round(n_base * scale)), q ** (n_base - 1)

    nx, gx = [], []
    for i, kind in enumerate(kinds):
        if kind == "box":
            nx.append(n_t)
            gx.append(1.0)
            continue
        n, e = outer(xs[i + 1] - xs[i], "down" if kind == "down" else kind)
        nx.append(n)
        gx.append(1.0 / e if kind == "up" else e)   # "up" grows towards x = 0
    n_low, e_low = outer(ys[1], "side")
    n_high, e_high = outer(ys[3] - ys[2], "side")
    ny, gy = [n_low, n_t, n_high], [1.0 / e_low, 1.0, e_high]
    # the O-grid's radial blocks: from the circle to the box side (b - r at the side's middle)
    n_r_base = max(8, round(math.log(1.0 + (b - r) / first_radial * (RADIAL_GROWTH - 1.0))
                            / math.log(RADIAL_GROWTH)))
    q_r = geometric_ratio(b - r, first_radial, n_r_base)
    n_r = max(2, round(n_r_base * scale))
    e_r = q_r ** (n_r_base - 1)

    nxs = len(xs)
    vertices: list[str] = []

    def grid(i, j, k):
        return k * (nxs * 4) + j * nxs + i

    for k in (0, 1):
        for j in range(4):
            for i in range(nxs):
                vertices.append(f"    ({xs[i]:.10g} {ys[j]:.10g} {k})")
    circle_vertex = {}   # (body, corner, k) -> index; corners 0..3 at -45, 45, 135, 225 degrees
    for m, body in enumerate(bodies):
        for c, ang in enumerate((-45.0, 45.0, 135.0, 225.0)):
            for k in (0, 1):
                a = math.radians(ang)
                circle_vertex[m, c, k] = len(vertices)
                vertices.append(f"    ({body['x'] + r * math.cos(a):.10g} {yc + r * math.sin(a):.10g} {k})")
    blocks, edges = [], []
    fronts, backs = [], []
    walls_low, walls_high, inlet, outlet = [], [], [], []
    cylinder_faces: dict[str, list[str]] = {b_["name"]: [] for b_ in bodies}
    box_column = [i for i, kind in enumerate(kinds) if kind == "box"]

    def hexa(v, n1, n2, g1, g2):
        blocks.append(f"    hex ({' '.join(map(str, v))}) ({n1} {n2} 1) simpleGrading ({g1:.8g} {g2:.8g} 1)")
        fronts.append(f"({v[0]} {v[3]} {v[2]} {v[1]})")
        backs.append(f"({v[4]} {v[5]} {v[6]} {v[7]})")

    for j in range(3):
        for i in range(nxs - 1):
            if j == 1 and kinds[i] == "box":
                continue
            v = [grid(i, j, 0), grid(i + 1, j, 0), grid(i + 1, j + 1, 0), grid(i, j + 1, 0),
                 grid(i, j, 1), grid(i + 1, j, 1), grid(i + 1, j + 1, 1), grid(i, j + 1, 1)]
            hexa(v, nx[i], ny[j], gx[i], gy[j])
            if i == 0:
                inlet.append(f"({v[0]} {v[4]} {v[7]} {v[3]})")
            if i == nxs - 2:
                outlet.append(f"({v[1]} {v[2]} {v[6]} {v[5]})")
            if j == 0:
                walls_low.append(f"({v[0]} {v[1]} {v[5]} {v[4]})")
            if j == 2:
                walls_high.append(f"({v[3]} {v[7]} {v[6]} {v[2]})")
    for m, (body, i) in enumerate(zip(bodies, box_column)):
        # box corners counter-clockwise from the lower right, as the circle's: -45, 45, 135, 225
        corners = [(i + 1, 1), (i + 1, 2), (i, 2), (i, 1)]
        for c in range(4):
            c2 = (c + 1) % 4
            v = [circle_vertex[m, c, 0], grid(*corners[c], 0), grid(*corners[c2], 0), circle_vertex[m, c2, 0],
                 circle_vertex[m, c, 1], grid(*corners[c], 1), grid(*corners[c2], 1), circle_vertex[m, c2, 1]]
            hexa(v, n_r, n_t, e_r, 1.0)
            cylinder_faces[body["name"]].append(f"({v[0]} {v[4]} {v[7]} {v[3]})")
            mid = math.radians(-45.0 + 90.0 * c + 45.0)
            for k in (0, 1):
                edges.append(f"    arc {circle_vertex[m, c, k]} {circle_vertex[m, c2, k]} "
                             f"({body['x'] + r * math.cos(mid):.10g} {yc + r * math.sin(mid):.10g} {k})")

    def patch(name, kind, faces):
        return f"    {name}\n    {{\n        type {kind};\n        faces\n        (\n" + "".join(
            f"            {f}\n" for f in faces) + "        );\n    }\n"

    wall_kind = "wall" if channel["walls"] == "no_slip" else "patch"
    boundary = (patch("inlet", "patch", inlet) + patch("outlet", "patch", outlet)
                + patch("walls", wall_kind, walls_low + walls_high)
                + "".join(patch(name, "wall", faces) for name, faces in cylinder_faces.items())
                + patch("frontAndBack", "empty", fronts + backs))
    return (header("dictionary", "blockMeshDict") + "scale 1;\n\nvertices\n(\n" + "\n".join(vertices)
            + "\n);\n\nblocks\n(\n" + "\n".join(blocks) + "\n);\n\nedges\n(\n" + "\n".join(edges)
            + "\n);\n\nboundary\n(\n" + boundary + ");\n")


def inflow_speed(channel: dict, y: np.ndarray) -> np.ndarray:
    """u(y) at the inlet: U, or the parabola 6 U y (W - y) / W^2 (taichi_sph.open_boundaries')."""
    u, width = channel["u"], channel["width"]
    if channel.get("profile", "uniform") == "parabolic":
        return 6.0 * u * y * (width - y) / width ** 2
    return np.full(len(y), u)


def write_fields(case: Path, channel: dict, cells: np.ndarray, inlet: np.ndarray) -> None:
    """U: the inflow's u(y) everywhere (at the ``inlet`` face centres on the inlet), with a small
    transverse kick behind the last cylinder (off the mirror symmetry: it sheds sooner; the kick
    leaves the channel long before the window); p = 0."""
    u, d, yc = channel["u"], channel["d"], channel["yc"]
    last = channel["bodies"][-1]
    kick = 0.1 * u * np.exp(-(((cells[:, 0] - last["x"] - 2 * d) / d) ** 2 + ((cells[:, 1] - yc) / d) ** 2))
    velocity = np.column_stack([inflow_speed(channel, cells[:, 1]), kick])
    if channel.get("profile", "uniform") == "parabolic":
        inlet_u = vector_list(np.column_stack([inflow_speed(channel, inlet[:, 1]), np.zeros(len(inlet))]))
    else:
        inlet_u = f"uniform ({u:.10g} 0 0)"
    walls = "slip" if channel["walls"] == "free_slip" else "noSlip"
    cylinders_u = "".join(
        f"    {b['name']} {{ type noSlip; }}\n" if b["omega"] == 0.0 else
        f"    {b['name']} {{ type rotatingWallVelocity; origin ({b['x']:.10g} {yc:.10g} 0); axis (0 0 1); "
        f"omega {b['omega']:.10g}; value uniform (0 0 0); }}\n" for b in channel["bodies"])
    cylinders_p = "".join(f"    {b['name']} {{ type zeroGradient; }}\n" for b in channel["bodies"])
    (case / "0" / "U").write_text(
        header("volVectorField", "U", "0") + "dimensions [0 1 -1 0 0 0 0];\n"
        + "internalField " + vector_list(velocity) + ";\n" + "boundaryField\n{\n"
        + f"    inlet {{ type fixedValue; value {inlet_u}; }}\n"
        + f"    outlet {{ type inletOutlet; inletValue uniform (0 0 0); value uniform ({u:.10g} 0 0); }}\n"
        + f"    walls {{ type {walls}; }}\n" + cylinders_u + "    frontAndBack { type empty; }\n}\n")
    (case / "0" / "p").write_text(
        header("volScalarField", "p", "0") + "dimensions [0 2 -2 0 0 0 0];\n"
        "internalField uniform 0;\nboundaryField\n{\n    inlet { type zeroGradient; }\n"
        "    outlet { type fixedValue; value uniform 0; }\n    walls { type zeroGradient; }\n"
        + cylinders_p + "    frontAndBack { type empty; }\n}\n")


NON_ORTHOGONAL_CORRECTORS = 1   # the O-grid's corners (openfoam_case.fv_solution); 0 until 2026-12-25


def run(scene_path: Path, overrides: dict, case: Path, n_around: int, t_end: float | None,
        wall_shear_from: float | None = None,
        non_orthogonal_correctors: int = NON_ORTHOGONAL_CORRECTORS) -> None:
    from taichi_sph.scene import SceneError, load_scene
    try:
        scene = load_scene(scene_path, overrides)
        channel = channel_from_scene(scene)
        mesh = block_mesh_dict(channel, n_around)
    except (SceneError, CaseError, OSError) as exc:
        raise SystemExit(f"{PROG}: error: {exc}") from None
    if shutil.which("pimpleFoam") is None:
        raise SystemExit(f"{PROG}: pimpleFoam not found (apt-get install openfoam)")
    t_end = t_end if t_end is not None else 150.0 * channel["d"] / channel["u"]
    fresh = not (case / "constant" / "polyMesh" / "owner").exists()
    for sub in ("system", "constant", "0"):
        (case / sub).mkdir(parents=True, exist_ok=True)
    (case / "system" / "blockMeshDict").write_text(mesh)
    forces = {f"forces_{b['name']}": (b["name"], (b["x"], channel["yc"])) for b in channel["bodies"]}
    dt = 0.1 * FIRST_CELL * channel["d"] / n_around / channel["u"]
    patches = " ".join(b["name"] for b in channel["bodies"])
    (case / "system" / "controlDict").write_text(
        control_dict(t_end, dt, forces, write_interval=10.0 * channel["d"] / channel["u"],
                     extra="" if wall_shear_from is None else wall_shear_mean(patches, wall_shear_from)))
    (case / "system" / "fvSchemes").write_text(FV_SCHEMES)
    (case / "system" / "fvSolution").write_text(fv_solution(non_orthogonal_correctors))
    laminar_fluid(case, channel["nu"])
    (case / "case.json").write_text(json.dumps({"scene": str(scene_path), "overrides": overrides,
                                                "cells_around": n_around, "t_end": t_end,
                                                "non_orthogonal_correctors": non_orthogonal_correctors,
                                                "channel": channel}, indent=1))
    if fresh:
        run_tool(["blockMesh"], case, "blockMesh.log", PROG)
        run_tool(["checkMesh"], case, "checkMesh.log", PROG)
        write_fields(case, channel, *centres(case, PROG))
    run_solver(case, PROG)


def coefficients(case: Path, start: float) -> dict:
    """Per body: its coefficients on U and D (per unit depth, rho = 1) after ``start``, over whole
    periods of its own lift, or its plain means when that lift has fewer than three periods."""
    meta = json.loads((case / "case.json").read_text())
    channel = meta["channel"]
    force_scale = 1.0 / (0.5 * channel["u"] ** 2 * channel["d"])
    time_scale = channel["d"] / channel["u"]
    out = {"case": str(case), "cells_around": meta["cells_around"], "bodies": {}}
    for body in channel["bodies"]:
        f = load_forces(case, f"forces_{body['name']}")
        c = period_coefficients(f, start, force_scale, time_scale)
        if "status" in c:
            c = {**steady_coefficients(f, start, force_scale), "st": None, "note": c["status"]}
        out["bodies"][body["name"]] = c
    return out


FACES_START = -0.75 * math.pi   # the O-grid blocks' corner at -135 degrees: a face edge


def faces_by_angle(at: np.ndarray, centre: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A circle's faces centred at ``at`` (each centre at its face's mid-angle) in angle order from
    FACES_START: their centres relative to ``centre``, the order, and the faces' edges in angle
    (radians, openfoam_case.face_edges); ValueError where the faces do not tile the circle."""
    local = at[:, :2] - np.asarray(centre)
    angle = (np.arctan2(local[:, 1], local[:, 0]) - FACES_START) % (2.0 * math.pi) + FACES_START
    order = np.argsort(angle)
    edges = face_edges(FACES_START, angle[order])
    if abs(edges[-1] - (FACES_START + 2.0 * math.pi)) > math.radians(1e-3):
        raise ValueError(f"the faces do not tile the circle (last edge {math.degrees(edges[-1]):.4f} deg)")
    return local, order, edges


def quarter_drag(tau: np.ndarray, at: np.ndarray, centre: tuple[float, float], radius: float,
                 scale: float, bins: int) -> dict:
    """One circle's time-mean viscous C_D (and C_L) per quarter and C_D in ``bins`` bins along each, from the
    wall shear stress ``tau`` (OpenFOAM's, so the traction on the body is -tau) on faces centred
    at ``at``. The faces tile the circle from the O-grid blocks' corner at -135 degrees, each
    centre at its face's mid-angle, so the chord of face k is 2 R sin((e_(k+1) - e_k) / 2) between
    the edges of openfoam_case.face_edges in angle. ``scale`` = 1 / (1/2 U^2 D)."""
    local, order, edges = faces_by_angle(at, centre)
    chord = 2.0 * radius * np.sin(0.5 * np.diff(edges))
    fx = -tau[order, 0] * chord * scale
    fy = -tau[order, 1] * chord * scale
    local = local[order]
    side = side_of(local, radius, radius)
    out = {}
    for k, name in enumerate(SIDES):
        on = side == k
        axis = 0 if name in ("top", "bottom") else 1
        along = np.zeros(bins)
        np.add.at(along, bin_along(local[on, axis], radius, bins), fx[on])
        out[name] = {"cd_viscous": float(fx[on].sum()), "cl_viscous": float(fy[on].sum()),
                     "along": list(along)}
    out["all"] = float(fx.sum())
    out["all_cl_viscous"] = float(fy.sum())
    return out


def surface_pressure(p: np.ndarray, at: np.ndarray, centre: tuple[float, float], cp_scale: float) -> dict:
    """One circle's time-mean C_p = p / (1/2 U^2) in body_face_forces.py's 5-degree bins (the
    faces' mean in each, weighted by the arc each face has in it), the same less its front
    stagnation value, and each quarter's share of the pressure C_D from that
    (body_face_forces.quarter_pressure_drag); p on faces centred at ``at``."""
    _, order, edges = faces_by_angle(at, centre)
    start = math.degrees(FACES_START)   # a multiple of the bins' width
    bin_edges = np.arange(start, start + 360.0 + 0.5 * ANGLE_BIN_DEG, ANGLE_BIN_DEG)
    per_bin = binned_integral(np.degrees(edges), p[order] * cp_scale, bin_edges) / ANGLE_BIN_DEG
    # bin j starts at start + 5 j degrees: put it where body_face_forces' bins (from 0) have it
    cp = np.roll(per_bin, int(round(start / ANGLE_BIN_DEG)) % len(per_bin))
    rel = referenced_profile(cp)
    return {"angle_deg": list(bin_centres_deg()), "cp": list(cp), "cp_minus_front": list(rel),
            "quarter_cd_pressure": quarter_pressure_drag(rel),
            "quarter_cl_pressure": quarter_pressure_lift(rel),
            "note": "time-mean p on the cylinder's faces (pMean), on 1/2 U^2; angle about the centre, "
                    "0 the rear"}


def wall_shear(case: Path, bins: int, json_out: Path | None = None) -> int:
    """Each cylinder's time-mean viscous C_D per quarter and along it, from the wall shear stress
    that `run --wall-shear-from` averaged, against the forces function object's over the window."""
    try:
        meta = json.loads((case / "case.json").read_text())
    except (OSError, ValueError):
        print(f"{PROG}: error: not a case folder: {case}", file=sys.stderr)
        return 2
    latest_mean = latest_wall_shear_mean(case)
    if latest_mean is None:
        print(f"{PROG}: error: no wallShearStressMean in {case} (run it with --wall-shear-from)",
              file=sys.stderr)
        return 2
    channel, latest = meta["channel"], latest_mean.name
    start = averaged_since(case)
    scale = 1.0 / (0.5 * channel["u"] ** 2 * channel["d"])
    text = (latest_mean / "wallShearStressMean").read_text()
    out = {"case": str(case), "cells_around": meta["cells_around"], "time": float(latest), "from": start,
           "note": "C_D viscous on U, D; bins over [-R, R] of x (top, bottom) or y (front, rear)",
           "bodies": {}}
    for body in channel["bodies"]:
        name = body["name"]
        at = patch_face_centres(case, latest, name, PROG)   # one postProcess run per body
        sides = quarter_drag(patch_values(text, name), at, (body["x"], channel["yc"]), 0.5 * channel["d"],
                             scale, bins)
        forces = load_forces(case, f"forces_{name}")
        window = forces["t"] >= start
        sides["forces_function_object"] = float(np.mean(forces["fx_v"][window]) * scale)
        sides["forces_function_object_pressure"] = float(np.mean(forces["fx_p"][window]) * scale)
        sides["forces_function_object_cl"] = float(np.mean(forces["fy_v"][window]) * scale)
        sides["forces_function_object_cl_pressure"] = float(np.mean(forces["fy_p"][window]) * scale)
        if (latest_mean / "pMean").is_file():
            sides["surface_pressure"] = surface_pressure(
                patch_values((latest_mean / "pMean").read_text(), name, read_scalars), at,
                (body["x"], channel["yc"]), 1.0 / (0.5 * channel["u"] ** 2))
        out["bodies"][name] = sides
        print(f"{name}: time-mean wall shear over t = {start:g}-{latest} s, viscous C_D on U and D")
        for side in SIDES:
            print(f"  {side:6s} {sides[side]['cd_viscous']:+.4f}")
        print(f"  sum    {sides['all']:+.4f}; the forces function object's mean over the window "
              f"{sides['forces_function_object']:+.4f}")
        print("  viscous C_L by quarter: "
              + ", ".join(f"{side} {sides[side]['cl_viscous']:+.4f}" for side in SIDES)
              + f"; sum {sides['all_cl_viscous']:+.4f} (the forces function object's "
              f"{sides['forces_function_object_cl']:+.4f})")
        if "surface_pressure" in sides:
            q = sides["surface_pressure"]["quarter_cd_pressure"]
            print("  pressure C_D by quarter from the surface pressure referred to the front stagnation "
                  "value: " + ", ".join(f"{side} {q[side]:+.4f}" for side in SIDES)
                  + f"; all {q['all']:+.4f} (the forces function object's "
                  f"{sides['forces_function_object_pressure']:+.4f})")
            q = sides["surface_pressure"]["quarter_cl_pressure"]
            print("  pressure C_L by quarter from the same profile: "
                  + ", ".join(f"{side} {q[side]:+.4f}" for side in SIDES)
                  + f"; all {q['all']:+.4f} (the forces function object's "
                  f"{sides['forces_function_object_cl_pressure']:+.4f})")
        print("\n| x or y / R | top | bottom | front | rear |\n|---|---|---|---|---|")
        edges = np.linspace(-1.0, 1.0, bins + 1)
        for k in range(bins):
            print(f"| {edges[k]:+.2f} to {edges[k + 1]:+.2f} | "
                  + " | ".join(f"{sides[n]['along'][k]:.4f}" for n in ("top", "bottom", "front", "rear"))
                  + " |")
        print()
    if json_out is not None:
        json_out.write_text(json.dumps(out, indent=1))
    return 0


def summarise(cases: list[Path], start: float, json_out: Path | None = None) -> int:
    """A Markdown table per body over the levels, and Richardson over the finest three."""
    missing = [str(c) for c in cases if not (c / "case.json").is_file()]
    if missing:
        print(f"{PROG}: error: not a case folder: {', '.join(missing)}", file=sys.stderr)
        return 2
    try:
        rows = sorted((coefficients(c, start) for c in cases), key=lambda r: r["cells_around"])
    except ValueError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    print(f"Coefficients on U and D after t = {start:g} s (whole lift periods where the lift sheds).\n")
    extrapolated: dict[str, dict] = {}
    for name in rows[0]["bodies"]:
        print(f"**{name}**\n")
        print("| cells around | window (s) | periods | C_D | pressure | viscous | mean C_L | pressure "
              "| viscous | C_L amplitude | St |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            c = r["bodies"][name]
            st = "–" if c.get("st") is None else f"{c['st']:.4f}"
            print(f"| {r['cells_around']} | {c['window'][0]:.2f}-{c['window'][1]:.2f} | "
                  f"{c.get('periods', '–')} | "
                  f"{c['cd']:.4f} | {c['cd_pressure']:.4f} | {c['cd_viscous']:.4f} | {c['cl_mean']:.4f} | "
                  f"{c['cl_pressure']:.4f} | {c['cl_viscous']:.4f} | {c['cl_amplitude']:.4f} | {st} |")
        print()
        if len(rows) >= 3:
            finest = rows[-3:]
            n = [r["cells_around"] for r in finest]
            keys = ("cd", "cd_pressure", "cl_mean", "cl_pressure", "st", "cl_amplitude")
            per_level = {k: [r["bodies"][name].get(k) for r in finest] for k in keys}
            extrapolated[name] = richardson_levels(per_level, n, "cells around")
            print()
    write_levels_json(json_out, rows, extrapolated, start)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("scene", type=Path)
    r.add_argument("out", type=Path)
    r.add_argument("--cells-around", type=int, default=BASE_N,
                   help="cells around each circle (a multiple of 4)")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="a scene override, as taichi-sph run's")
    r.add_argument("--t-end", type=float, default=None, help="end time [s] (default 150 D / U)")
    r.add_argument("--wall-shear-from", type=float, default=None,
                   help="also average the wall shear stress on the cylinders from this time (for wall-shear)")
    r.add_argument("--non-orthogonal-correctors", type=int, default=NON_ORTHOGONAL_CORRECTORS,
                   help="per pressure solve (default %(default)s; the references before 2026-12-25 used 0)")
    w = sub.add_parser("wall-shear")
    w.add_argument("case", type=Path)
    w.add_argument("--bins", type=int, default=10, help="bins along each quarter")
    w.add_argument("--json", type=Path, default=None)
    s = sub.add_parser("summarise")
    s.add_argument("cases", type=Path, nargs="+")
    s.add_argument("--from", dest="start", type=float, default=None,
                   help="start of the averaging [s] (default 90 D / U of the first case)")
    s.add_argument("--json", type=Path, default=None, help="also write the levels and Richardson here")
    args = parser.parse_args(argv)
    if args.command == "run":
        from taichi_sph.scene import SceneError, parse_overrides
        if args.cells_around < 16:
            parser.error("--cells-around must be at least 16")
        try:
            overrides = parse_overrides(args.overrides)
        except SceneError as exc:
            parser.error(str(exc))
        if args.non_orthogonal_correctors < 0:
            parser.error("--non-orthogonal-correctors must be at least 0")
        run(args.scene, overrides, args.out, args.cells_around, args.t_end, args.wall_shear_from,
            args.non_orthogonal_correctors)
        return 0
    if args.command == "wall-shear":
        if args.bins < 1:
            parser.error(f"--bins {args.bins}: needs at least 1")
        try:
            return wall_shear(args.case, args.bins, args.json)
        except ValueError as exc:
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            return 2
    start = args.start
    if start is None:
        try:
            channel = json.loads((args.cases[0] / "case.json").read_text())["channel"]
        except (OSError, ValueError, KeyError):
            print(f"{PROG}: error: not a case folder: {args.cases[0]}", file=sys.stderr)
            return 2
        start = 90.0 * channel["d"] / channel["u"]
    return summarise(args.cases, start, args.json)


if __name__ == "__main__":
    sys.exit(main())
