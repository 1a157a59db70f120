"""What the project's OpenFOAM reference scripts share (scripts/openfoam_square_channel.py,
scripts/openfoam_cylinders.py): the dictionaries' header, the solver settings, running a tool,
reading cell centres and force histories, and the coefficients over whole lift periods.

The solver settings are those of the free-slip channel reference in ../shared/reference and of
the square cylinder's: pimpleFoam with PISO (two pressure correctors), second order in space
(linear, linearUpwind for convection) and time (backward), the step adjusted to a Courant number
of 0.5. Every case is one cell thick (z from 0 to 1, empty front and back), so a patch's force is
per unit depth.
"""
from __future__ import annotations

import functools
import os
import re
import subprocess
from pathlib import Path

import numpy as np

FOAM_DIR = "/usr/share/openfoam"   # Debian's openfoam finds its etc/ through WM_PROJECT_DIR


def header(cls: str, obj: str, location: str | None = None) -> str:
    loc = f'    location "{location}";\n' if location else ""
    return ("FoamFile\n{\n    version 2.0;\n    format ascii;\n"
            f"    class {cls};\n{loc}    object {obj};\n}}\n\n")


def geometric_ratio(length: float, first: float, n: int) -> float:
    """Cell-to-cell ratio q with first (1 + q + ... + q^(n-1)) = length, by bisection."""
    if abs(first * n - length) < 1e-12:
        return 1.0
    lo, hi = (1.0 + 1e-12, 2.0) if first * n < length else (1e-3, 1.0 - 1e-12)
    for _ in range(200):
        q = 0.5 * (lo + hi)
        total = first * (q ** n - 1.0) / (q - 1.0)   # increases with q on either side of 1
        if total > length:
            hi = q
        else:
            lo = q
    return 0.5 * (lo + hi)


def wall_shear_mean(patch: str, start: float) -> str:
    """Function objects for `control_dict`'s ``extra``: the wall shear stress on ``patch`` every
    step (OpenFOAM's wallShearStress, -(n . R_eff) with n out of the fluid) and its running time
    mean from t = ``start`` (fieldAverage), written as wallShearStressMean at each write time,
    and the pressure's running mean from the same time (pMean: its boundary values are the
    surface pressure)."""
    return f"""    wallShear
    {{
        type wallShearStress;
        libs ("libfieldFunctionObjects.so");
        patches ({patch});
        writeControl writeTime;
    }}
    wallShearMean
    {{
        type fieldAverage;
        libs ("libfieldFunctionObjects.so");
        timeStart {start:g};
        writeControl writeTime;
        fields ( wallShearStress {{ mean on; prime2Mean off; base time; }}
                 p {{ mean on; prime2Mean off; base time; }} );
    }}
"""


def latest_wall_shear_mean(case: Path) -> Path | None:
    """The latest time folder of ``case`` holding the wall shear's time mean
    (:func:`wall_shear_mean`), or None where the case was run without it."""
    times = sorted((d for d in case.iterdir() if (d / "wallShearStressMean").is_file()),
                   key=lambda d: float(d.name))
    return times[-1] if times else None


def averaged_since(case: Path) -> float:
    """The timeStart of the case's wall-shear average (:func:`wall_shear_mean`) in its controlDict."""
    control = (case / "system" / "controlDict").read_text()
    found = re.search(r"timeStart\s+([-+0-9.eE]+)", control)
    if found is None:
        raise ValueError(f"{case / 'system' / 'controlDict'}: no timeStart of the wall shear's average")
    return float(found.group(1))


def control_dict(t_end: float, dt: float, forces: dict[str, tuple[str, tuple[float, float]]],
                 write_interval: float = 10.0, extra: str = "") -> str:
    """pimpleFoam to t_end from dt, the step adjusted to Courant 0.5, and one `forces` function
    object per entry of ``forces`` (function name -> (patch, centre of rotation)), written every
    step, then the function objects of ``extra`` (e.g. :func:`wall_shear_mean`)."""
    functions = "".join(f"""    {name}
    {{
        type forces;
        libs ("libforces.so");
        writeControl timeStep;
        writeInterval 1;
        patches ({patch});
        rho rhoInf;
        rhoInf 1;
        CofR ({x:g} {y:g} 0);
    }}
""" for name, (patch, (x, y)) in forces.items())
    return header("dictionary", "controlDict") + f"""application pimpleFoam;
startFrom latestTime;
startTime 0;
stopAt endTime;
endTime {t_end:g};
deltaT {dt:g};
writeControl runTime;
writeInterval {write_interval:g};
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
{functions}{extra}}}
"""


