"""The headless run: advance a scene to ``t_end``, show progress, report drag and write results.

Writes ``OUT/summary.json`` (coefficients, counts, timings and the resolved scene) and
``OUT/forces.csv`` (time, fx, fy, cd, cl per recorded step).
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from taichi_sph.diagnostics import coefficients, summarise_forces
from taichi_sph.scene import Scene
from taichi_sph.state import FLUID

from .outputs import write_forces_csv, write_json, write_npz


CHECK_EVERY_STEPS = 100   # the run is advanced in chunks of this many steps, checked after each


class Diverged(RuntimeError):
    pass


def check_state(sim) -> None:
    """Stop a run that has diverged, saying at which step, where and why: a non-finite value, a
    density more than 30 % off rho0, or a fluid particle outside the domain."""
    snap = sim.snapshot()
    scene = sim.scene
    fluid = snap["kind"] == FLUID
    x, rho = snap["x"], snap["rho"]
    where = f"at step {sim.step_count} (t = {sim.time:.4g} s)"
    bad = ~np.isfinite(rho) | ~np.all(np.isfinite(snap["v"]), axis=1) | ~np.all(np.isfinite(x), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise Diverged(f"non-finite state {where}, particle at ({x[i][0]:.4g}, {x[i][1]:.4g})")
    dev = np.where(fluid, np.abs(rho / scene.fluid.rho0 - 1.0), 0.0)
    if dev.max() > 0.3:
        i = int(np.argmax(dev))
        raise Diverged(f"density {rho[i]:.4g} kg/m^3 (more than 30 % off rho0) {where}, "
                       f"particle at ({x[i][0]:.4g}, {x[i][1]:.4g})")
    lo, hi = sim.layout.box_lo, sim.layout.box_hi
    outside = fluid & ((x[:, 0] < lo[0]) | (x[:, 0] > hi[0]) | (x[:, 1] < lo[1]) | (x[:, 1] > hi[1]))
    if scene.has_walls:
        outside |= fluid & ((x[:, 1] < 0.0) | (x[:, 1] > scene.domain.width))
    if outside.any():
        i = int(np.argmax(outside))
        raise Diverged(f"fluid particle left the domain {where}, at ({x[i][0]:.4g}, {x[i][1]:.4g})")


def run_headless(scene: Scene, out: Path | None, arch: str, stream=sys.stderr) -> dict:
    from taichi_sph.simulation import Simulation   # imports Taichi kernels; init_taichi came first

    wall_start = time.perf_counter()
    sim = Simulation(scene)
    setup_s = time.perf_counter() - wall_start
    total_steps = int(math.ceil(scene.t_end / sim.dt - 1e-9))
    chunk = CHECK_EVERY_STEPS
    last_report = time.perf_counter()
    run_start = time.perf_counter()
    status, reason = "ok", None
    try:
        while sim.step_count < total_steps:
            sim.run_steps(min(chunk, total_steps - sim.step_count))
            check_state(sim)
            now = time.perf_counter()
            every = scene.output.progress_every_s
            if every > 0 and now - last_report >= every:
                last_report = now
                done = sim.step_count / total_steps
                rate = sim.particle_steps / (now - run_start)
                eta = (now - run_start) * (1 - done) / max(done, 1e-9)
                print(f"  step {sim.step_count}/{total_steps} t = {sim.time:.3f} s  "
                      f"particles {sim.particle_count}  {rate / 1e6:.2f} M particle-steps/s  "
                      f"eta {eta:.0f} s", file=stream, flush=True)
    except Diverged as exc:
        status, reason = "diverged", str(exc)
    except KeyboardInterrupt:
        status, reason = "interrupted", f"interrupted at step {sim.step_count} (t = {sim.time:.4g} s)"
    wall_s = time.perf_counter() - run_start
    summary = build_summary(sim, scene, wall_s, setup_s, arch, status, reason)
    if out is not None:
        history = sim.force_history()
        c = coefficients(history, scene.fluid.rho0, scene.u_ref, scene.l_ref)
        write_forces_csv(out / "forces.csv", history["time"], history["fx"], history["fy"], c["cd"], c["cl"])
        snap = sim.snapshot()
        write_npz(out / "final_state.npz", {"x": snap["x"], "v": snap["v"], "rho": snap["rho"],
                                            "kind": snap["kind"], "time": np.float64(sim.time)})
        write_json(out / "summary.json", summary)
    return summary


def build_summary(sim, scene: Scene, wall_s: float, setup_s: float, arch: str, status: str, reason) -> dict:
    history = sim.force_history()
    c = coefficients(history, scene.fluid.rho0, scene.u_ref, scene.l_ref)
    forces = summarise_forces(c, scene.output.average_window, scene.l_ref, scene.u_ref)
    counts = sim.counts()
    return {
        "status": status,
        "reason": reason,
        **forces,
        "reference": {"velocity_m_s": scene.u_ref, "length_m": scene.l_ref, "density_kg_m3": scene.fluid.rho0,
                      "definition": "C = F / (0.5 rho0 U^2 D), U = mean inflow speed, D = body diameter"},
        "steps": sim.step_count,
        "dt_s": sim.dt,
        "particles": sim.particle_count,
        "particle_counts": counts,
        "sim_time_s": sim.time,
        "wall_time_s": wall_s,
        "setup_time_s": setup_s,
        "particle_steps_per_second": sim.particle_steps / wall_s if wall_s > 0 else None,
        "arch": arch,
        "active_terms": sim.active_terms(),
        "derived": {"h": scene.h, "c0": scene.c0, "nu": scene.viscosity, "re": scene.reynolds,
                    "alpha": scene.alpha, "boundary_K": scene.boundary_K, "mass": scene.particle_mass, "row_spacing": scene.row_spacing},
        "scene": scene.to_dict(),
    }


def format_report(summary: dict) -> str:
    def num(value, fmt="{:.4f}"):
        return "n/a" if value is None else fmt.format(value)

    counts = summary["particle_counts"]
    lines = [
        f"status      {summary['status']}" + (f" ({summary['reason']})" if summary["reason"] else ""),
        f"C_D         {num(summary['cd'])}  (pressure {num(summary['cd_pressure'])}, "
        f"viscous {num(summary['cd_viscous'])}; mean over t = {num(summary['average_from_s'], '{:.2f}')}"
        f"..{num(summary['average_to_s'], '{:.2f}')} s)",
        f"C_L         mean {num(summary['cl_mean'])}, rms {num(summary['cl_rms'])}, "
        f"amplitude {num(summary['cl_amplitude'])}",
        f"St          {num(summary['st'])}" + ("  (steady wake: no shedding peak)" if summary["st"] is None else ""),
        f"particles   {summary['particles']} (fluid {counts['fluid']}, wall {counts['wall']}, body {counts['body']}, "
        f"inflow {counts['inflow']}, outflow {counts['outflow']})",
        f"steps       {summary['steps']} (dt = {summary['dt_s']:.4g} s), simulated {summary['sim_time_s']:.3f} s",
        f"wall time   {summary['wall_time_s']:.1f} s on {summary['arch']}, "
        f"{num(summary['particle_steps_per_second'], '{:.3g}')} particle-steps/s",
    ]
    return "\n".join(lines)
