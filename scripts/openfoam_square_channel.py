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

`run` writes the case (D = 1, U_max = 1, nu = 1 / Re), meshes it with blockMesh, starts the wake
off its mirror symmetry with a small transverse velocity behind the square (it sheds sooner; the
perturbation leaves the domain long before the averaging window) and runs pimpleFoam (PISO, two
pressure correctors, second order in space (linear, linearUpwind for convection) and time
(backward), max Courant 0.5). The mesh family keeps every block's expansion ratio and scales
every cell count with --cells-per-side N (cells along a side of the square; the first cell at the
square is D / N), so the levels are refinements of one another by the ratio of their N.
`summarise` prints, per case, mean C_D (pressure and viscous parts), the C_L amplitude and St
from the lift's zero crossings over whole periods after --from, and, with three levels, the
Richardson extrapolation and observed order. Needs `apt-get install openfoam`.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

LENGTH, WIDTH = 50.0, 8.0          # channel, in D
SQUARE_X, SQUARE_Y = 12.5, 4.0     # the square's centre
# Two mesh families, each refined by scaling its counts at 20 cells per side (up: upstream of the
# square, side: between it and a wall, down: downstream). A: the square's sides cut into equal
# cells of D / N. B: every cell that touches the square half that, the sides graded towards the
# corners, and a quarter more cells in the blocks around (the boundary layer, about D / sqrt(Re)
# = 0.1 D thick, gets twice the cells at a given N).
FAMILIES = {"A": {"wall_cell": 1.0, "up": 40, "side": 30, "down": 110},
            "B": {"wall_cell": 0.5, "up": 50, "side": 38, "down": 138}}


def geometric_ratio(length: float, first: float, n: int) -> float:
    """Cell-to-cell ratio q with first (1 + q + ... + q^(n-1)) = length, by bisection."""
    if abs(first * n - length) < 1e-12:
        return 1.0
    lo, hi = (1.0 + 1e-12, 2.0) if first * n < length else (1e-3, 1.0 - 1e-12)
    for _ in range(200):
        q = 0.5 * (lo + hi)
        total = first * (q ** n - 1.0) / (q - 1.0)
        if (total > length) == (q > 1.0):
            hi = q
        else:
            lo = q
    return 0.5 * (lo + hi)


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
    return (_header("dictionary", "blockMeshDict") + "scale 1;\n\nvertices\n(\n" + "\n".join(vertices)
            + "\n);\n\nblocks\n(\n" + "\n".join(blocks) + "\n);\n\nedges\n(\n);\n\nboundary\n(\n"
            + boundary + ");\n")


def _header(cls: str, obj: str, location: str | None = None) -> str:
    loc = f'    location "{location}";\n' if location else ""
    return ("FoamFile\n{\n    version 2.0;\n    format ascii;\n"
            f"    class {cls};\n{loc}    object {obj};\n}}\n\n")


def control_dict(t_end: float, dt: float) -> str:
    return _header("dictionary", "controlDict") + f"""application pimpleFoam;
startFrom latestTime;
startTime 0;
stopAt endTime;
endTime {t_end:g};
deltaT {dt:g};
writeControl runTime;
writeInterval 10;
purgeWrite 2;
writeFormat ascii;
writePrecision 8;
timeFormat general;
timePrecision 8;
runTimeModifiable false;
adjustTimeStep yes;
maxCo 0.5;
functions
{{
    forces
    {{
        type forces;
        libs ("libforces.so");
        writeControl timeStep;
        writeInterval 1;
        patches (square);
        rho rhoInf;
        rhoInf 1;
        CofR ({SQUARE_X:g} {SQUARE_Y:g} 0);
    }}
}}
"""


FV_SCHEMES = _header("dictionary", "fvSchemes") + """ddtSchemes { default backward; }
gradSchemes { default Gauss linear; }
divSchemes
{
    default none;
    div(phi,U) Gauss linearUpwind grad(U);
    div((nuEff*dev2(T(grad(U))))) Gauss linear;
}
laplacianSchemes { default Gauss linear corrected; }
interpolationSchemes { default linear; }
snGradSchemes { default corrected; }
"""

FV_SOLUTION = _header("dictionary", "fvSolution") + """solvers
{
    p { solver GAMG; smoother GaussSeidel; tolerance 1e-6; relTol 0.01; }
    pFinal { solver GAMG; smoother GaussSeidel; tolerance 1e-6; relTol 0; }
    "(U|UFinal)" { solver smoothSolver; smoother symGaussSeidel; tolerance 1e-8; relTol 0; }
}
PIMPLE
{
    momentumPredictor yes;
    nOuterCorrectors 1;
    nCorrectors 2;
    nNonOrthogonalCorrectors 0;
    pRefCell 0;
    pRefValue 0;
}
"""


