"""Particle state: structure-of-arrays Taichi fields sized to a capacity, with an active count.

Particles ``0 .. count-1`` are live; the inflow appends at ``count`` and the outflow marks a
particle ``DEAD``, which the next neighbour sort drops, so the arrays are never reallocated.
"""

import numpy as np
import taichi as ti

# particle kinds
FLUID, WALL, BODY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4, 5

# the persistent record, reordered by the neighbour sort; everything else is per-step scratch
RECORD = dict(x=ti.math.vec2, v=ti.math.vec2, v_prev=ti.math.vec2, v_xsph=ti.math.vec2, rho=ti.f32,
              rho_prev=ti.f32, kind=ti.i32)   # v_xsph: eps * v_hat of the last step


@ti.func
def is_fluid_like(kind: ti.i32) -> ti.i32:
    """Fluid, inflow and outflow particles carry density and velocity for the SPH sums."""
    return kind == FLUID or kind == INFLOW or kind == OUTFLOW


@ti.func
def is_boundary(kind: ti.i32) -> ti.i32:
    return kind == WALL or kind == BODY


@ti.data_oriented
class ParticleState:
    """All particles of a simulation; ``p`` is the persistent record, the rest per-step scratch."""

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self.p = ti.Struct.field(RECORD, shape=self.capacity, layout=ti.Layout.SOA)
        self.spare = ti.Struct.field(RECORD, shape=self.capacity, layout=ti.Layout.SOA)
        self.count = ti.field(ti.i32, shape=())          # live particles (plus freshly spawned)
        self.overflow = ti.field(ti.i32, shape=())       # spawns refused for lack of capacity
        # the particle balance since load/restore: alive = baseline + spawned - removed (see balance())
        self.spawned = ti.field(ti.i32, shape=())        # inflow particles created
        self.removed = ti.field(ti.i32, shape=())        # outflow particles past the removal line
        self.baseline = 0
        self.counted_steps = ti.field(ti.i32, shape=())  # sum of count over steps since the last flush
        # per-step scratch, written by the rate loop and read by the integrator
        self.p_over_rho2 = ti.field(ti.f32, shape=self.capacity)
        self.sound = ti.field(ti.f32, shape=self.capacity)
        self.acc = ti.Vector.field(2, ti.f32, shape=self.capacity)
        self.drho = ti.field(ti.f32, shape=self.capacity)
        self.xsph = ti.Vector.field(2, ti.f32, shape=self.capacity)
        self._health_out = ti.field(ti.f32, shape=3)     # see health()

    def load(self, x: np.ndarray, v: np.ndarray, rho: np.ndarray, kind: np.ndarray) -> None:
        n = len(x)
        if n > self.capacity:
            raise ValueError(f"{n} particles exceed the capacity {self.capacity}")
        pad = self.capacity - n
        x = np.concatenate([x, np.zeros((pad, 2))]).astype(np.float32)
        v = np.concatenate([v, np.zeros((pad, 2))]).astype(np.float32)
        rho = np.concatenate([rho, np.ones(pad) * (rho[0] if n else 1.0)]).astype(np.float32)
        kind = np.concatenate([kind, np.full(pad, DEAD)]).astype(np.int32)
        self.p.x.from_numpy(x)
        self.p.v.from_numpy(v)
        self.p.v_prev.from_numpy(v)
        self.p.v_xsph.from_numpy(np.zeros_like(v))
        self.p.rho.from_numpy(rho)
        self.p.rho_prev.from_numpy(rho)
        self.p.kind.from_numpy(kind)
        self._reset_counters(n, int(np.count_nonzero(kind[:n] != DEAD)))

    def _reset_counters(self, count: int, alive: int) -> None:
        self.count[None] = count
        self.overflow[None] = 0
        self.spawned[None] = 0
        self.removed[None] = 0
        self.counted_steps[None] = 0
        self.baseline = alive

    @ti.kernel
    def count_step(self):
        """counted_steps += count: the particle-step tally, kept on the device (no per-step read)."""
        self.counted_steps[None] += self.count[None]

    def balance(self, kinds: np.ndarray) -> tuple[int, int]:
        """(particles alive, particles expected): ``kinds`` of the live records (a snapshot's),
        expected = the alive count at load/restore + spawned - removed."""
        alive = int(np.count_nonzero(kinds != DEAD))
        return alive, self.baseline + int(self.spawned[None]) - int(self.removed[None])

    @ti.kernel
    def _health(self, rho0: ti.f32, out: ti.template()):
        out[0] = 0.0
        out[1] = 0.0
        out[2] = 0.0
        for i in range(self.count[None]):
            if self.p.kind[i] == FLUID:
                rho = self.p.rho[i]
                v = self.p.v[i]
                finite = (rho == rho) and (v.x == v.x) and (v.y == v.y) and ti.abs(rho) < 1e30 \
                    and ti.abs(v.x) < 1e30 and ti.abs(v.y) < 1e30
                if finite:
                    ti.atomic_max(out[0], ti.abs(rho / rho0 - 1.0))
                    ti.atomic_max(out[1], v.dot(v))
                else:
                    out[2] += 1.0

    def health(self, rho0: float) -> tuple[float, float, int]:
        """(max |rho/rho0 - 1|, max |v|, number of non-finite fluid particles), one cheap pass."""
        self._health(rho0, self._health_out)
        out = self._health_out.to_numpy()
        return float(out[0]), float(np.sqrt(out[1])), int(out[2])

    def records(self) -> dict[str, np.ndarray]:
        """Every persistent field of the live particles, for a restartable checkpoint."""
        n = self.count[None]
        return {name: getattr(self.p, name).to_numpy()[:n] for name in RECORD}

    def restore(self, records: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`records`: the live particles exactly as saved, the rest DEAD."""
        n = len(records["kind"])
        if n > self.capacity:
            raise ValueError(f"{n} particles exceed the capacity {self.capacity}")
        for name in RECORD:
            field = getattr(self.p, name)
            data = field.to_numpy()
            data[:n] = records[name]
            if name == "kind":
                data[n:] = DEAD
            field.from_numpy(data)
        self._reset_counters(n, int(np.count_nonzero(np.asarray(records["kind"]) != DEAD)))

    def snapshot(self) -> dict[str, np.ndarray]:
        """Copy the live particles to NumPy (output cadence only; DEAD ones not yet dropped by
        the sort included)."""
        n = self.count[None]
        return {name: getattr(self.p, name).to_numpy()[:n] for name in ("x", "v", "rho", "kind")}


@ti.func
def copy_record(src: ti.template(), i: ti.i32, dst: ti.template(), j: ti.i32):
    """Copy particle record i of ``src`` to slot j of ``dst`` (every field of RECORD)."""
    dst.x[j] = src.x[i]
    dst.v[j] = src.v[i]
    dst.v_prev[j] = src.v_prev[i]
    dst.v_xsph[j] = src.v_xsph[i]
    dst.rho[j] = src.rho[i]
    dst.rho_prev[j] = src.rho_prev[i]
    dst.kind[j] = src.kind[i]
