"""A simulation: owns the Taichi state of one scene and advances it step by step.

It selects its parts once from the scene (grid periodicity, boundary terms, inflow/outflow) and
records the force on the body every ``output.force_every`` steps. It never draws or writes files;
the apps do that from :meth:`Simulation.snapshot` and :meth:`Simulation.force_history`.
"""

import numpy as np
import taichi as ti

from .geometry import build_layout, estimate_capacity
from .neighbours import CellGrid
from .open_boundaries import ramp_factor
from .accurate_scheme import AccurateScheme
from .paper_scheme import PaperScheme
from .scene import Scene
from .state import BODY, FLUID, INFLOW, OUTFLOW, WALL, ParticleState

SCHEMES = {"paper": PaperScheme, "accurate": AccurateScheme}
SCHEME_SUMMARIES = {
    "paper": "the paper's method as published (Kia et al. 2012): artificial viscosity on approaching pairs, "
             "Monaghan-Kajtar boundary forces, XSPH, Shepard filter, Verlet",
    "accurate": "recommended: Morris laminar viscosity, Adami dummy-particle walls and body, delta-SPH density "
                "diffusion, Lind particle shifting, non-reflecting outlet, symplectic Euler ([accurate] keys)",
}
HISTORY_CHUNK = 1024


class CapacityError(RuntimeError):
    pass


class Simulation:
    """``optimised`` (default) is the fast path of assets/bench/NOTES.md (the EOS fused into the
    neighbour sort, the body force summed in the rate loop); False runs the plain kernel sequence
    (sort, EOS, rate loop, force reduction), which it must match bit for bit."""

    def __init__(self, scene: Scene, deterministic: bool = False, optimised: bool = True):
        self.scene = scene
        layout = build_layout(scene)
        self.layout = layout
        self.state = ParticleState(estimate_capacity(scene, layout))
        self.state.load(layout.x, layout.v, layout.rho, layout.kind)
        periodic = (scene.domain.periodic_x, scene.domain.side_walls == "periodic")
        self.grid = CellGrid(layout.box_lo, layout.box_hi, 2.0 * scene.h, self.state.capacity,
                             periodic=periodic, deterministic=deterministic)
        has_walls = layout.count(WALL) > 0
        self.has_body = layout.count(BODY) > 0
        self.deterministic = bool(deterministic)
        self.optimised = bool(optimised)
        self.scheme = SCHEMES[scene.scheme](scene, self.state, self.grid, has_walls, self.has_body,
                                            deterministic=self.deterministic, fused=self.optimised)
        self.dt = float(scene.time_step)
        # start-up damping: v *= exp(-dt / tau) per step, tau = 1 / omega of the slowest acoustic
        # mode across the domain (W / (pi c0)), i.e. critical damping of that mode
        tau = scene.domain.width / (np.pi * scene.c0)
        self.damping_factor = float(np.exp(-self.dt / tau))
        self.step_count = 0
        self.particle_steps = 0
        self._history = ti.Vector.field(4, ti.f64, shape=HISTORY_CHUNK)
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

    def step(self) -> None:
        """Advance one time step with the scheme's integrator (one rate evaluation per step) and
        record the force on the body of that evaluation every ``output.force_every`` steps."""
        scene, scheme, n = self.scene, self.scheme, self.step_count
        st = scene.start
        ramp = ramp_factor(n, st.damping_steps, st.ramp_steps, st.ramp_shape)
        damp = self.damping_factor if n < st.damping_steps else 1.0
        scheme.advance(n, self.dt, ramp, damp)
        if self.has_body and n % scene.output.force_every == 0:
            scheme.reduce_body_force(self._history, len(self._pending))
            self._pending.append(n)
            if len(self._pending) == HISTORY_CHUNK:
                self._flush_history()
        self.particle_steps += self.particle_count
        self.step_count += 1
        if self.state.overflow[None]:
            raise CapacityError(f"particle capacity {self.state.capacity} exceeded at step {n} "
                                f"(t = {self.time:.4g} s): the inflow could not spawn")

    def run_steps(self, steps: int) -> None:
        for _ in range(int(steps)):
            self.step()

    # ---- outputs -----------------------------------------------------------------------------
    def _flush_history(self) -> None:
        if self._pending:
            data = self._history.to_numpy()[: len(self._pending)]
            self._history_chunks.append(data)
            self._history_steps.extend(self._pending)
            self._pending = []

    def force_history(self) -> dict[str, np.ndarray]:
        """Force on the body per metre of span: time, fx, fy and their pressure/viscous parts."""
        self._flush_history()
        data = np.concatenate(self._history_chunks) if self._history_chunks else np.zeros((0, 4))
        steps = np.asarray(self._history_steps, dtype=np.int64)
        return {"step": steps, "time": steps * self.dt,
                "fx_pressure": data[:, 0], "fy_pressure": data[:, 1],
                "fx_viscous": data[:, 2], "fy_viscous": data[:, 3],
                "fx": data[:, 0] + data[:, 2], "fy": data[:, 1] + data[:, 3]}

    # ---- restart ------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything a restart needs: the live particle records (inflow and outflow buffers
        included), the step and particle-step counters (the time, the Shepard/Euler cadence and
        the ramp follow from the step) and the force history so far."""
        history = self.force_history()
        records = self.state.records()
        if hasattr(self.scheme, "extra_records"):   # scheme scratch a resume needs (prefixed "scheme_")
            records.update({f"scheme_{k}": v for k, v in self.scheme.extra_records().items()})
        return {"records": records, "step_count": self.step_count,
                "particle_steps": self.particle_steps, "dt": self.dt,
                "history_steps": history["step"],
                "history": np.stack([history["fx_pressure"], history["fy_pressure"],
                                     history["fx_viscous"], history["fy_viscous"]], axis=1)}

    def load_state_dict(self, data: dict) -> None:
        """Continue from :meth:`state_dict` of a simulation of the same scene."""
        if abs(float(data["dt"]) - self.dt) > 1e-12 * self.dt:
            raise ValueError(f"checkpoint time step {float(data['dt']):.6g} s differs from this scene's {self.dt:.6g} s")
        records = data["records"]
        self.state.restore({k: v for k, v in records.items() if not k.startswith("scheme_")})
        if hasattr(self.scheme, "load_extra_records"):
            self.scheme.load_extra_records({k[7:]: v for k, v in records.items() if k.startswith("scheme_")})
        self.step_count = int(data["step_count"])
        self.particle_steps = int(data["particle_steps"])
        self._pending = []
        self._history_steps = [int(s) for s in data["history_steps"]]
        self._history_chunks = [np.asarray(data["history"], dtype=np.float64).reshape(-1, 4)]

    def active_terms(self) -> list[str]:
        return self.scheme.active_terms()

    def snapshot(self) -> dict[str, np.ndarray]:
        return self.state.snapshot()

    def counts(self) -> dict[str, int]:
        kinds = self.state.p.kind.to_numpy()[: self.particle_count]
        return {name: int(np.count_nonzero(kinds == k)) for k, name in
                ((FLUID, "fluid"), (WALL, "wall"), (BODY, "body"), (INFLOW, "inflow"), (OUTFLOW, "outflow"))}