def _vector_list(values: np.ndarray) -> str:
    return (f"nonuniform List<vector>\n{len(values)}\n(\n"
            + "\n".join(f"({a:.8g} {b:.8g} 0)" for a, b in values) + "\n)\n")


def _read_vectors(text: str) -> np.ndarray:
    """The first `N ( (x y z) ... )` list in text."""
    m = re.search(r"(\d+)\s*\(\s*(\(.*?\))\s*\)\s*;", text, re.S)
    if m is None:
        raise ValueError("no vector list found")
    rows = re.findall(r"\(([^()]*)\)", m.group(2))
    out = np.array([[float(x) for x in r.split()] for r in rows])
    if len(out) != int(m.group(1)):
        raise ValueError("vector list length mismatch")
    return out


def _centres(case: Path) -> tuple[np.ndarray, np.ndarray]:
    """Cell centres and inlet face centres, from postProcess -func writeCellCentres."""
    _run(["postProcess", "-func", "writeCellCentres", "-time", "0"], case, "writeCellCentres.log")
    text = (case / "0" / "C").read_text()
    cells = _read_vectors(text[text.index("internalField"):text.index("boundaryField")])
    inlet_block = text[text.index("inlet", text.index("boundaryField")):]
    inlet = _read_vectors(inlet_block[inlet_block.index("value"):])
    for name in ("C", "Cx", "Cy", "Cz", "V"):
        (case / "0" / name).unlink(missing_ok=True)
    return cells, inlet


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
    (case / "0" / "U").write_text(_header("volVectorField", "U", "0") + "dimensions [0 1 -1 0 0 0 0];\n"
                                  + "internalField " + _vector_list(np.column_stack([u, v])) + ";\n"
                                  + "boundaryField\n{\n"
                                  + "    inlet { type fixedValue; value " + _vector_list(inlet_u) + "; }\n"
                                  + "    outlet { type inletOutlet; inletValue uniform (0 0 0); "
                                    "value uniform (1 0 0); }\n"
                                  + "    walls { type noSlip; }\n    square { type noSlip; }\n"
                                  + "    frontAndBack { type empty; }\n}\n")
    (case / "0" / "p").write_text(_header("volScalarField", "p", "0") + "dimensions [0 2 -2 0 0 0 0];\n"
                                  "internalField uniform 0;\nboundaryField\n{\n"
                                  "    inlet { type zeroGradient; }\n"
                                  "    outlet { type fixedValue; value uniform 0; }\n"
                                  "    walls { type zeroGradient; }\n    square { type zeroGradient; }\n"
                                  "    frontAndBack { type empty; }\n}\n")


def _run(cmd: list[str], case: Path, log: str) -> None:
    # Debian's openfoam finds its etc/ through WM_PROJECT_DIR (its etc/bashrc sets it)
    env = {"WM_PROJECT_DIR": "/usr/share/openfoam", **os.environ}
    with open(case / log, "w") as out:
        rc = subprocess.call(cmd + ["-case", str(case)], stdout=out, stderr=subprocess.STDOUT, env=env)
    if rc != 0:
        raise SystemExit(f"openfoam_square_channel: {cmd[0]} failed (exit {rc}); see {case / log}")


def run(case: Path, n: int, re_: float, t_end: float, family: str = "A") -> None:
    if shutil.which("pimpleFoam") is None:
        raise SystemExit("openfoam_square_channel: pimpleFoam not found (apt-get install openfoam)")
    fresh = not (case / "constant" / "polyMesh" / "owner").exists()
    for d in ("system", "constant", "0"):
        (case / d).mkdir(parents=True, exist_ok=True)
    (case / "system" / "blockMeshDict").write_text(block_mesh_dict(n, family))
    (case / "system" / "controlDict").write_text(control_dict(t_end, 0.2 * FAMILIES[family]["wall_cell"] / n))
    (case / "system" / "fvSchemes").write_text(FV_SCHEMES)
    (case / "system" / "fvSolution").write_text(FV_SOLUTION)
    (case / "constant" / "transportProperties").write_text(
        _header("dictionary", "transportProperties") + f"transportModel Newtonian;\nnu {1.0 / re_:.10g};\n")
    (case / "constant" / "turbulenceProperties").write_text(
        _header("dictionary", "turbulenceProperties") + "simulationType laminar;\n")
    (case / "case.json").write_text(json.dumps({"cells_per_side": n, "family": family, "re": re_,
                                                "t_end": t_end}))
    if fresh:
        _run(["blockMesh"], case, "blockMesh.log")
        _run(["checkMesh"], case, "checkMesh.log")
        write_fields(case, *_centres(case))
    _run(["pimpleFoam"], case, "pimpleFoam.log")


