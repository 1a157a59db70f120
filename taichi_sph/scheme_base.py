"""What every scheme shares: the scene's constants, the equation of state, the Monaghan-Kajtar
wall pair, the inflow/outflow buffers (their Shepard sums and their per-step update), the
body-force sum and the record of the terms compiled in.

A scheme subclasses :class:`SchemeBase`, keeps its own rate loops and integrator, and is declared
in :mod:`taichi_sph.schemes` (its record fields, time-step rule and wall model).
"""
import taichi as ti

from .equation_of_state import tait_pressure, tait_sound_speed
from .blocked import BlockedSum
from .open_boundaries import OpenBoundaries
from .smoothing import boundary_phi, wendland_c2_dwdr_over_r
from .state import BODY, FLUID, INFLOW, OUTFLOW, is_fluid_like
from .terms import boundary_repulsion_ib

# per body, the force history's parts: (Fx, Fy) pressure, (Fx, Fy) viscous, and (Fx, Fy) the share of
# the pressure part that comes from the background pressure alone (inside the pressure part; zero
# for a scheme without one)
FORCE_PARTS = 6


@ti.data_oriented
class SchemeBase:
    """The constructor every scheme has: the scene, the particle state, the neighbour grid,
    whether the scene has walls and a body, ``deterministic`` (a fixed order of spawns and sums),
    ``f64_sums`` (sum the body force in f64; False: in f32 along the same fixed tree, for devices
    without f64, see :class:`BlockedSum`) and ``optimised`` (the scheme's fast path where it has
    one, which must match the plain path bit for bit)."""

    def __init__(self, scene, state, grid, has_walls: bool, has_body: bool, deterministic: bool = False,
                 f64_sums: bool = True, optimised: bool = True):
        self._compiled_terms: list[str] = []
        self.state, self.grid = state, grid
        self.deterministic = bool(deterministic)
        f, b = scene.fluid, scene.boundary
        self.h = float(scene.h)
        self.inv_h = 1.0 / self.h
        self.inv_h2 = 1.0 / self.h**2
        self.inv_h4 = 1.0 / self.h**4
        self.mass = float(scene.particle_mass)                # fluid particle mass m = rho0 dp dy
        self.rho0 = float(f.rho0)
        self.gamma = float(f.gamma)
        self.p_background = float(scene.background_pressure)   # P_b, see Scene.background_pressure
        self.c0 = float(scene.c0)
        self.b_tait = float(scene.c0**2 * f.rho0 / f.gamma)   # B = c0^2 rho0 / gamma
        self.alpha = float(scene.alpha)                       # artificial viscosity, nu = alpha h c0 / 8
        # Monaghan-Kajtar boundary particles (the paper's walls)
        self.mass_b = float(b.mass_ratio * self.mass)         # boundary particle mass m_b
        self.k_over_beta = float(scene.boundary_K / b.beta)
        self.mass_factor = float(2.0 * self.mass_b / (self.mass + self.mass_b))
        self.tiny_r2 = float(1e-8 * self.h**2)
        self.body_force = ti.math.vec2(scene.sph.body_force_x, scene.sph.body_force_y)
        self.has_boundary = has_walls or has_body
        self.has_body = has_body
        self.wall_no_slip = has_walls and scene.domain.side_walls == "no_slip"
        self.has_inflow = scene.has_inflow
        self.outlet = self.outlet_condition(scene)
        self.outflow_term = f"outflow_buffer({self.outlet})"   # (a kernel turns f-strings into format calls)
        self.open = (OpenBoundaries(scene, state, outlet=self.outlet, f64_sums=f64_sums) if self.has_inflow
                     else None)
        cap = state.capacity
        if self.has_inflow:   # Shepard sums of the fluid seen by each inflow/outflow particle
            self.open_w = ti.field(ti.f32, shape=cap)
            self.open_v = ti.Vector.field(2, ti.f32, shape=cap)
            self.open_rho = ti.field(ti.f32, shape=cap)
        # the bodies: how many (several carry a body_id in the record), and whether they move
        # (then each body particle carries x_body, its offset from the body's centre at t = 0)
        self.n_bodies = max(1, len(scene.bodies)) if has_body else 0
        self.force_width = FORCE_PARTS * self.n_bodies
        self.several_bodies = self.n_bodies > 1
        self.moving = has_body and scene.moving_bodies
        self.spinning = "x_wall" in state.record   # a spinning body on dummy walls (Simulation's record)
        if self.has_body:   # force on each body from each fluid particle: per body (Fx, Fy) pressure,
            # (Fx, Fy) viscous, (Fx, Fy) the background pressure's share of the pressure part
            self.body_force_i = ti.Vector.field(self.force_width, ti.f32, shape=cap)
            self.body_force_sum = BlockedSum(cap, self._body_force_value, use_f64=f64_sums,
                                             width=self.force_width)
        if self.moving:   # per body: centre, (cos, sin) of its turn since t = 0, velocity, omega,
            # acceleration
            self.body_motion = ti.Vector.field(9, ti.f32, shape=self.n_bodies)

    def outlet_condition(self, scene) -> str:
        """The outlet condition of :class:`taichi_sph.open_boundaries.OpenBoundaries`: the
        pressure outlet, unless the scheme chooses another."""
        return "pressure"

    def uses(self, term: str, flag: bool = True) -> bool:
        """``flag``, and when it is true ``term`` is recorded as compiled in. Called at compile
        time from the kernels, as ``ti.static(self.uses("pressure"))`` or in
        ``if ti.static(self.uses("density_diffusion", self.has_delta)):``, so that
        :meth:`active_terms` lists what the kernels hold, not a hand-kept list."""
        if flag and term not in self._compiled_terms:
            self._compiled_terms.append(term)
        return flag

    def active_terms(self) -> list[str]:
        """The terms compiled into the kernels so far, in the order they were first compiled
        (every term a step uses once the scene has run a step; the Shepard filter once it ran)."""
        return list(self._compiled_terms)

    @ti.func
    def _add_body_force(self, acc: ti.template()):
        """The uniform body force f_i of the momentum equation, where the scene has one."""
        if ti.static(self.uses("body_force", self.body_force[0] != 0.0 or self.body_force[1] != 0.0)):
            acc.dvdt += self.body_force

    @ti.func
    def _monaghan_kajtar_pair(self, j: ti.i32, kind_j: ti.i32, v_i: ti.math.vec2, r_ij: ti.math.vec2,
                              r2: ti.f32, q: ti.f32, rho_i: ti.f32, c_i: ti.f32, acc: ti.template()):
        """Fluid particle i against boundary particle j of a Monaghan-Kajtar wall (the paper's):

            f_ib = (K / beta) r_ib / (r_ib^2) phi(q) 2 m_b / (m_i + m_b)     (Monaghan & Kajtar 2009)

        plus, on the body and on no-slip walls, the scheme's viscous term with rho_b = rho0,
        c_b = c0 and mass m_b, on the velocity relative to the boundary particle's own (zero for
        walls and fixed bodies; :meth:`_boundary_viscous`). ``v_i`` is the velocity the scheme's
        viscous term uses (the paper's lagged v^{n-1}). Adds to ``acc.dvdt`` and, for a body
        particle, to its body's share of ``acc.f_body``."""
        if r2 > self.tiny_r2:
            f_p = boundary_repulsion_ib(self.k_over_beta, self.mass_factor, r_ij, r2, boundary_phi(q))
            ti.static(self.uses("boundary_repulsion"))
            f_v = ti.math.vec2(0.0, 0.0)
            if ti.static(self.uses("boundary_viscosity", self.has_body or self.wall_no_slip)):
                if kind_j == BODY or ti.static(self.wall_no_slip):
                    grad_w = wendland_c2_dwdr_over_r(q, self.inv_h4) * r_ij
                    v_rel = v_i
                    if ti.static(self.moving):
                        v_rel = v_i - self.state.p.v[j]
                    f_v = self._boundary_viscous(v_rel, r_ij, r2, ti.sqrt(r2), grad_w, rho_i, c_i)
            self._add_wall_force(j, kind_j, f_p, f_v, acc)

    @ti.func
    def _body_of(self, j: ti.i32) -> ti.i32:
        """The body that body particle j belongs to (0 with a single body)."""
        b = 0
        if ti.static(self.several_bodies):
            b = self.state.p.body_id[j]
        return b

    @ti.func
    def _add_wall_force(self, j: ti.i32, kind_j: ti.i32, f_p: ti.math.vec2, f_v: ti.math.vec2,
                        acc: ti.template()):
        """dv_i/dt += f_p + f_v from boundary particle j; its reaction on the body, when j is one:
        ``acc.f_body[6 b .. 6 b + 3]`` += (f_p, f_v) for j's body b."""
        acc.dvdt += f_p + f_v
        if ti.static(self.has_body):
            if kind_j == BODY:
                b = self._body_of(j)
                for k in ti.static(range(self.n_bodies)):
                    if ti.static(not self.several_bodies) or b == k:
                        acc.f_body[FORCE_PARTS * k] += f_p.x
                        acc.f_body[FORCE_PARTS * k + 1] += f_p.y
                        acc.f_body[FORCE_PARTS * k + 2] += f_v.x
                        acc.f_body[FORCE_PARTS * k + 3] += f_v.y

    @ti.func
    def _add_background_share(self, j: ti.i32, f_b: ti.math.vec2, acc: ti.template()):
        """The part of body particle j's pressure force f_p that comes from the background pressure
        alone, ``acc.f_body[6 b + 4 .. 6 b + 5]`` += f_b (a diagnostic: already inside f_p)."""
        b = self._body_of(j)
        for k in ti.static(range(self.n_bodies)):
            if ti.static(not self.several_bodies) or b == k:
                acc.f_body[FORCE_PARTS * k + 4] += f_b.x
                acc.f_body[FORCE_PARTS * k + 5] += f_b.y

    @ti.func
    def _no_body_force(self):
        """The zero of ``acc.f_body`` (a 4-vector per body; one entry where the scene has none)."""
        return ti.Vector.zero(ti.f32, ti.static(max(1, self.force_width)))

    # ---- prescribed body motion ---------------------------------------------------------------
    @ti.kernel
    def place_bodies(self):
        """Body particles at x = c_b + R(theta_b) x_body, moving with v = u_b + omega_b e_z x (x - c_b)
        (the kinematics of :meth:`set_body_motion`); their velocity is what the fluid sees."""
        p = ti.static(self.state.p)
        ti.static(self.uses("moving_bodies"))
        for i in range(self.state.count[None]):
            if p.kind[i] == BODY:
                m = self.body_motion[self._body_of(i)]
                offset, velocity = self._rigid_motion(m, p.x_body[i])
                p.x[i] = ti.math.vec2(m[0], m[1]) + offset
                p.v[i] = velocity

    @ti.func
    def _wall_acceleration(self, i: ti.i32) -> ti.math.vec2:
        """Acceleration of boundary particle i: a_b - omega_b^2 (x - c_b) on a moving body, else 0."""
        a = ti.math.vec2(0.0, 0.0)
        if ti.static(self.moving):
            p = ti.static(self.state.p)
            if p.kind[i] == BODY:
                m = self.body_motion[self._body_of(i)]
                a = ti.math.vec2(m[7], m[8]) - m[6] * m[6] * (p.x[i] - ti.math.vec2(m[0], m[1]))
        return a

    @ti.func
    def _wall_velocity(self, i: ti.i32) -> ti.math.vec2:
        """Velocity of the body surface at the point nearest to body particle i, the v_w of the
        no-slip ghost v_g = 2 v_w - v~ (Adami, Hu & Adams 2012, eq. 23): the no-slip condition
        holds on the surface. On a spinning body that point moves faster than the particle
        itself, omega |x_wall| against omega |x_body|: with the particle's own velocity the
        ghost of a layer at depth d lags by 2 omega d, which at D/dp = 10 is 20-60 % of the
        surface speed. Without spin every point of a body has the same velocity."""
        p = ti.static(self.state.p)
        v = p.v[i]
        if ti.static(self.spinning):
            _, v = self._rigid_motion(self.body_motion[self._body_of(i)], p.x_wall[i])
        return v

    @ti.func
    def _rigid_motion(self, m, local: ti.math.vec2):
        """(offset from the centre, velocity) of the body point at ``local`` (its offset at t = 0)
        under the kinematics row m: R(theta) local, and u_b + omega e_z x R(theta) local."""
        offset = ti.math.vec2(m[2] * local.x - m[3] * local.y, m[3] * local.x + m[2] * local.y)
        return offset, ti.math.vec2(m[4], m[5]) + m[6] * ti.math.vec2(-offset.y, offset.x)

    def set_body_motion(self, motion) -> None:
        """Upload the bodies' kinematics, one row per body: cx, cy, cos(theta), sin(theta), ux, uy,
        omega, ax, ay (theta: the turn since t = 0)."""
        self.body_motion.from_numpy(motion.astype("float32"))

    @ti.func
    def _particle_eos(self, i: ti.i32):
        """P_i / rho_i^2 and c_i of a fluid-like particle (Tait EOS plus the background P_b)."""
        p = ti.static(self.state.p)
        ti.static(self.uses("tait_eos"))
        if is_fluid_like(p.kind[i]):
            rho = p.rho[i]
            pressure = tait_pressure(rho, self.rho0, self.b_tait, self.gamma) + self.p_background
            self.state.p_over_rho2[i] = pressure / (rho * rho)
            self.state.sound[i] = tait_sound_speed(rho, self.rho0, self.c0, self.gamma)

    @ti.func
    def _open_boundary_sums(self, i: ti.i32):
        """Shepard sums of the fluid around inflow or outflow particle i, for the buffer update
        (and the non-reflecting outlet's cross-section mean)."""
        p = ti.static(self.state.p)
        if p.kind[i] == OUTFLOW or p.kind[i] == INFLOW:
            zero = ti.math.vec2(0.0, 0.0)
            out = ti.Struct(w=0.0, wv=zero, wrho=0.0)
            self.grid.for_each_neighbour(i, p.x, self.open.shepard_pair, out)
            self.open_w[i] = out.w
            self.open_v[i] = out.wv
            self.open_rho[i] = out.wrho
            self.open.add_to_outlet_mean(i, out.w, out.wv, out.wrho)

    @ti.func
    def _advance_open_boundary(self, i: ti.i32, kind: ti.i32, dt: ti.f32, ramp: ti.f32):
        """Inflow: density extrapolated, then moved with the imposed speed; outflow: the outlet
        condition, then moved (see :mod:`taichi_sph.open_boundaries`)."""
        ti.static(self.uses("inflow_buffer"))
        ti.static(self.uses(self.outflow_term))
        if kind == INFLOW:
            self.open.extrapolate_inflow(i, self.open_w[i], self.open_rho[i])
            self.open.advance_inflow(i, dt, ramp)
        elif kind == OUTFLOW:
            self.open.extrapolate_outflow(i, self.open_w[i], self.open_v[i], self.open_rho[i], ramp)
            self.open.advance_outflow(i, dt)

    @ti.func
    def _set_body_force(self, i: ti.i32, f_body):
        """Force on each body from fluid particle i: -m_i (its acceleration from that body's
        particles), pressure and viscous parts; every particle writes its slot (zero if it touches
        no body), so the sum needs no atomics and runs in a fixed order."""
        self.body_force_i[i] = -self.mass * f_body

    @ti.func
    def _body_force_value(self, i: ti.i32):
        """Particle i's force on the body, for the sum. Only fluid particles count: the slots the
        inflow spawned into after the rate loop (INFLOW) still hold the values of earlier
        occupants, and only fluid particles feel the body (a fluid particle that entered the
        outflow zone in the update is at the outlet, far from any body)."""
        ti.static(self.uses("body_force_reduction"))
        value = ti.Vector.zero(ti.f32, self.force_width)
        if self.state.p.kind[i] == FLUID:
            value = self.body_force_i[i]
        return value

    def reduce_body_force(self, history, slot: int) -> None:
        """history[slot] = (Fx_pressure, Fy_pressure, Fx_viscous, Fy_viscous, Fx_background,
        Fy_background) of each body [N per metre of span] of the last rate loop: the per-particle
        forces summed in a fixed order (:class:`taichi_sph.blocked.BlockedSum`)."""
        self.body_force_sum.sum_into(self.state.count, history, slot)