FV_SCHEMES = header("dictionary", "fvSchemes") + """ddtSchemes { default backward; }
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

def fv_solution(non_orthogonal_correctors: int = 0) -> str:
    """system/fvSolution: GAMG for p, PISO with two pressure correctors and this many
    non-orthogonal correctors per pressure solve. The O-grids of openfoam_cylinders reach 42-44
    degrees of non-orthogonality at their block corners; without a corrector there, two of the
    wide domain's levels (Re 20 at 96 cells around from the first step, Re 40 at 144 from t =
    1.3 s) drove a pressure spike into the wall cell at the -135 degree corner and never
    converged (broken_pressure); with one corrector they converge (2026-12-25)."""
    return header("dictionary", "fvSolution") + f"""solvers
{{
    p {{ solver GAMG; smoother GaussSeidel; tolerance 1e-6; relTol 0.01; }}
    pFinal {{ solver GAMG; smoother GaussSeidel; tolerance 1e-6; relTol 0; }}
    "(U|UFinal)" {{ solver smoothSolver; smoother symGaussSeidel; tolerance 1e-8; relTol 0; }}
}}
PIMPLE
{{
    momentumPredictor yes;
    nOuterCorrectors 1;
    nCorrectors 2;
    nNonOrthogonalCorrectors {non_orthogonal_correctors};
    pRefCell 0;
    pRefValue 0;
}}
"""


FV_SOLUTION = fv_solution(0)   # rectangular meshes (openfoam_square_channel): nothing to correct


def laminar_fluid(case: Path, nu: float) -> None:
    """constant/: a Newtonian fluid of kinematic viscosity nu, laminar."""
    (case / "constant").mkdir(parents=True, exist_ok=True)
    (case / "constant" / "transportProperties").write_text(
        header("dictionary", "transportProperties") + f"transportModel Newtonian;\nnu {nu:.10g};\n")
    (case / "constant" / "turbulenceProperties").write_text(
        header("dictionary", "turbulenceProperties") + "simulationType laminar;\n")


def vector_list(values: np.ndarray) -> str:
    return (f"nonuniform List<vector>\n{len(values)}\n(\n"
            + "\n".join(f"({a:.8g} {b:.8g} 0)" for a, b in values) + "\n)\n")


def read_vectors(text: str) -> np.ndarray:
    """The first `N ( (x y z) ... )` list in text."""
    m = re.search(r"(\d+)\s*\(\s*(\(.*?\))\s*\)\s*;", text, re.S)
    if m is None:
        raise ValueError("no vector list found")
    rows = re.findall(r"\(([^()]*)\)", m.group(2))
    out = np.array([[float(x) for x in r.split()] for r in rows])
    if len(out) != int(m.group(1)):
        raise ValueError("vector list length mismatch")
    return out


def read_scalars(text: str) -> np.ndarray:
    """The first `N ( a b ... )` list of numbers in text (a nonuniform List<scalar>)."""
    m = re.search(r"(\d+)\s*\(([^()]*)\)\s*;", text, re.S)
    if m is None:
        raise ValueError("no scalar list found")
    out = np.array([float(x) for x in m.group(2).split()])
    if len(out) != int(m.group(1)):
        raise ValueError("scalar list length mismatch")
    return out


def run_tool(cmd: list[str], case: Path, log: str, prog: str) -> None:
    """Run an OpenFOAM tool on case, its output in case/log; a failure exits with one line."""
    env = {"WM_PROJECT_DIR": FOAM_DIR, **os.environ}
    with open(case / log, "w") as out:
        rc = subprocess.call(cmd + ["-case", str(case)], stdout=out, stderr=subprocess.STDOUT, env=env)
    if rc != 0:
        raise SystemExit(f"{prog}: {cmd[0]} failed (exit {rc}); see {case / log}")


def run_solver(case: Path, prog: str) -> None:
    """pimpleFoam on case (its output in case/pimpleFoam.log); a failure, or a run whose pressure
    solution broke down (broken_pressure), exits with one line."""
    run_tool(["pimpleFoam"], case, "pimpleFoam.log", prog)
    problem = broken_pressure(case)
    if problem:
        raise SystemExit(f"{prog}: error: {problem}")


def cell_centres_text(case: Path, time: str, prog: str) -> str:
    """The ASCII field C (cell centres, and face centres on each patch) that postProcess -func
    writeCellCentres writes at ``time``; the files it writes are removed again."""
    run_tool(["postProcess", "-func", "writeCellCentres", "-time", time], case, "writeCellCentres.log", prog)
    text = (case / time / "C").read_text()
    for name in ("C", "Cx", "Cy", "Cz", "V"):
        (case / time / name).unlink(missing_ok=True)
    return text


def patch_values(text: str, patch: str, read=read_vectors) -> np.ndarray:
    """The value list of ``patch`` in the boundaryField of an ASCII field file's text (vectors;
    ``read=read_scalars`` for a scalar field)."""
    start = text.index("boundaryField")
    block = text[text.index(patch, start):]
    return read(block[block.index("value"):])


def centres(case: Path, prog: str) -> tuple[np.ndarray, np.ndarray]:
    """Cell centres and inlet face centres at time 0."""
    text = cell_centres_text(case, "0", prog)
    cells = read_vectors(text[text.index("internalField"):text.index("boundaryField")])
    return cells, patch_values(text, "inlet")


def patch_face_centres(case: Path, time: str, patch: str, prog: str) -> np.ndarray:
    """The face centres of ``patch`` at ``time``."""
    return patch_values(cell_centres_text(case, time, prog), patch)


def face_edges(start: float, centres_along: np.ndarray) -> np.ndarray:
    """The edges of a straight row of faces from ``start``, from their sorted centres: each
    centre is its face's midpoint, so e_(k+1) = 2 c_k - e_k (exact for any grading)."""
    edges = [start]
    for c in centres_along:
        edges.append(2.0 * c - edges[-1])
    return np.array(edges)


