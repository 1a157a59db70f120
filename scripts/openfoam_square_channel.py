"""A grid reference for the square cylinder in a channel (issue 14): OpenFOAM's pimpleFoam on a
structured multi-block mesh, systematically refined, for the set-up of Breuer, Bernsdorf, Zeiser &
Durst (2000), Int. J. Heat Fluid Flow 21:186, that `assets/scenes/square_cylinder_channel.toml`
runs: blockage D/H = 1/8, channel 50 D long, the square's centre 12.5 D from the inlet on the axis,
Poiseuille inflow u = 4 U_max y (H - y) / H^2, no-slip walls, p = 0 at the outlet, Re = U_max D / nu.
Coefficients on U_max and D (Breuer's convention): C_D = F_x / (1/2 rho U_max^2 D), St = f D / U_max.

No published C_D of this case could be read (assets/references/bodies.md), so the project computes
its own with an established code outside it (OpenFOAM v1912, Debian's package `openfoam`), as the
free-slip channel's reference in ../shared/reference was computed.

    python scripts/openfoam_square_channel.py run OUT --cells-per-side 20 [--family A] [--t-end 150]
    python scripts/openfoam_square_channel.py summarise OUT [OUT ...] [--from 90] [--json FILE]
    python scripts/openfoam_square_channel.py run OUT --cells-per-side 14 --family B --wall-shear-from 90
    python scripts/openfoam_square_channel.py wall-shear OUT [--bins 10] [--json FILE]

`run` writes the case (D = 1, U_max = 1, nu = 1 / Re), meshes it with blockMesh, starts the wake
off its mirror symmetry with a small transverse velocity behind the square (it sheds sooner; the
perturbation leaves the domain long before the averaging window) and runs pimpleFoam (PISO, two
pressure correctors, second order in space (linear, linearUpwind for convection) and time
(backward), max Courant 0.5). The mesh family keeps every block's expansion ratio and scales
every cell count with --cells-per-side N (cells along a side of the square; the first cell at the
square is D / N), so the levels are refinements of one another by the ratio of their N.
`summarise` prints, per case, mean C_D (pressure and viscous parts), the C_L amplitude and St
from the lift's zero crossings over whole periods after --from, and, with three levels, the
Richardson extrapolation and observed order. `run --wall-shear-from T` also averages the wall
shear stress on the square from t = T; `wall-shear` then gives each side's time-mean viscous drag
and its parts along the side (what scripts/body_face_forces.py gives for the SPH).
Needs `apt-get install openfoam`.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from openfoam_case import (FV_SCHEMES, FV_SOLUTION, averaged_since, binned_integral, centres,  # noqa: E402
                           control_dict, face_edges, geometric_ratio, header, laminar_fluid,
                           latest_wall_shear_mean, load_forces, patch_face_centres, patch_values,
                           period_coefficients, richardson_levels, run_solver, run_tool, vector_list,
                           wall_shear_mean, write_levels_json)

PROG = "openfoam_square_channel"

LENGTH, WIDTH = 50.0, 8.0          # channel, in D
SQUARE_X, SQUARE_Y = 12.5, 4.0     # the square's centre
# Two mesh families, each refined by scaling its counts at 20 cells per side (up: upstream of the
# square, side: between it and a wall, down: downstream). A: the square's sides cut into equal
# cells of D / N. B: every cell that touches the square half that, the sides graded towards the
# corners, and a quarter more cells in the blocks around (the boundary layer, about D / sqrt(Re)
# = 0.1 D thick, gets twice the cells at a given N).
FAMILIES = {"A": {"wall_cell": 1.0, "up": 40, "side": 30, "down": 110},
            "B": {"wall_cell": 0.5, "up": 50, "side": 38, "down": 138}}


def block_mesh_dict(n_side_square: int, family: str = "A") -> str:
    """Eight hex blocks around the square (a 3 x 3 layout with the middle one left out), of mesh
    ``family`` (:data:`FAMILIES`) at N = ``n_side_square`` cells along each side of the square."""
    base = FAMILIES[family]
    wall_cell = base["wall_cell"]
    half = 0.5
    xs = [0.0, SQUARE_X - half, SQUARE_X + half, LENGTH]
    ys = [0.0, SQUARE_Y - half, SQUARE_Y + half, WIDTH]
    scale = n_side_square / 20.0
    n_up, n_side, n_down = (int(round(base[k] * scale)) for k in ("up", "side", "down"))
    if n_side_square % 2 and wall_cell != 1.0:
        raise ValueError("a graded side needs an even number of cells")
    first20 = wall_cell / 20.0   # the base mesh's first cell; its expansion ratios are kept on refinement

    def expansion(length, n_base):
        q = geometric_ratio(length, first20, n_base)
        return q ** (n_base - 1)   # largest over smallest cell

    e_up = 1.0 / expansion(xs[1] - xs[0], base["up"])      # last (at the square) over first
    e_down = expansion(xs[3] - xs[2], base["down"])
    e_low = 1.0 / expansion(ys[1] - ys[0], base["side"])
    e_high = expansion(ys[3] - ys[2], base["side"])
    nx, ny = [n_up, n_side_square, n_down], [n_side, n_side_square, n_side]
    middle = "1"
    if wall_cell != 1.0:   # two-sided: from the corner to the side's middle and back
        e_half = expansion(half, 10)
        middle = f"((0.5 0.5 {e_half:.8g}) (0.5 0.5 {1.0 / e_half:.8g}))"
    gx = [f"{e_up:.8g}", middle, f"{e_down:.8g}"]
    gy = [f"{e_low:.8g}", middle, f"{e_high:.8g}"]

    def v(i, j, k):
        return k * 16 + j * 4 + i

    vertices = [f"    ({xs[i]:g} {ys[j]:g} {k:g})" for k in (0, 1) for j in range(4) for i in range(4)]
    blocks = []
    for j in range(3):
        for i in range(3):
            if (i, j) == (1, 1):
                continue
            hexa = [v(i, j, 0), v(i + 1, j, 0), v(i + 1, j + 1, 0), v(i, j + 1, 0),
                    v(i, j, 1), v(i + 1, j, 1), v(i + 1, j + 1, 1), v(i, j + 1, 1)]
            blocks.append(f"    hex ({' '.join(map(str, hexa))}) ({nx[i]} {ny[j]} 1) "
                          f"simpleGrading ({gx[i]} {gy[j]} 1)")

    def xface(i, j):   # the face at x = xs[i] between ys[j] and ys[j + 1]
        return f"({v(i, j, 0)} {v(i, j, 1)} {v(i, j + 1, 1)} {v(i, j + 1, 0)})"

    def yface(i, j):   # the face at y = ys[j] between xs[i] and xs[i + 1]
        return f"({v(i, j, 0)} {v(i + 1, j, 0)} {v(i + 1, j, 1)} {v(i, j, 1)})"

    def patch(name, kind, faces):
        return f"    {name}\n    {{\n        type {kind};\n        faces\n        (\n" + "".join(
            f"            {f}\n" for f in faces) + "        );\n    }\n"

    front_back = []
    for j in range(3):
        for i in range(3):
            if (i, j) != (1, 1):
                front_back.append(f"({v(i, j, 0)} {v(i, j + 1, 0)} {v(i + 1, j + 1, 0)} {v(i + 1, j, 0)})")
                front_back.append(f"({v(i, j, 1)} {v(i + 1, j, 1)} {v(i + 1, j + 1, 1)} {v(i, j + 1, 1)})")
    boundary = (patch("inlet", "patch", [xface(0, j) for j in range(3)])
                + patch("outlet", "patch", [xface(3, j) for j in range(3)])
                + patch("walls", "wall", [yface(i, 0) for i in range(3)] + [yface(i, 3) for i in range(3)])
                + patch("square", "wall", [xface(1, 1), xface(2, 1), yface(1, 1), yface(1, 2)])
                + patch("frontAndBack", "empty", front_back))
    return (header("dictionary", "blockMeshDict") + "scale 1;\n\nvertices\n(\n" + "\n".join(vertices)
            + "\n);\n\nblocks\n(\n" + "\n".join(blocks) + "\n);\n\nedges\n(\n);\n\nboundary\n(\n"
            + boundary + ");\n")


def poiseuille(y: np.ndarray) -> np.ndarray:
    return 4.0 * y * (WIDTH - y) / WIDTH ** 2


def write_fields(case: Path, cells: np.ndarray, inlet: np.ndarray) -> None:
    u = poiseuille(cells[:, 1])
    # a small transverse kick behind the square, off the mirror symmetry: it sheds sooner
    wake = np.exp(-((cells[:, 0] - SQUARE_X - 2.0) ** 2 + (cells[:, 1] - SQUARE_Y) ** 2))
    v = 0.1 * wake
    inside = ((np.abs(cells[:, 0] - SQUARE_X) < 0.5) & (np.abs(cells[:, 1] - SQUARE_Y) < 0.5))
    assert not inside.any()
    inlet_u = np.column_stack([poiseuille(inlet[:, 1]), 0 * inlet[:, 1]])
    (case / "0" / "U").write_text(header("volVectorField", "U", "0") + "dimensions [0 1 -1 0 0 0 0];\n"
                                  + "internalField " + vector_list(np.column_stack([u, v])) + ";\n"
                                  + "boundaryField\n{\n"
                                  + "    inlet { type fixedValue; value " + vector_list(inlet_u) + "; }\n"
                                  + "    outlet { type inletOutlet; inletValue uniform (0 0 0); "
                                    "value uniform (1 0 0); }\n"
                                  + "    walls { type noSlip; }\n    square { type noSlip; }\n"
                                  + "    frontAndBack { type empty; }\n}\n")
    (case / "0" / "p").write_text(header("volScalarField", "p", "0") + "dimensions [0 2 -2 0 0 0 0];\n"
                                  "internalField uniform 0;\nboundaryField\n{\n"
                                  "    inlet { type zeroGradient; }\n"
                                  "    outlet { type fixedValue; value uniform 0; }\n"
                                  "    walls { type zeroGradient; }\n    square { type zeroGradient; }\n"
                                  "    frontAndBack { type empty; }\n}\n")


def run(case: Path, n: int, re_: float, t_end: float, family: str = "A",
        wall_shear_from: float | None = None) -> None:
    if shutil.which("pimpleFoam") is None:
        raise SystemExit("openfoam_square_channel: pimpleFoam not found (apt-get install openfoam)")
    fresh = not (case / "constant" / "polyMesh" / "owner").exists()
    for d in ("system", "constant", "0"):
        (case / d).mkdir(parents=True, exist_ok=True)
    (case / "system" / "blockMeshDict").write_text(block_mesh_dict(n, family))
    (case / "system" / "controlDict").write_text(control_dict(
        t_end, 0.2 * FAMILIES[family]["wall_cell"] / n, {"forces": ("square", (SQUARE_X, SQUARE_Y))},
        extra="" if wall_shear_from is None else wall_shear_mean("square", wall_shear_from)))
    (case / "system" / "fvSchemes").write_text(FV_SCHEMES)
    (case / "system" / "fvSolution").write_text(FV_SOLUTION)
    laminar_fluid(case, 1.0 / re_)
    (case / "case.json").write_text(json.dumps({"cells_per_side": n, "family": family, "re": re_,
                                                "t_end": t_end}))
    if fresh:
        run_tool(["blockMesh"], case, "blockMesh.log", PROG)
        run_tool(["checkMesh"], case, "checkMesh.log", PROG)
        write_fields(case, *centres(case, PROG))
    run_solver(case, PROG)


def coefficients(case: Path, start: float) -> dict:
    """Means over whole lift periods after start (F over 1/2 rho U_max^2 D with rho = U_max = D = 1)."""
    return {"case": str(case), **json.loads((case / "case.json").read_text()),
            **period_coefficients(load_forces(case), start, force_scale=2.0, time_scale=1.0)}


def summarise(cases: list[Path], start: float, json_out: Path | None = None) -> int:
    """A Markdown table of the levels (coefficients on U_max, and C_D and St on the mean inflow
    speed, U_max * 2/3, as taichi-sph reports them), and Richardson over the finest three."""
    missing = [str(c) for c in cases if not (c / "case.json").is_file()]
    if missing:
        print(f"openfoam_square_channel: error: not a case folder: {', '.join(missing)}", file=sys.stderr)
        return 2
    try:
        rows = sorted((coefficients(c, start) for c in cases), key=lambda r: r.get("cells_per_side", 0))
    except ValueError as exc:
        print(f"openfoam_square_channel: error: {exc}", file=sys.stderr)
        return 2
    print(f"Averages over whole lift periods after t = {start:g} D/U_max.\n")
    print("| cells per side | window (D/U_max) | periods | C_D | pressure | viscous | C_L amplitude | St | "
          "C_D on mean U | St on mean U |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "cd" not in r:
            print(f"| {r['cells_per_side']} | {r['status']} |")
            continue
        print(f"| {r['cells_per_side']} | {r['window'][0]:.1f}-{r['window'][1]:.1f} | {r['periods']} | "
              f"{r['cd']:.4f} | {r['cd_pressure']:.4f} | {r['cd_viscous']:.4f} | {r['cl_amplitude']:.4f} | "
              f"{r['st']:.4f} | {r['cd'] * 9 / 4:.4f} | {r['st'] * 3 / 2:.4f} |")
    done = [r for r in rows if "cd" in r][-3:]
    extrapolated = {}
    if len(done) == 3:
        n = [r["cells_per_side"] for r in done]
        keys = ("cd", "cd_pressure", "st", "cl_amplitude")
        extrapolated = richardson_levels({k: [r[k] for r in done] for k in keys}, n, "cells per side",
                                         prefix="\n")
    write_levels_json(json_out, rows, extrapolated, start)
    return 0


def wall_shear(case: Path, bins: int, json_out: Path | None = None) -> int:
    """The time-mean viscous drag of each side of the square from the wall shear stress that
    `run --wall-shear-from` averaged (the traction on the square is -wallShearStress), each
    side's parts in ``bins`` bins along it (x for the top and bottom from the front corner, y for
    the front and rear from the bottom corner), on U_max and
    on the mean inflow speed (x 9/4) as body_face_forces.py gives them, and the sides' sum against
    the forces function object's mean viscous drag over the same window."""
    latest_mean = latest_wall_shear_mean(case)
    if latest_mean is None:
        print(f"{PROG}: error: no wallShearStressMean in {case} (run it with --wall-shear-from)",
              file=sys.stderr)
        return 2
    latest = latest_mean.name
    tau = patch_values((latest_mean / "wallShearStressMean").read_text(), "square")
    at = patch_face_centres(case, latest, "square", PROG)
    start = averaged_since(case)
    half, tol = 0.5, 1e-6
    sides = {"front": (0, SQUARE_X - half, 1), "rear": (0, SQUARE_X + half, 1),
             "top": (1, SQUARE_Y + half, 0), "bottom": (1, SQUARE_Y - half, 0)}
    bin_edges = np.linspace(-half, half, bins + 1)
    out = {"case": str(case), "time": float(latest), "from": start, "note": "C_D viscous on U_max, D"}
    total = 0.0
    for name, (axis, where, along) in sides.items():
        on = np.abs(at[:, axis] - where) < tol
        order = np.argsort(at[on, along])
        centre = SQUARE_Y if along == 1 else SQUARE_X
        positions = at[on, along][order] - centre
        edges = face_edges(-half, positions)
        if abs(edges[-1] - half) > 1e-4:   # the centres are written to 8 digits
            raise ValueError(f"the {name} side's faces do not tile it (last edge {edges[-1]:.6f})")
        fx = -tau[on, 0][order] * 2.0   # traction -tau on the square, over 1/2 rho U_max^2 D (all 1)
        side_cd = float(np.sum(fx * np.diff(edges)))
        total += side_cd
        out[name] = {"cd_viscous": side_cd, "cd_viscous_mean_u": side_cd * 9 / 4}
        out[name]["along_mean_u"] = list(binned_integral(edges, fx, bin_edges) * 9 / 4)
    forces = load_forces(case)
    window = forces["t"] >= start
    out["sides_sum"] = total
    out["forces_function_object"] = float(2.0 * np.mean(forces["fx_v"][window]))
    print(f"{case}: time-mean wall shear over t = {start:g}-{latest} D/U_max; viscous C_D on U_max "
          f"(on the mean U)")
    for name in sides:
        print(f"  {name:6s} {out[name]['cd_viscous']:+.4f} ({out[name]['cd_viscous_mean_u']:+.4f})")
    print(f"  sum    {total:+.4f}; the forces function object's mean over the window "
          f"{out['forces_function_object']:+.4f}")
    print("\n| x or y / side | top (mean U) | bottom (mean U) | front | rear |\n|---|---|---|---|---|")
    for k in range(bins):
        print(f"| {bin_edges[k]:+.2f} to {bin_edges[k + 1]:+.2f} | "
              + " | ".join(f"{out[n]['along_mean_u'][k]:.4f}" for n in ("top", "bottom", "front", "rear"))
              + " |")
    if json_out is not None:
        json_out.write_text(json.dumps(out, indent=1))
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("out", type=Path)
    r.add_argument("--cells-per-side", type=int, default=20)
    r.add_argument("--re", type=float, default=100.0)
    r.add_argument("--t-end", type=float, default=150.0)
    r.add_argument("--family", choices=sorted(FAMILIES), default="A", help="the mesh family (FAMILIES)")
    r.add_argument("--wall-shear-from", type=float, default=None,
                   help="also average the wall shear stress on the square from this time (for wall-shear)")
    w = sub.add_parser("wall-shear")
    w.add_argument("case", type=Path)
    w.add_argument("--bins", type=int, default=10)
    w.add_argument("--json", type=Path, default=None)
    s = sub.add_parser("summarise")
    s.add_argument("cases", type=Path, nargs="+")
    s.add_argument("--from", dest="start", type=float, default=90.0)
    s.add_argument("--json", type=Path, default=None, help="also write the levels and Richardson here")
    args = parser.parse_args(argv)
    if args.command == "run":
        if args.cells_per_side < 4:
            parser.error("--cells-per-side must be at least 4")
        try:
            run(args.out, args.cells_per_side, args.re, args.t_end, args.family, args.wall_shear_from)
        except ValueError as exc:
            parser.error(str(exc))
        return 0
    if args.command == "wall-shear":
        if args.bins < 1:
            parser.error("--bins must be at least 1")
        try:
            return wall_shear(args.case, args.bins, args.json)
        except (OSError, ValueError) as exc:
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            return 2
    return summarise(args.cases, args.start, args.json)


if __name__ == "__main__":
    sys.exit(main())
