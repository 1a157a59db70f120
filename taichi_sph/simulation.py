"""A simulation: owns the Taichi state of one scene and advances it step by step.

It selects its parts once from the scene (grid periodicity, boundary terms, inflow/outflow) and
records the force on the body every ``output.force_every`` steps. It never draws or writes files;
the apps do that from :meth:`Simulation.snapshot` and :meth:`Simulation.force_history`.
"""

import numpy as np
import taichi as ti

from .body_motion import BodyMotion
from .geometry import build_layout, estimate_capacity
from .neighbours import CellGrid
from .open_boundaries import ramp_factor
from .scheme_base import FORCE_PARTS
from .scene import Scene
from .state import BODY, FLUID, INFLOW, OUTFLOW, WALL, ParticleState
HISTORY_CHUNK = 1024


class CapacityError(RuntimeError):
    pass


def _device_has_f64() -> bool:
    """f64 in kernels on the device Taichi runs on (True before init_taichi: the CPU)."""
    from .runtime import current_device, taichi_status
    return current_device().float64 if taichi_status() else True


class Simulation:
    """``optimised`` (default) is the fast path of assets/bench/NOTES.md (the paper scheme's EOS
    fused into the neighbour sort); False runs the plain kernel sequence (sort, EOS, rate loop),
    which it must match bit for bit. ``f64_sums``: the body-force sums in f64 (default: where
    the device has f64); False forces the f32 tree of devices without it.

    No step reads anything back from the device: the particle-step tally and the capacity
    overflow are read every ``flush_every`` steps and at the end of :meth:`run_steps`."""

    def __init__(self, scene: Scene, deterministic: bool = False, optimised: bool = True,
                 f64_sums: bool | None = None):
        self.scene = scene
        layout = build_layout(scene)
        self.layout = layout
        spec = scene.scheme_spec
        # the record: the scheme's fields, plus a body id with several bodies, plus each body
        # particle's offset from its centre when a body moves, and that of its nearest surface
        # point when a body spins (the wall velocity of its no-slip ghost)
        body_fields = ((("body_id",) if len(scene.bodies) > 1 else ())
                       + (("x_body",) if scene.moving_bodies else ())
                       + (("x_wall",) if scene.spinning_bodies and scene.dummy_walls else ()))
        self.state = ParticleState(estimate_capacity(scene, layout),
                                   record_fields=tuple(spec.record_fields) + body_fields)
        self.state.load(layout.x, layout.v, layout.rho, layout.kind, body_id=layout.body_id,
                        x_body=layout.x_body, x_wall=layout.x_wall)
        periodic = (scene.domain.periodic_x, scene.domain.side_walls == "periodic")
        self.grid = CellGrid(layout.box_lo, layout.box_hi, 2.0 * scene.h, self.state.capacity,
                             periodic=periodic, deterministic=deterministic)
        has_walls = layout.count(WALL) > 0
        self.has_body = layout.count(BODY) > 0
        self.deterministic = bool(deterministic)
        self.optimised = bool(optimised)
        self.f64_sums = _device_has_f64() if f64_sums is None else bool(f64_sums)
        self.scheme = spec.implementation_class()(scene, self.state, self.grid, has_walls, self.has_body,
                                                  deterministic=self.deterministic, f64_sums=self.f64_sums,
                                                  optimised=self.optimised)
        self.dt = float(scene.time_step)
        # start-up damping: v *= exp(-dt / tau) per step, tau = 1 / omega of the slowest acoustic
        # mode across the domain (W / (pi c0)), i.e. critical damping of that mode
        tau = scene.domain.width / (np.pi * scene.c0)
        self.damping_factor = float(np.exp(-self.dt / tau))
        self.step_count = 0
        self._particle_steps = 0          # tallied on the device since the last flush, see _flush_counters
        self._unflushed_steps = 0
        # the device tally is i32: flush before it could pass 2^31
        self.flush_every = max(1, min(1000, (2**31 - 1) // max(1, self.state.capacity)))
        self.n_bodies = len(scene.bodies)
        self.motion = BodyMotion(scene) if scene.moving_bodies else None
        # per body: fx, fy pressure, fx, fy viscous, fx, fy the background pressure's share (FORCE_PARTS)
        self.history_width = FORCE_PARTS * max(1, self.n_bodies)
        self._history = ti.Vector.field(self.history_width, ti.f64 if self.f64_sums else ti.f32,
                                        shape=HISTORY_CHUNK)
        self._history_steps: list[int] = []
        self._history_chunks: list[np.ndarray] = []
        self._pending: list[int] = []

    # ---- stepping ----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.step_count * self.dt

    @property
    def particle_count(self) -> int:
        return int(self.state.count[None])

    @property
    def particle_steps(self) -> int:
        """Particles times steps so far (live particles after each step), for throughput."""
        self._flush_counters()
        return self._particle_steps

    def _flush_counters(self) -> None:
        """Read the device tallies (a sync): the particle-step sum and the spawn overflow."""
        if self._unflushed_steps:
            self._particle_steps += int(self.state.counted_steps[None])
            self.state.counted_steps[None] = 0
            self._unflushed_steps = 0
        if self.state.overflow[None]:
            raise CapacityError(f"particle capacity {self.state.capacity} exceeded by step {self.step_count} "
                                f"(t = {self.time:.4g} s): the inflow could not spawn")

    def step(self) -> None:
        """Advance one time step with the scheme's integrator (one rate evaluation per step) and
        record the force on the body of that evaluation every ``output.force_every`` steps."""
        scene, scheme, n = self.scene, self.scheme, self.step_count
        st = scene.start
        ramp = ramp_factor(n, st.damping_steps, st.ramp_steps, st.ramp_shape)
        damp = self.damping_factor if n < st.damping_steps else 1.0
        if self.motion is not None:   # the bodies' prescribed motion at t_n, then on to t_{n+1}
            table = self.motion.kinematics(n * self.dt, ramp)
            scheme.set_body_motion(table)
            scheme.place_bodies()
            self.motion.advance(table, self.dt)
        scheme.advance(n, self.dt, ramp, damp)
        if self.has_body and n % scene.output.force_every == 0:
            scheme.reduce_body_force(self._history, len(self._pending))
            self._pending.append(n)
            if len(self._pending) == HISTORY_CHUNK:
                self._flush_history()
        self.state.count_step()
        self.step_count += 1
        self._unflushed_steps += 1
        if self._unflushed_steps >= self.flush_every:
            self._flush_counters()

    def run_steps(self, steps: int) -> None:
        for _ in range(int(steps)):
            self.step()
        self._flush_counters()

    def particle_balance(self, kinds: np.ndarray | None = None) -> tuple[int, int]:
        """(alive, expected): particles alive now, and alive at the start + spawned at the inlet
        - removed at the outlet. They differ only if particles were lost (or made) elsewhere."""
        if kinds is None:
            kinds = self.state.p.kind.to_numpy()[: self.particle_count]
        return self.state.balance(kinds)

    # ---- outputs -----------------------------------------------------------------------------
    def _flush_history(self) -> None:
        if self._pending:
            data = self._history.to_numpy()[: len(self._pending)]
            self._history_chunks.append(data)
            self._history_steps.extend(self._pending)
            self._pending = []

    def _history_data(self) -> np.ndarray:
        self._flush_history()
        return (np.concatenate(self._history_chunks) if self._history_chunks
                else np.zeros((0, self.history_width)))

    def force_history(self, body: int = 0) -> dict[str, np.ndarray]:
        """Force on body ``body`` (0: the first) per metre of span, in the lab frame: time, fx, fy,
        their pressure/viscous parts, and the share of the pressure part that the background
        pressure alone gives (``fx_background``, ``fy_background``; zero for a constant pressure
        on a closed body in the continuum, so it measures a discretisation error of the force)."""
        data = self._history_data()[:, FORCE_PARTS * body:FORCE_PARTS * (body + 1)]
        steps = np.asarray(self._history_steps, dtype=np.int64)
        return {"step": steps, "time": steps * self.dt,
                "fx_pressure": data[:, 0], "fy_pressure": data[:, 1],
                "fx_viscous": data[:, 2], "fy_viscous": data[:, 3],
                "fx_background": data[:, 4], "fy_background": data[:, 5],
                "fx": data[:, 0] + data[:, 2], "fy": data[:, 1] + data[:, 3]}

    def force_histories(self) -> dict[str, dict[str, np.ndarray]]:
        """:meth:`force_history` of every body, by the body's name."""
        return {name: self.force_history(k) for k, name in enumerate(self.scene.body_names)}

    def body_shapes(self) -> tuple:
        """The bodies' outlines where they are now (moved and turned by their prescribed motion)."""
        shapes = self.scene.body_shapes
        if self.motion is None:
            return shapes
        angles = self.motion.angles_degrees()
        return tuple(shape.moved(center, angle)
                     for shape, center, angle in zip(shapes, self.motion.center, angles))

    # ---- restart ------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything a restart needs: the live particle records (inflow and outflow buffers
        included), the step and particle-step counters (the time, the Shepard/Euler cadence and
        the ramp follow from the step) and the force history so far."""
        data = self._history_data()
        records = self.state.records()
        out = {"records": records, "step_count": self.step_count,
               "particle_steps": self.particle_steps, "dt": self.dt,
               "history_steps": np.asarray(self._history_steps, dtype=np.int64), "history": data}
        if self.motion is not None:
            out["body_theta"], out["body_center"] = self.motion.theta.copy(), self.motion.center.copy()
        return out

    def load_state_dict(self, data: dict) -> None:
        """Continue from :meth:`state_dict` of a simulation of the same scene."""
        if abs(float(data["dt"]) - self.dt) > 1e-12 * self.dt:
            raise ValueError(f"checkpoint time step {float(data['dt']):.6g} s differs from this scene's "
                             f"{self.dt:.6g} s")
        records = data["records"]
        self.state.restore(records)
        self.step_count = int(data["step_count"])
        self._particle_steps = int(data["particle_steps"])
        self._unflushed_steps = 0
        self._pending = []
        self._history_steps = [int(s) for s in data["history_steps"]]
        self._history_chunks = [_history_of_width(np.asarray(data["history"], dtype=np.float64),
                                                  max(1, self.n_bodies))]
        if self.motion is not None:
            self.motion.restore({"theta": data["body_theta"], "center": data["body_center"]})

    def active_terms(self) -> list[str]:
        """The terms the scheme's kernels compiled in so far (all of them after the first step)."""
        return self.scheme.active_terms()

    def snapshot(self) -> dict[str, np.ndarray]:
        return self.state.snapshot()

    def counts(self) -> dict[str, int]:
        kinds = self.state.p.kind.to_numpy()[: self.particle_count]
        return {name: int(np.count_nonzero(kinds == k)) for k, name in
                ((FLUID, "fluid"), (WALL, "wall"), (BODY, "body"), (INFLOW, "inflow"), (OUTFLOW, "outflow"))}


def _history_of_width(history: np.ndarray, n_bodies: int) -> np.ndarray:
    """A checkpoint's force history as FORCE_PARTS columns per body; one written before the
    background-pressure share was recorded (four per body) gets zeros there."""
    if not history.size:
        return history.reshape(0, FORCE_PARTS * n_bodies)
    history = history.reshape(len(history), -1)
    parts = history.shape[1] // n_bodies
    if parts == FORCE_PARTS:
        return history
    out = np.zeros((len(history), FORCE_PARTS * n_bodies))
    for k in range(n_bodies):
        out[:, FORCE_PARTS * k:FORCE_PARTS * k + parts] = history[:, parts * k:parts * (k + 1)]
    return out