def binned_integral(edges: np.ndarray, values: np.ndarray, bin_edges: np.ndarray) -> np.ndarray:
    """The integral of a piecewise-constant ``values`` (one per face between ``edges``) over each
    bin of ``bin_edges``, each face split by its overlap with the bins."""
    out = np.zeros(len(bin_edges) - 1)
    for k in range(len(values)):
        lo, hi = edges[k], edges[k + 1]
        overlap = np.clip(np.minimum(hi, bin_edges[1:]) - np.maximum(lo, bin_edges[:-1]), 0.0, None)
        out += values[k] * overlap
    return out


# The median initial residual of the pressure solves over a run's last steps above which its
# solution is taken as broken. A converging PISO step starts its first pressure solve from the
# last step's field, so the residual is small: 1e-7 to 1e-5 in a steady wake, about 1e-3 in
# saturated shedding (the project's cases, 2026-12-25); an instability that grows until every
# step's pressure differs from the last gives 0.5 (the wide domain at 144 cells around, from
# t = 1.4 s, with a negative drag).
PRESSURE_RESIDUAL_LIMIT = 0.1
_TIME_OR_P = re.compile(r"^Time = ([-+0-9.eE]+)|Solving for p, Initial residual = ([-+0-9.eE]+)", re.M)


def broken_pressure(case: Path, last: int = 400) -> str | None:
    """Why case's pimpleFoam run is not a solution, or None: the median initial residual of its
    last ``last`` pressure solves over PRESSURE_RESIDUAL_LIMIT, and the time from which every
    residual stayed over it. None where there is no log (a force history made by hand). The log
    (tens of MB) is read once per version of it, though every body's forces ask (load_forces)."""
    log = case / "pimpleFoam.log"
    if not log.exists():
        return None
    stat = log.stat()
    return _broken_pressure(log, stat.st_mtime_ns, stat.st_size, last)