def load_forces(case: Path) -> dict:
    """time, F_x, F_y, and F_x's pressure and viscous parts, from every restart's force.dat."""
    rows = []
    for path in sorted((case / "postProcessing" / "forces").glob("*/force*.dat"),
                       key=lambda p: float(p.parent.name)):
        for line in path.read_text().splitlines():
            if line.startswith("#") or not line.strip():
                continue
            nums = [float(x) for x in re.findall(r"[-+0-9.eE]+", line)]
            # time (total x y z) (pressure x y z) (viscous x y z)
            rows.append([nums[0], nums[1], nums[2], nums[4], nums[7]])
    a = np.array(rows)
    _, keep = np.unique(a[:, 0], return_index=True)   # a restart repeats its first time
    a = a[keep]
    return {"t": a[:, 0], "fx": a[:, 1], "fy": a[:, 2], "fx_p": a[:, 3], "fx_v": a[:, 4]}


def coefficients(case: Path, start: float) -> dict:
    """Means over whole lift periods after start (F over 1/2 rho U_max^2 D with rho = U_max = D = 1)."""
    f = load_forces(case)
    t, cl = f["t"], 2.0 * f["fy"]
    sel = t >= start
    ts, cls = t[sel], cl[sel] - np.mean(cl[sel])
    ups = np.nonzero((cls[:-1] < 0) & (cls[1:] >= 0))[0]
    if len(ups) < 3:
        return {"case": str(case), **json.loads((case / "case.json").read_text()),
                "status": f"fewer than three lift periods after t = {start:g}"}
    # the up-crossing times, interpolated
    tc = ts[ups] - cls[ups] * (ts[ups + 1] - ts[ups]) / (cls[ups + 1] - cls[ups])
    periods = np.diff(tc)
    w = (t >= tc[0]) & (t <= tc[-1])
    dt = np.gradient(t[w])

    def mean(x):
        return float(np.sum(x[w] * dt) / np.sum(dt))

    half = len(tc) // 2
    st_first, st_second = 1.0 / np.mean(np.diff(tc[: half + 1])), 1.0 / np.mean(np.diff(tc[half:]))
    return {"case": str(case), **json.loads((case / "case.json").read_text()),
            "cd": 2.0 * mean(f["fx"]), "cd_pressure": 2.0 * mean(f["fx_p"]),
            "cd_viscous": 2.0 * mean(f["fx_v"]),
            "cl_amplitude": 0.5 * float(np.max(cl[w]) - np.min(cl[w])), "cl_mean": mean(cl),
            "st": float(1.0 / np.mean(periods)), "st_halves": [float(st_first), float(st_second)],
            "periods": int(len(periods)), "window": [float(tc[0]), float(tc[-1])]}


def summarise(cases: list[Path], start: float, json_out: Path | None = None) -> int:
    """A Markdown table of the levels (coefficients on U_max, and C_D and St on the mean inflow
    speed, U_max * 2/3, as taichi-sph reports them), and Richardson over the finest three."""
    from taichi_sph_apps.analytic import richardson
    missing = [str(c) for c in cases if not (c / "case.json").is_file()]
    if missing:
        print(f"openfoam_square_channel: error: not a case folder: {', '.join(missing)}", file=sys.stderr)
        return 2
    rows = sorted((coefficients(c, start) for c in cases), key=lambda r: r.get("cells_per_side", 0))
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
        for key in ("cd", "cd_pressure", "st", "cl_amplitude"):
            rich = richardson([r[key] for r in done], (n[1] / n[0], n[2] / n[1]))
            extrapolated[key] = rich
            value = "none" if rich["extrapolated"] is None else f"{rich['extrapolated']:.4f}"
            order = "none" if rich["order"] is None else f"{rich['order']:.2f}"
            print(f"\nRichardson over {n[0]}, {n[1]}, {n[2]} cells per side, {key}: extrapolated {value}, "
                  f"observed order {order}" + (f" ({rich['note']})" if rich["note"] else "") + ".")
    if json_out is not None:
        json_out.write_text(json.dumps({"levels": rows, "richardson": extrapolated, "from": start}, indent=1))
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
    s = sub.add_parser("summarise")
    s.add_argument("cases", type=Path, nargs="+")
    s.add_argument("--from", dest="start", type=float, default=90.0)
    s.add_argument("--json", type=Path, default=None, help="also write the levels and Richardson here")
    args = parser.parse_args(argv)
    if args.command == "run":
        if args.cells_per_side < 4:
            parser.error("--cells-per-side must be at least 4")
        try:
            run(args.out, args.cells_per_side, args.re, args.t_end, args.family)
        except ValueError as exc:
            parser.error(str(exc))
        return 0
    return summarise(args.cases, args.start, args.json)


if __name__ == "__main__":
    sys.exit(main())
