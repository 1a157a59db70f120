"""``taichi-sph stability [--quick] [--out DIR] [--jobs N]``: a matrix of stiff and extreme cases.

Each case is the toy cylinder channel (or an analytic scene) with one thing pushed to an extreme:
sound speed 10-40 U, Re 1 to 1000, coarse resolution, an impulsive start, the tensile correction
on and off, the time step at 0.5-4 times the stable one (forced past the input check), gamma 7
and 1. Every case runs through the normal headless run and its stability monitor; the table
says stable or diverged (at which step, why), the largest density error and Mach number, the
penetrations of the body and the drift of C_D over the second half of the run. A diverged case
is reported as diverged, never with coefficients.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from taichi_sph.devices import ARCHES
from taichi_sph.diagnostics import drag_drift
from taichi_sph.scene import load_scene

from .outputs import write_atomic, write_json
from .validation_cases import SCENES, Case, with_start, run_cases
from .machine import machine_description
from .validation_io import git_revision, load_forces


def _base(quick: bool) -> dict:
    """The toy cylinder: paper's channel at dp = 0.05 (D/dp = 5); 1.5 s damping and an 8 s ramp are
    added per case in steps of its own dt. A faster ramp needs more inlet pressure to accelerate
    the 5 m fluid column than the walls hold (see Scene.ramp_inlet_pressure): measured, 3 s
    ramps pushed fluid through the wall at the inlet corners at dp = 0.05 and 0.025, and a 6 s
    ramp after 0.5 s of damping at dp = 0.05."""
    return {"dp": 0.05, "t_end": 12.0 if quick else 16.0, "output.average_window": 2.0 if quick else 4.0,
            "output.progress_every_s": 0.0}


def build_stability_cases(quick: bool = False) -> list[Case]:
    base = _base(quick)
    dt0 = load_scene(None, {k: str(v) for k, v in base.items()}).time_step   # the stable step at D/dp = 5
    variants = [
        ("baseline", "paper's defaults at D/dp = 5", {}),
        ("sound_speed_20U", "c0 = 20 U", {"fluid.sound_speed_factor": 20.0}),
        ("sound_speed_40U", "c0 = 40 U", {"fluid.sound_speed_factor": 40.0}),
        ("re_1", "Re = 1 (very viscous: viscous dt limits bind)", {"re": 1.0}),
        ("re_1000", "Re = 1000 (almost inviscid)", {"re": 1000.0}),
        ("coarse_D4", "D/dp = 4 (dp = 0.0625)", {"dp": 0.0625}),
        ("impulsive", "impulsive start: no damping, no ramp",
         {"start.damping_steps": 0, "start.ramp_steps": 0}),
        ("tensile_monaghan2000", "tensile correction of Monaghan 2000", {"sph.tensile": "monaghan2000"}),
        ("tensile_off", "no tensile correction", {"sph.tensile": "off"}),
        ("gamma_1", "gamma = 1 (linear equation of state)", {"fluid.gamma": 1.0}),
    ]
    for k in (0.5, 2.0, 4.0):
        variants.append((f"dt_x{k:g}", f"dt = {k:g} x the stable step" + (" (forced)" if k > 1 else ""),
                         {"dt": k * dt0, "force_dt": "true" if k > 1 else "false"}))
    cases = []
    for name, what, ov in variants:
        merged = {**base, **ov}
        if "start.ramp_steps" not in ov:   # the same physical start whatever dt the case has
            merged = with_start(None, merged, 1.5, 8.0)
        cases.append(Case(f"cyl_{name}", "stability", None, merged, {"what": what, "scene": "cylinder"}))
    cases += _accurate_variants(base, quick)
    tg = str(SCENES / "taylor_green.toml")
    tg_base = {"dp": 0.05, "t_end": 0.5 if quick else 1.0, "output.progress_every_s": 0.0}
    tg_dt = load_scene(tg, {k: str(v) for k, v in tg_base.items()}).time_step
    pois = str(SCENES / "poiseuille.toml")
    pois_base = {"dp": 0.05, "t_end": 1.0 if quick else 2.5, "output.progress_every_s": 0.0}
    for name, what, scene, ov in (
            ("tg_baseline", "Taylor-Green, L/dp = 20", tg, tg_base),
            ("tg_gamma_1", "Taylor-Green, gamma = 1", tg, {**tg_base, "fluid.gamma": 1.0}),
            ("tg_dt_x2", "Taylor-Green, dt = 2 x stable (forced)", tg,
             {**tg_base, "dt": 2 * tg_dt, "force_dt": "true"}),
            ("poiseuille_baseline", "Poiseuille, W/dp = 20", pois, pois_base),
            ("poiseuille_sound_speed_40U", "Poiseuille, c0 = 40 U", pois,
             {**pois_base, "fluid.sound_speed_factor": 40.0})):
        cases.append(Case(name, "stability", scene, ov, {"what": what, "scene": Path(scene).stem}))
    return cases


def _accurate_variants(base: dict, quick: bool) -> list[Case]:
    """The same extremes for scheme=accurate (its own stable dt 0.5 h/c0), and its ingredients off."""
    acc = {**base, "scheme": "accurate"}
    dt0 = load_scene(None, {k: str(v) for k, v in acc.items()}).time_step
    variants = [
        ("baseline", "accurate scheme at D/dp = 5", {}),
        ("sound_speed_40U", "accurate, c0 = 40 U", {"fluid.sound_speed_factor": 40.0}),
        ("re_1", "accurate, Re = 1", {"re": 1.0}),
        ("re_1000", "accurate, Re = 1000", {"re": 1000.0}),
        ("impulsive", "accurate, impulsive start", {"start.damping_steps": 0, "start.ramp_steps": 0}),
        ("gamma_1", "accurate, gamma = 1", {"fluid.gamma": 1.0}),
        ("no_delta", "accurate without density diffusion", {"accurate.delta": 0.0}),
        ("no_shifting", "accurate without particle shifting", {"accurate.shifting": 0.0}),
    ]
    if not quick:
        variants.append(("sound_speed_20U", "accurate, c0 = 20 U", {"fluid.sound_speed_factor": 20.0}))
        for k in (2.0, 4.0):
            variants.append((f"dt_x{k:g}", f"accurate, dt = {k:g} x its stable step (forced)",
                             {"dt": k * dt0, "force_dt": "true"}))
    cases = []
    for name, what, ov in variants:
        merged = {**acc, **ov}
        if "start.ramp_steps" not in ov:
            merged = with_start(None, merged, 1.5, 8.0)
        cases.append(Case(f"acc_{name}", "stability", None, merged, {"what": what, "scene": "cylinder"}))
    return cases


def _drift(folder: Path) -> float | None:
    """Relative change of mean C_D across the second half of the run: :func:`drag_drift` (the
    means of its two halves, the third and the last quarter of the run) over that half."""
    forces = load_forces(folder)
    if forces is None:
        return None
    cd = np.asarray(forces["cd"])
    return drag_drift(cd[len(cd) // 2:])[1]


def stability_table(cases, results: dict, out: Path) -> list[dict]:
    rows = []
    for case in cases:
        s = results.get(case.name, {})
        stab = s.get("stability") or {}
        warn = stab.get("warnings", {})
        row = {"case": case.name, "what": case.meta["what"], "status": s.get("status", "missing"),
               "reason": s.get("reason"), "steps": s.get("steps"), "dt_s": s.get("dt_s"),
               "max_density_error": stab.get("max_density_error"), "max_mach": stab.get("max_mach"),
               "penetration_checks": warn.get("penetrations"),
               "max_particles_inside_body": stab.get("max_particles_inside_body"),
               "density_warnings": warn.get("density_over_1pct"), "mach_warnings": warn.get("mach_over_0.1"),
               "force_limit_warnings": warn.get("force_limit"), "checks": stab.get("checks"),
               "wall_time_s": s.get("wall_time_s")}
        if row["status"] == "ok" and case.meta["scene"] == "cylinder":
            row["cd"] = s.get("cd")
            row["cd_drift"] = _drift(out / "cases" / case.name)
        rows.append(row)
    return rows


def render_stability(rows: list[dict], machine: str, revision: str, quick: bool) -> str:
    def f(x, fmt):
        return "–" if x is None else fmt.format(x)

    lines = [f"# Stability matrix{' (quick)' if quick else ''}", "",
             f"Written by `taichi-sph stability{' --quick' if quick else ''}`. Machine: {machine}. "
             f"Code revision: {revision}.",
             "Toy cylinder: the paper's channel at dp = 0.05 m (D/dp = 5), 1.5 s damping, 8 s ramp; "
             "analytic scenes at L/dp = 20. Density error = max |rho/rho0 - 1| over the fluid; "
             "penetrations = checks (every 100 steps) that found fluid inside the body; "
             "C_D drift = change of mean C_D from the third to the last quarter of the run, "
             "over the last half's mean.",
             "", "| case | what | result | step | dt [s] | max density error | max Mach | "
             "penetrations (max inside) | C_D | C_D drift | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        result = "stable" if r["status"] == "ok" else r["status"]
        pen = ("–" if r["penetration_checks"] is None
               else f"{r['penetration_checks']} ({r['max_particles_inside_body']})")
        lines.append(f"| {r['case']} | {r['what']} | {result} | {f(r['steps'], '{:d}')} | "
                     f"{f(r['dt_s'], '{:.3g}')} | "
                     f"{f(r['max_density_error'], '{:.2%}')} | {f(r['max_mach'], '{:.3f}')} | {pen} | "
                     f"{f(r.get('cd'), '{:.3f}')} | {f(r.get('cd_drift'), '{:+.2%}')} | "
                     f"{f(r['wall_time_s'], '{:.0f}')} |")
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        lines += ["", "## Why the unstable cases stopped", ""]
        lines += [f"- `{r['case']}` ({r['what']}): {r['reason']}" for r in bad]
    return "\n".join(lines) + "\n"


def add_stability_parser(sub) -> None:
    p = sub.add_parser("stability", help="run the matrix of stiff and extreme cases")
    p.add_argument("--quick", action="store_true", help="shorter runs")
    p.add_argument("--out", type=Path, default=None, help="folder (default: stability or stability-quick)")
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    p.add_argument("--arch", default="cpu", choices=ARCHES)


def main_stability(args) -> int:
    if args.jobs < 1:
        print("taichi-sph: error: --jobs must be at least 1", file=sys.stderr)
        return 2
    out = args.out or Path("stability-quick" if args.quick else "stability")
    cases = build_stability_cases(args.quick)
    from .dask_runner import run_for_command
    results = run_for_command("stability", None, args.jobs,
                              lambda client: run_cases(cases, out, args.jobs, args.arch, label="stability",
                                                       client=client),
                              f"{len(cases)} cases, {{where}}, into {out}")
    if isinstance(results, int):   # the runner failed (2) or Ctrl-C (130): finished cases are kept
        return results
    rows = stability_table(cases, results, out)
    machine, revision = machine_description(), git_revision()
    write_json(out / "stability.json",
               {"machine": machine, "revision": revision, "quick": args.quick, "cases": rows})
    write_atomic(out / "stability.md", render_stability(rows, machine, revision, args.quick))
    missing = [r["case"] for r in rows if r["status"] in ("missing", "failed")]
    print(f"wrote {out / 'stability.md'} and {out / 'stability.json'}"
          + (f"; failed to run: {', '.join(missing)}" if missing else ""))
    return 0 if not missing else 3