@functools.lru_cache(maxsize=8)
def _broken_pressure(log: Path, mtime_ns: int, size: int, last: int) -> str | None:
    """broken_pressure of one version of the log (its modification time and size key the cache)."""
    case = log.parent
    times, residuals, now = [], [], 0.0
    for t, r in _TIME_OR_P.findall(log.read_text(errors="replace")):
        if t:
            now = float(t)
        else:
            times.append(now)
            residuals.append(float(r))
    if not residuals:
        return None
    median = float(np.median(residuals[-last:]))
    if median <= PRESSURE_RESIDUAL_LIMIT:
        return None
    below = [i for i, r in enumerate(residuals) if r <= PRESSURE_RESIDUAL_LIMIT]
    since = times[below[-1] + 1] if below else times[0]
    return (f"{case}: the pressure solution broke down (median initial residual {median:.2g} over the "
            f"last {min(last, len(residuals))} pressure solves, above {PRESSURE_RESIDUAL_LIMIT} from "
            f"t = {since:.3g} s); its forces are not a solution")


def load_forces(case: Path, function: str = "forces") -> dict:
    """time, F_x, F_y, and their pressure and viscous parts, from every restart's force.dat of
    the `forces` function object named ``function``; ValueError where the run's pressure
    solution broke down (broken_pressure)."""
    problem = broken_pressure(case)
    if problem:
        raise ValueError(problem)
    rows = []
    for path in sorted((case / "postProcessing" / function).glob("*/force*.dat"),
                       key=lambda p: float(p.parent.name)):
        for line in path.read_text().splitlines():
            if line.startswith("#") or not line.strip():
                continue
            nums = [float(x) for x in re.findall(r"[-+0-9.eE]+", line)]
            # time (total x y z) (pressure x y z) (viscous x y z)
            rows.append([nums[0], nums[1], nums[2], nums[4], nums[7], nums[5], nums[8]])
    if not rows:
        raise ValueError(f"no force history in {case / 'postProcessing' / function}")
    a = np.array(rows)
    _, keep = np.unique(a[:, 0], return_index=True)   # a restart repeats its first time
    a = a[keep]
    return {"t": a[:, 0], "fx": a[:, 1], "fy": a[:, 2], "fx_p": a[:, 3], "fx_v": a[:, 4],
            "fy_p": a[:, 5], "fy_v": a[:, 6]}


# Half peak-to-peak C_L below which a grid solution's lift is steady: a steady wake's lift on the
# wide domain's levels is 0.0002-0.0004 of round-off, whose crossings gave St 0.14-18; the weakest
# shedding lift the references hold is the tandem pair's upstream cylinder's, 0.008.
STEADY_LIFT_AMPLITUDE = 1e-3


