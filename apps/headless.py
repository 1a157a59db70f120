"""The headless run: advance a scene to ``t_end``, watch its stability, report drag, write results.

Writes ``OUT/summary.json`` (status, coefficients, counts, warnings, timings and the resolved
scene), ``OUT/forces.csv`` (time, fx, fy, cd, cl per recorded step) and ``OUT/final_state.npz``,
all atomically; with checkpointing also ``OUT/checkpoint.npz``. Ctrl-C or SIGTERM ends the run
with a final checkpoint and a partial summary whose status is "interrupted".
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from taichi_sph.diagnostics import MAX_CD_DRIFT, coefficients, summarise_forces, wake_shedding
from taichi_sph.scene import Scene
from taichi_sph.shapes import inside_any
from taichi_sph.state import FLUID

from .outputs import write_forces_csv, write_json, write_npz
from .run_loop import CHECK_EVERY_STEPS, QUICK_CHECK_STEPS, IgnoreTermination, RunLoop
from .wake_sampler import WAKE_KEYS, wake_sampler


DENSITY_DIVERGED = 0.30   # |rho/rho0 - 1| that stops a run
DENSITY_WARNING = 0.01
MACH_WARNING = 0.1
# the fluid's volume sum_i m / rho_i against the initial fluid's N0 dp^2 (the fluid region's area):
# it stays within the density's own deviation unless the fluid region empties or crowds (a void,
# fluid piling up); counted past 1 %, plus a column of particles at each open end (2 dp / L), by
# which the fluid region's ends move as particles cross them
FLUID_VOLUME_WARNING = 0.01
MACH_DIVERGED = 1.0


class Diverged(RuntimeError):
    pass


class StabilityMonitor:
    """Checks the particle state every chunk and counts warnings.

    Stops the run (:class:`Diverged`, with the step, time, particle and reason) on particles
    lost or made (alive != alive at the start + spawned - removed at the outlet), a non-finite
    value, a density more than 30 % off rho0, a Mach number max|v|/c0 above 1, a fluid particle
    outside the domain, or a time step above the acoustic limit h / (c_max + |v|_max) or above
    sqrt(h / |a|_max) (four times the force limit 0.25 sqrt(h/|a|) of Monaghan 1992). Counts, per
    check, the density deviations over 1 %, Mach numbers over 0.1, fluid particles inside the
    body, time steps above the force limit and fluid volumes (sum m / rho over the fluid) more
    than FLUID_VOLUME_WARNING off the initial fluid's; keeps the largest density deviation and
    Mach number, each with the step, time and place of the fluid particle where it was seen, and
    the largest fluid-volume deviation with its step and time.
    """

    def __init__(self, sim):
        self.sim = sim
        self.checks = 0
        self.warnings = {"density_over_1pct": 0, "mach_over_0.1": 0, "penetrations": 0, "force_limit": 0,
                         "fluid_volume": 0}
        scene = sim.scene
        self.initial_fluid = int(np.count_nonzero(sim.layout.kind == FLUID))
        self.fluid_volume_tolerance = FLUID_VOLUME_WARNING + (
            2.0 * scene.dp / scene.domain.length if scene.inflow.profile != "none" else 0.0)
        self.max_fluid_volume_error = 0.0
        self.max_fluid_volume_error_at = None   # {"step", "t", "volume_ratio"}
        self.max_density_error = 0.0
        self.max_mach = 0.0
        self.max_density_error_at = None   # {"step", "t", "x", "y"} of the largest deviation
        self.max_mach_at = None
        self.max_penetrating = 0

    def _dt_hint(self) -> str:
        """Which configured time-step limits dt exceeds (runs with force_dt), for the reason."""
        scene, dt = self.sim.scene, self.sim.dt
        over = [f"{dt / limit:.2g}x the {name} limit {limit:.3g} s" for name, limit in
                (("CFL", scene.dt_cfl), ("viscous 0.125 h^2/nu", scene.dt_viscous),
                 ("boundary viscous h^2/(16 beta nu)", scene.dt_boundary_viscous))
                if limit is not None and dt > limit * 1.0000001]
        return f"; dt {dt:.3g} s is {', '.join(over)}" if over else ""

    def check(self) -> None:
        try:
            self._check()
        except Diverged as exc:
            raise Diverged(str(exc) + self._dt_hint()) from None

    def quick_check(self) -> None:
        """The on-device health pass; runs the full :meth:`check` (to name the particle and the
        reason) as soon as it sees a non-finite value, a density beyond 30 % or Mach above 1."""
        sim = self.sim
        dev, speed, nonfinite = sim.state.health(sim.scene.fluid.rho0)
        if nonfinite or dev > DENSITY_DIVERGED or speed > MACH_DIVERGED * sim.scene.c0:
            self.check()

    def _check(self) -> None:
        sim, scene = self.sim, self.sim.scene
        snap = sim.snapshot()
        fluid = snap["kind"] == FLUID
        x, v, rho = snap["x"], snap["v"], snap["rho"]
        where = f"at step {sim.step_count} (t = {sim.time:.4g} s)"

        def at(i):
            return f"particle {i} at ({x[i][0]:.4g}, {x[i][1]:.4g})"

        def place(i):   # of a fluid particle: the density and Mach checks look at the fluid only
            return {"step": sim.step_count, "t": sim.time, "x": float(x[i][0]), "y": float(x[i][1])}

        self.checks += 1
        alive, expected = sim.particle_balance(snap["kind"])
        if alive != expected:
            st = sim.state
            raise Diverged(f"{abs(expected - alive)} particles "
                           f"{'lost' if alive < expected else 'appeared'} {where}: "
                           f"{alive} alive, expected {expected} (at the start {st.baseline} + spawned "
                           f"{int(st.spawned[None])} - removed at the outlet {int(st.removed[None])})")
        bad = ~np.isfinite(rho) | ~np.all(np.isfinite(v), axis=1) | ~np.all(np.isfinite(x), axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise Diverged(f"non-finite state {where}, {at(i)}")
        if not fluid.any():
            return
        dev = np.where(fluid, np.abs(rho / scene.fluid.rho0 - 1.0), 0.0)
        i_dev = int(np.argmax(dev))
        if dev[i_dev] > self.max_density_error:
            self.max_density_error, self.max_density_error_at = float(dev[i_dev]), place(i_dev)
        if dev[i_dev] > DENSITY_DIVERGED:
            raise Diverged(f"density {rho[i_dev]:.4g} kg/m^3 (more than 30 % off rho0) {where}, {at(i_dev)}")
        speed = np.where(fluid, np.hypot(v[:, 0], v[:, 1]), 0.0)
        i_v = int(np.argmax(speed))
        mach = float(speed[i_v] / scene.c0)
        if mach > self.max_mach:
            self.max_mach, self.max_mach_at = mach, place(i_v)
        if mach > MACH_DIVERGED:
            raise Diverged(f"Mach number {mach:.3g} (|v| = {speed[i_v]:.4g} m/s, "
                           f"c0 = {scene.c0:.4g} m/s) {where}, "
                           f"{at(i_v)}")
        lo, hi = sim.layout.box_lo, sim.layout.box_hi
        outside = fluid & ((x[:, 0] < lo[0]) | (x[:, 0] > hi[0]) | (x[:, 1] < lo[1]) | (x[:, 1] > hi[1]))
        if scene.has_walls:
            outside |= fluid & ((x[:, 1] < 0.0) | (x[:, 1] > scene.domain.width))
        if outside.any():
            i = int(np.argmax(outside))
            raise Diverged(f"fluid particle left the domain {where}, {at(i)}")
        rho_max = float(np.max(np.where(fluid, rho / scene.fluid.rho0, 0.0)))
        c_max = scene.c0 * rho_max ** (0.5 * (scene.fluid.gamma - 1))
        dt_acoustic = scene.h / (c_max + speed[i_v])
        if sim.dt > dt_acoustic:
            raise Diverged(f"dt {sim.dt:.3g} s exceeds the acoustic limit "
                           f"h/(c_max + |v|_max) = {dt_acoustic:.3g} s "
                           f"{where}, "
                           f"fastest {at(i_v)}")
        acc = sim.state.acc.to_numpy()[: len(fluid)]
        a = np.where(fluid, np.hypot(acc[:, 0], acc[:, 1]), 0.0)
        i_a = int(np.argmax(a))
        if a[i_a] > 0:
            dt_force = 0.25 * math.sqrt(scene.h / a[i_a])
            if sim.dt > 4.0 * dt_force:
                raise Diverged(f"dt {sim.dt:.3g} s exceeds the force limit "
                               f"0.25 sqrt(h/|a|) = {dt_force:.3g} s "
                               f"four times over "
                               f"{where}, {at(i_a)} (|a| = {a[i_a]:.3g} m/s^2)")
            if sim.dt > dt_force:
                self.warnings["force_limit"] += 1
        if dev[i_dev] > DENSITY_WARNING:
            self.warnings["density_over_1pct"] += 1
        self._check_fluid_volume(rho[fluid], scene.fluid.rho0)
        if mach > MACH_WARNING:
            self.warnings["mach_over_0.1"] += 1
        if scene.has_body:   # fluid inside a body's true outline, where the body is now (taichi_sph.shapes)
            inside = fluid & inside_any(sim.body_shapes(), x)
            count = int(np.count_nonzero(inside))
            if count:
                self.warnings["penetrations"] += 1
                self.max_penetrating = max(self.max_penetrating, count)

    def _check_fluid_volume(self, rho_fluid: np.ndarray, rho0: float) -> None:
        """The fluid's volume sum_i m / rho_i = dp^2 sum_i rho0 / rho_i over the initial fluid's
        N0 dp^2: off by more than the tolerance, a warning (the fluid region has emptied or
        crowded, e.g. fluid leaving faster than it enters)."""
        if not self.initial_fluid:
            return
        ratio = float(np.sum(rho0 / rho_fluid.astype(np.float64))) / self.initial_fluid
        error = abs(ratio - 1.0)
        if error > self.max_fluid_volume_error:
            self.max_fluid_volume_error = error
            self.max_fluid_volume_error_at = {"step": self.sim.step_count, "t": self.sim.time,
                                              "volume_ratio": ratio}
        if error > self.fluid_volume_tolerance:
            self.warnings["fluid_volume"] += 1

    def report(self) -> dict:
        return {"checks": self.checks, "every_steps": CHECK_EVERY_STEPS,
                "quick_every_steps": QUICK_CHECK_STEPS,
                "warnings": dict(self.warnings),
                "max_density_error": self.max_density_error, "max_mach": self.max_mach,
                "max_density_error_at": self.max_density_error_at, "max_mach_at": self.max_mach_at,
                "max_particles_inside_body": self.max_penetrating,
                "max_fluid_volume_error": self.max_fluid_volume_error,
                "max_fluid_volume_error_at": self.max_fluid_volume_error_at,
                "fluid_volume_tolerance": self.fluid_volume_tolerance}


def parse_checkpoint_every(text: str | None) -> tuple[str, float] | None:
    """``"600s"`` / ``"10min"`` (wall-clock) or ``"5000"`` (steps) -> ("seconds"|"steps", value)."""
    if text is None:
        return None
    t = text.strip().lower()
    try:
        if t.endswith("min"):
            value, unit = float(t[:-3]) * 60.0, "seconds"
        elif t.endswith("s"):
            value, unit = float(t[:-1]), "seconds"
        else:
            value, unit = float(int(t)), "steps"
    except ValueError:
        raise ValueError(f"--checkpoint-every: expected SECONDS (e.g. 600s, 10min) or STEPS (e.g. 5000), "
                         f"got {text!r}") from None
    if not value > 0:
        raise ValueError(f"--checkpoint-every: must be positive, got {text!r}")
    return unit, value


def run_headless(scene: Scene, out: Path | None, arch: str, stream=sys.stderr, *, checkpoint_every=None,
                 resume_state: dict | None = None, deterministic: bool = False,
                 stop_after_steps: int | None = None, write_particles=None, hooks=()) -> dict:
    """Run ``scene`` to its end time (or ``stop_after_steps``) and return the summary.

    ``checkpoint_every``: ("seconds"|"steps", value) from :func:`parse_checkpoint_every`;
    ``resume_state``: a state dict from :func:`taichi_sph_apps.checkpoint.read_checkpoint`;
    ``write_particles``: ("steps"|"seconds", value) from
    :func:`taichi_sph_apps.particle_output.parse_write_every`, the ParaView series in ``out``.
    ``hooks``: more :class:`RunLoop` hooks (the Python API's callback).
    The stepping, checks, checkpoints, progress and signals are :class:`RunLoop`'s.
    """
    from .particle_output import format_write_every, particle_output
    from taichi_sph.simulation import Simulation   # imports Taichi kernels; init_taichi came first

    for warning in scene.start_up_warnings():
        print(f"taichi-sph: warning: {warning}", file=stream, flush=True)
    wall_start = time.perf_counter()
    sim = Simulation(scene, deterministic=deterministic)
    if resume_state is not None:
        sim.load_state_dict(resume_state)
    setup_s = time.perf_counter() - wall_start
    total_steps = int(math.ceil(scene.t_end / sim.dt - 1e-9))
    if stop_after_steps is not None:
        total_steps = min(total_steps, int(stop_after_steps))
    particles = particle_output(sim, out, write_particles, total_steps, resumed=resume_state is not None)
    wake = wake_sampler(sim, total_steps)
    loop = RunLoop(sim, total_steps, out=out, checkpoint_every=checkpoint_every, stream=stream)
    if resume_state is not None:
        loop.earlier_wall_s = resume_state.get("wall_time_s")
    if write_particles is not None:   # a resume without --write-particles goes on writing them
        loop.checkpoint_extra = {"write_particles": format_write_every(write_particles)}
    status, reason = loop.run(list(hooks) + [h for h in (particles, wake) if h is not None])
    with IgnoreTermination():   # the results below are written even if a second signal comes
        wall_s = loop.wall_s
        note = loop.final_checkpoint(status, "--resume")
        if note:
            reason += f"; {note}"
        summary = build_summary(sim, scene, wall_s, setup_s, arch, status, reason, loop.monitor,
                                sim.particle_steps - loop.particle_steps_at_start,
                                wake=wake.report() if wake is not None else dict.fromkeys(WAKE_KEYS))
        summary["resumed_from_step"] = loop.steps_at_start if resume_state is not None else None
        if resume_state is not None:   # wall_time_s is this leg's; the whole run's where known
            summary["wall_time_all_legs_s"] = loop.total_wall_s
        summary["particle_output"] = particles.report() if particles is not None else None
        if out is not None:
            write_outputs(out, sim, summary)
    return summary


def body_coefficients(sim) -> list[tuple[str, dict, dict]]:
    """(name, force history, coefficients) of every body, each against its own diameter."""
    scene = sim.scene
    return [(name, history, coefficients(history, scene.fluid.rho0, scene.u_ref, body.diameter))
            for (name, history), body in zip(sim.force_histories().items(), scene.bodies)]


def _vortex_lift(sim, body, coeffs):
    """The vortex lift of a heaving circle (:func:`taichi_sph.diagnostics.vortex_lift`), whose
    spectrum gives its St; None for a body that does not heave or is not a circle (the potential
    added mass of other shapes is not modelled, so their St comes from the total lift)."""
    if body.heave_amplitude <= 0.0 or body.shape != "circle":
        return None
    from taichi_sph.body_motion import heave_acceleration
    from taichi_sph.diagnostics import vortex_lift
    from taichi_sph.open_boundaries import ramp_factor
    st = sim.scene.start
    steps = np.rint(coeffs["time"] / sim.dt).astype(int)
    ramps = np.array([ramp_factor(int(n), st.damping_steps, st.ramp_steps, st.ramp_shape) for n in steps])
    return vortex_lift(coeffs["cl"], heave_acceleration(body, coeffs["time"], ramps), body.diameter,
                       sim.scene.u_ref)


def _heave_strouhal(scene, body) -> dict:
    """The forcing of a heaving body as a Strouhal number, f D / U (lock-in: the wake's St equals it)."""
    if body.heave_amplitude <= 0.0:
        return {}
    return {"heave_st": body.heave_frequency * body.diameter / scene.u_ref}


def write_forces(out: Path, sim) -> None:
    """``out/forces.csv``: time, fx, fy, cd, cl of each recorded step; with several bodies each
    body's columns, prefixed with its name (``body1_fx``, ...)."""
    bodies = body_coefficients(sim)
    if not bodies:   # no body: the history is empty
        history = sim.force_history()
        write_forces_csv(out / "forces.csv", history["time"], {})
        return
    columns = {}
    for name, history, c in bodies:
        prefix = f"{name}_" if len(bodies) > 1 else ""
        columns.update({f"{prefix}fx": history["fx"], f"{prefix}fy": history["fy"],
                        f"{prefix}cd": c["cd"], f"{prefix}cl": c["cl"]})
    write_forces_csv(out / "forces.csv", bodies[0][1]["time"], columns)


def write_outputs(out: Path, sim, summary: dict) -> None:
    write_forces(out, sim)
    snap = sim.snapshot()
    final = {"x": snap["x"], "v": snap["v"], "rho": snap["rho"], "kind": snap["kind"],
             "time": np.float64(sim.time)}
    if "body_id" in snap:   # several bodies: whose each body particle is (a continuation needs it)
        final["body_id"] = snap["body_id"]
    if sim.motion is not None:   # where the moving bodies are: to draw them (render --from-run)
        final["body_center"] = np.asarray(sim.motion.center, dtype=np.float64)
        final["body_angle_deg"] = np.asarray(sim.motion.angles_degrees(), dtype=np.float64)
    write_npz(out / "final_state.npz", final)
    write_json(out / "summary.json", summary)


def build_summary(sim, scene: Scene, wall_s: float, setup_s: float, arch: str, status: str, reason,
                  monitor: StabilityMonitor | None = None, particle_steps: int | None = None,
                  wake: dict | None = None) -> dict:
    """``wake``: the window's recirculation length (:class:`taichi_sph_apps.wake_sampler.WakeSampler`),
    compared with the reference where it has one; ``run`` gives it, ``render`` and ``view`` do not."""
    window = scene.output.average_window
    bodies = [{"name": name, "diameter_m": body.diameter,
               **summarise_forces(coeffs, window, body.diameter, scene.u_ref,
                                  cl_vortex=_vortex_lift(sim, body, coeffs)),
               **_heave_strouhal(scene, body)}
              for (name, _, coeffs), body in zip(body_coefficients(sim), scene.bodies)]
    if bodies:   # the top-level coefficients are the first body's; St the wake's (wake_shedding)
        forces = {k: v for k, v in bodies[0].items() if k not in ("name", "diameter_m")}
        forces.update(wake_shedding(bodies))
    else:        # no body: an empty history, every coefficient None
        empty = coefficients(sim.force_history(), scene.fluid.rho0, scene.u_ref, scene.l_ref)
        forces = summarise_forces(empty, window, scene.l_ref, scene.u_ref)
    if wake is not None:
        forces.update(wake)
    counts = sim.counts()
    done = sim.particle_steps if particle_steps is None else particle_steps
    from .references import compare_with_reference
    compared = compare_with_reference(scene, forces) if status == "ok" else None
    return {
        "status": status,
        "reason": reason,
        **forces,   # the first body's (the only one's), St the wake's
        "bodies": bodies,   # every body's coefficients, by name, each against its own diameter
        "reference": {"velocity_m_s": scene.u_ref, "length_m": scene.l_ref, "density_kg_m3": scene.fluid.rho0,
                      "definition": "C = F / (0.5 rho0 U^2 D), U = mean inflow speed, D = body diameter"},
        "compared_with": compared,
        "steps": sim.step_count,
        "dt_s": sim.dt,
        "particles": sum(counts.values()),   # alive (the record count may still hold outflow particles
                                             # removed since the last sort)
        "particle_counts": counts,
        "sim_time_s": sim.time,
        "wall_time_s": wall_s,
        "setup_time_s": setup_s,
        "particle_steps_per_second": done / wall_s if wall_s > 0 else None,
        "arch": arch,
        "device": _device(),
        "deterministic": sim.deterministic,
        "stability": monitor.report() if monitor is not None else None,
        "start_up_warnings": scene.start_up_warnings(),
        "active_terms": sim.active_terms(),
        "derived": {"h": scene.h, "c0": scene.c0, "nu": scene.viscosity, "re": scene.reynolds,
                    "alpha": scene.alpha, "boundary_K": scene.boundary_K, "mass": scene.particle_mass,
                    "row_spacing": scene.row_spacing, "dt_cfl": scene.dt_cfl, "dt_viscous": scene.dt_viscous,
                    "dt_boundary_viscous": scene.dt_boundary_viscous},
        "scene": scene.to_dict(),
    }


def _device() -> dict | None:
    from taichi_sph.runtime import device_summary, taichi_status
    return device_summary() if taichi_status() else None


def estimate_memory_bytes(scene: Scene) -> int:
    """Rough memory a run needs: particle capacity times about 400 bytes (records, their sort
    copy, per-step scratch, NumPy copies at check time), plus the Taichi runtime."""
    d = scene.domain
    particles = d.length * d.width / (scene.dp * scene.row_spacing) * 1.3 + 1e4
    return int(particles * 400 + 300e6)


def available_memory_bytes() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _device_text(summary: dict) -> str:
    d = summary.get("device")
    return summary["arch"] if not d else f"{d['arch']} ({d['name']}, {d['type']})"


def _body_lines(summary: dict, num) -> list[str]:
    """One line per body when there are several (the C_D and C_L lines above are the first's, the
    St line the wake's: :func:`taichi_sph.diagnostics.wake_shedding`)."""
    bodies = summary.get("bodies") or []
    if len(bodies) < 2:
        return []
    width = max(len(b["name"]) for b in bodies)
    return [f"{b['name']:<{max(11, width + 1)}}C_D {num(b['cd'])}{_plus_minus(b.get('cd_uncertainty'))} "
            f"(pressure {num(b['cd_pressure'])}, viscous {num(b['cd_viscous'])}), "
            f"C_L mean {num(b['cl_mean'])}{_lift_split(b, num)}, amplitude {num(b['cl_amplitude'])}, "
            f"St {num(b['st'])}"
            for b in bodies]


def _lift_split(summary: dict, num) -> str:
    """" (pressure -1.0500, viscous -0.1200)": the mean lift's split, where the history had it."""
    if summary.get("cl_pressure") is None or summary.get("cl_viscous") is None:
        return ""
    return f" (pressure {num(summary['cl_pressure'])}, viscous {num(summary['cl_viscous'])})"


def _plus_minus(uncertainty) -> str:
    """" ± 0.0123" (half the difference of the averaging window's halves), or "" where not known."""
    return "" if uncertainty is None else f" ± {uncertainty:.4f}"


def _drift_line(summary: dict) -> list[str]:
    """A warning for each body whose mean C_D still moves across the averaging window
    (diagnostics.drag_drift): the first body's is the top-level summary's."""
    bodies = summary.get("bodies") or [dict(summary, name="body")]
    lines = []
    for b in bodies:
        drift = b.get("cd_drift")
        if drift is None or abs(drift) <= MAX_CD_DRIFT:
            continue
        who = f" of {b['name']}" if len(bodies) > 1 else ""
        lines.append(f"warning     C_D{who} not yet stationary: the window's second half averages "
                     f"{100 * drift:+.1f} % from its first (over {100 * MAX_CD_DRIFT:.0f} %); a longer run "
                     f"or a later window would move the mean")
    return lines


def _background_line(summary: dict, num) -> list[str]:
    """The background pressure's share of the pressure part, where the run has one: a diagnostic of
    the discrete pressure sum (zero in the continuum). It is not the drag a run without P_b would
    give: the particles settle so that the total balances the flow (docs/validation.md)."""
    share = summary.get("cd_background")
    if not share:
        return []
    return [f"            of which background-pressure share {num(share, '{:+.4f}')} "
            f"(a diagnostic, zero in the continuum; not an error to subtract)"]


def _seen_at(where: dict | None) -> str:
    """" (t = 12.3 s, (2.51, 1.30))" for a monitor's largest value, or "" where none was kept."""
    if not where:
        return ""
    return f" (t = {where['t']:.4g} s, ({where['x']:.3g}, {where['y']:.3g}))"


def _fluid_volume_text(stab: dict) -> str:
    """", fluid volume off > 1.8 % 3 (max 6.1 % at t = 9.5 s)" for the stability line; "" for a
    summary written before the monitor kept it."""
    if "max_fluid_volume_error" not in stab:
        return ""
    at = stab.get("max_fluid_volume_error_at")
    when = f" at t = {at['t']:.4g} s" if at else ""
    count = stab["warnings"].get("fluid_volume", 0)
    return (f", fluid volume off > {100 * stab['fluid_volume_tolerance']:.1f} % {count} "
            f"(max {100 * stab['max_fluid_volume_error']:.2f} %{when})")


def _wake_line(summary: dict, num) -> list[str]:
    """The window's mean recirculation length, where the run sampled it."""
    if summary.get("wake_length_samples") is None:
        return []
    scatter = summary.get("wake_length_scatter")
    return [f"wake L/D    {num(summary.get('wake_length'))} behind the body's rear (centreline of the mean "
            f"flow over {summary['wake_length_samples']} snapshots, t = "
            f"{summary['wake_length_from_s']:.2f}..{summary['wake_length_to_s']:.2f} s"
            + (f"; one snapshot's scatter ± {scatter:.3f}" if scatter is not None else "") + ")"]


def format_report(summary: dict) -> str:
    def num(value, fmt="{:.4f}"):
        return "n/a" if value is None else fmt.format(value)

    counts = summary["particle_counts"]
    lines = [
        f"status      {summary['status']}" + (f" ({summary['reason']})" if summary["reason"] else ""),
        f"C_D         {num(summary['cd'])}{_plus_minus(summary.get('cd_uncertainty'))}  "
        f"(pressure {num(summary['cd_pressure'])}, "
        f"viscous {num(summary['cd_viscous'])}; mean over t = {num(summary['average_from_s'], '{:.2f}')}"
        f"..{num(summary['average_to_s'], '{:.2f}')} s)",
        *_background_line(summary, num),
        *_drift_line(summary),
        f"C_L         mean {num(summary['cl_mean'])}{_lift_split(summary, num)}, "
        f"rms {num(summary['cl_rms'])}, "
        f"amplitude {num(summary['cl_amplitude'])}"
        + (f" ({num(summary['cl_amplitude_band'])} in the shedding band St 0.05-0.5)"
           if summary.get("cl_amplitude_band") is not None else ""),
        f"St          {num(summary['st'])}" + (
            f"  ({summary.get('no_shedding') or 'steady wake: no shedding peak'})"
            if summary["st"] is None else
            f" ± {summary.get('st_uncertainty') or 0:.4f} "
            f"(peak {summary.get('shedding_snr') or 0:.0f} times the "
            f"band's noise floor" + (f"; {summary['st_source']}" if summary.get("st_source", "lift") != "lift"
                                     else "") + ")") + (
            f"; forcing f D / U = {summary['heave_st']:.4f}" if summary.get("heave_st") else ""),
        *_body_lines(summary, num),
        *_wake_line(summary, num),
        f"particles   {summary['particles']} (fluid {counts['fluid']}, wall {counts['wall']}, "
        f"body {counts['body']}, "
        f"inflow {counts['inflow']}, outflow {counts['outflow']})",
        f"steps       {summary['steps']} (dt = {summary['dt_s']:.4g} s), "
        f"simulated {summary['sim_time_s']:.3f} s",
        f"wall time   {summary['wall_time_s']:.1f} s on {_device_text(summary)}, "
        f"{num(summary['particle_steps_per_second'], '{:.3g}')} particle-steps/s",
    ]
    ref = summary.get("compared_with")
    if ref:
        names = {"cd": "C_D", "st": "St", "cl_amplitude": "C_L amplitude", "cl_mean": "mean C_L",
                 "wake_length": "wake L/D"}
        parts = []
        for key, (low, high) in ref["values"].items():
            if key not in summary:   # a quantity this command does not measure (render: no wake)
                continue
            shown = f"{low:.4g}" if low == high else f"{low:.4g}-{high:.4g}"
            err = ref["errors"].get(key)
            band = ref.get("compared_as", {}).get(key) == "cl_amplitude_band"
            parts.append(f"{names.get(key, key)}{' (shedding band)' if band else ''} {shown} "
                         f"(error {'n/a' if err is None else f'{100 * err:+.1f} %'})")
        lines.append(f"reference   {ref['name']}: " + ", ".join(parts))
    files = summary.get("particle_output")
    if files:
        per_file = files["write_per_file_s"]
        lines.append(f"paraview    {files['files_written']} times, every {files['every']}: "
                     f"{', '.join(files['collections'].values())}"
                     + (f" ({1e3 * per_file:.0f} ms a time)" if per_file else ""))
    stab = summary.get("stability")
    if stab:
        w = stab["warnings"]
        lines.append(f"stability   max |rho/rho0 - 1| {100 * stab['max_density_error']:.2f} %"
                     f"{_seen_at(stab.get('max_density_error_at'))}, "
                     f"max Mach {stab['max_mach']:.3f}{_seen_at(stab.get('max_mach_at'))}; "
                     f"warnings in {stab['checks']} checks: "
                     f"density > 1 % {w['density_over_1pct']}, Mach > 0.1 {w['mach_over_0.1']}, "
                     f"penetrations {w['penetrations']}, force limit {w['force_limit']}"
                     + _fluid_volume_text(stab))
    return "\n".join(lines)