def period_coefficients(forces: dict, start: float, force_scale: float, time_scale: float) -> dict:
    """Mean C_D and mean C_L (each with its pressure and viscous parts), the C_L amplitude (half peak to
    peak) and St, over the whole lift periods after ``start``; C = force_scale F, St =
    time_scale / period (force_scale = 1 / (1/2 rho U^2 D depth), time_scale = D / U). The periods
    run between the lift's interpolated up-crossings of its mean; St's halves are the first and
    second half of them (a drifting St shows as two different numbers). A dict with a `status`
    instead when fewer than three up-crossings follow ``start``, or when the lift is steady (its
    half peak-to-peak under STEADY_LIFT_AMPLITUDE)."""
    t, cl = forces["t"], force_scale * forces["fy"]
    sel = t >= start
    ts, cls = t[sel], cl[sel] - np.mean(cl[sel])
    amplitude = 0.5 * float(np.ptp(cls)) if len(cls) else 0.0
    if amplitude < STEADY_LIFT_AMPLITUDE:
        return {"status": f"steady lift after t = {start:g} (C_L amplitude {amplitude:.1g}, under "
                          f"{STEADY_LIFT_AMPLITUDE:g})"}
    ups = np.nonzero((cls[:-1] < 0) & (cls[1:] >= 0))[0]
    if len(ups) < 3:
        return {"status": f"fewer than three lift periods after t = {start:g}"}
    tc = ts[ups] - cls[ups] * (ts[ups + 1] - ts[ups]) / (cls[ups + 1] - cls[ups])
    periods = np.diff(tc)
    w = (t >= tc[0]) & (t <= tc[-1])
    dt = np.gradient(t[w])

    def mean(x):
        return float(np.sum(x[w] * dt) / np.sum(dt))

    half = len(tc) // 2
    st_first = time_scale / np.mean(np.diff(tc[: half + 1]))
    st_second = time_scale / np.mean(np.diff(tc[half:]))
    return {"cd": force_scale * mean(forces["fx"]), "cd_pressure": force_scale * mean(forces["fx_p"]),
            "cd_viscous": force_scale * mean(forces["fx_v"]),
            "cl_amplitude": 0.5 * float(np.max(cl[w]) - np.min(cl[w])), "cl_mean": mean(cl),
            **_lift_parts(forces, force_scale, mean),
            "st": float(time_scale / np.mean(periods)), "st_halves": [float(st_first), float(st_second)],
            "periods": int(len(periods)), "window": [float(tc[0]), float(tc[-1])]}


def _lift_parts(forces: dict, force_scale: float, mean) -> dict:
    """The mean C_L's pressure and viscous parts, where the force history has them."""
    if "fy_p" not in forces:
        return {}
    return {"cl_pressure": force_scale * mean(forces["fy_p"]),
            "cl_viscous": force_scale * mean(forces["fy_v"])}


def steady_coefficients(forces: dict, start: float, force_scale: float) -> dict:
    """Mean C_D (and parts) and C_L after ``start``, for a wake that does not shed."""
    t = forces["t"]
    w = t >= start
    if np.count_nonzero(w) < 2:
        return {"status": f"no force samples after t = {start:g}"}
    dt = np.gradient(t[w])

    def mean(x):
        return float(np.sum(x[w] * dt) / np.sum(dt))

    return {"cd": force_scale * mean(forces["fx"]), "cd_pressure": force_scale * mean(forces["fx_p"]),
            "cd_viscous": force_scale * mean(forces["fx_v"]), "cl_mean": force_scale * mean(forces["fy"]),
            **_lift_parts(forces, force_scale, mean),
            "cl_amplitude": 0.5 * force_scale * float(np.ptp(forces["fy"][w])),
            "window": [float(t[w][0]), float(t[w][-1])]}


def richardson_sentence(rich: dict, levels: list, unit: str, key: str) -> str:
    """One line for a Richardson result of `taichi_sph_apps.analytic.richardson` over three levels."""
    value = "none" if rich["extrapolated"] is None else f"{rich['extrapolated']:.4f}"
    order = "none" if rich["order"] is None else f"{rich['order']:.2f}"
    return (f"Richardson over {levels[0]}, {levels[1]}, {levels[2]} {unit}, {key}: extrapolated {value}, "
            f"observed order {order}" + (f" ({rich['note']})" if rich["note"] else "") + ".")


def richardson_levels(values: dict[str, list], levels: list, unit: str, prefix: str = "") -> dict:
    """Richardson extrapolation (`taichi_sph_apps.analytic.richardson`) of each quantity's values on
    three levels (coarse to fine, counted in ``unit``), each printed as a sentence; by quantity."""
    from taichi_sph_apps.analytic import richardson
    out = {}
    for key, per_level in values.items():
        out[key] = richardson(per_level, (levels[1] / levels[0], levels[2] / levels[1]))
        print(prefix + richardson_sentence(out[key], levels, unit, key))
    return out


def write_levels_json(path: Path | None, rows: list, extrapolated: dict, start: float) -> None:
    """The levels' coefficients and their Richardson extrapolation, as `summarise --json` stores them."""
    import json
    if path is not None:
        path.write_text(json.dumps({"levels": rows, "richardson": extrapolated, "from": start}, indent=1))
