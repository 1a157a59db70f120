"""Scene description: frozen dataclasses, loaded from TOML and ``--set KEY=VALUE`` overrides.

The scene layer is pure Python/NumPy and never touches Taichi. Every key is declared here with
its type, default and allowed range; an unknown key or a bad value raises :class:`SceneError`
with a one-line message naming the key. The defaults are the paper's channel-and-cylinder case
(Kia et al. 2012, see ``assets/scenes/paper_cylinder.toml``, which documents every key).
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


class SceneError(ValueError):
    """A scene or override that cannot be run; the message is one line naming the key."""


@dataclass(frozen=True)
class Domain:
    length: float = 5.0          # channel length L along x [m]; fluid fills 0 <= x <= L
    width: float = 2.5           # channel width W along y [m]; side walls at y = 0 and y = W
    side_walls: str = "no_slip"  # "no_slip" (paper), "free_slip" or "periodic" (no side walls)
    periodic_x: bool = False     # periodic in x (no inflow/outflow), for analytic scenes


@dataclass(frozen=True)
class Body:
    shape: str = "circle"        # "circle", "square" or "none"
    diameter: float = 0.25       # D [m] (the side of a square); the reference length of C_D, C_L and St
    center_x: float = 2.2        # [m] downstream of the inlet
    center_y: float = 1.25       # [m] from the lower wall
    angle: float = 0.0           # rotation of a square [degrees, counter-clockwise]; 45 = a diamond


@dataclass(frozen=True)
class Inflow:
    profile: str = "uniform"     # "uniform", "parabolic" (channel profile with the given mean) or "none"
    velocity: float = 1.0        # mean inflow speed U [m/s]; the reference velocity of C_D and Re
    layers: int = 4              # columns of inflow particles upstream of x = 0


@dataclass(frozen=True)
class Outflow:
    layers: int = 4              # outflow zone thickness in particle spacings beyond x = L


@dataclass(frozen=True)
class Fluid:
    rho0: float = 1000.0         # reference density [kg/m^3]
    gamma: float = 7.0           # Tait exponent
    sound_speed_factor: float = 10.0  # c0 = factor * U
    background_pressure: float = -1.0  # P_b [Pa] added to the Tait pressure; -1 = auto: 2 rho0 K


@dataclass(frozen=True)
class SPH:
    h_factor: float = 1.5        # h = h_factor * dp
    tensile: str = "paper"       # "paper" (0.01|Pi/rhoi^2+Pj/rhoj^2|), "monaghan2000" (0.2 neg / 0.01 pos) or "off"
    tensile_exponent: float = 4.0   # n in (W_ij / W(dp))^n
    viscosity_pairs: str = "approaching"  # "approaching" (paper: only v_ij.r_ij < 0) or "all"
    xsph_eps: float = 0.5        # XSPH epsilon
    xsph_continuity: bool = True   # continuity with the XSPH-corrected velocities (lagged one step)
    shepard_every: int = 40      # Shepard density filter period in steps (0 = off)
    euler_every: int = 40        # Verlet: an Euler step every N steps (SPHysics)
    courant: float = 1.0         # dt = courant * h / (2 c0); the paper takes h/(2c)
    body_force_x: float = 0.0    # uniform body force per unit mass f_i [m/s^2]
    body_force_y: float = 0.0


@dataclass(frozen=True)
class Accurate:
    """The accurate scheme's ingredients (scheme = "accurate"); each one can be switched off."""
    viscosity: str = "morris"    # "morris" (laminar, Morris et al. 1997) or "artificial" (Monaghan 2005, all pairs)
    walls: str = "dummy"         # "dummy" (Adami et al. 2012 dummy particles) or "monaghan_kajtar" (the paper's)
    delta: float = 0.1           # delta-SPH density diffusion coefficient (Molteni & Colagrossi 2009); 0 = off
    shifting: float = 2.0        # particle shifting coefficient A of Lind et al. (2012); 0 = off
    outlet: str = "non_reflecting"   # "non_reflecting" (characteristic, Lastiwka et al. 2009) or "pressure" (P = 0)


@dataclass(frozen=True)
class Boundary:
    beta: float = 3.0            # fluid spacing / boundary-particle spacing
    K: float = 0.0               # Monaghan-Kajtar force scale [m^2/s^2]; 0 = auto: (peak inflow speed)^2
    mass_ratio: float = 1.0      # m_b / m_fluid


@dataclass(frozen=True)
class Start:
    damping_steps: int = 2500    # velocity-damping steps before the inflow starts
    ramp_steps: int = 15000      # steps over which the inflow speed rises from 0 to U
    ramp_shape: str = "cosine"   # "cosine" (1 - cos) / 2 or "linear"
    initial_flow: str = "rest"   # "rest" or "taylor_green" (periodic square box, amplitude inflow.velocity)


@dataclass(frozen=True)
class Output:
    average_window: float = 10.0  # time window [s] at the end of the run for means and St
    force_every: int = 1          # record the body force every N steps
    progress_every_s: float = 10.0  # wall seconds between progress lines (0 = quiet)


@dataclass(frozen=True)
class Scene:
    re: float = 20.0             # Reynolds number U D / nu (give re or nu, not both)
    nu: float = 0.0              # kinematic viscosity [m^2/s]; 0 = from re
    dp: float = 0.02             # initial particle spacing [m]
    t_end: float = 40.0          # simulated end time [s]
    dt: float = 0.0              # time step [s]; 0 = from the CFL condition
    force_dt: bool = False       # accept dt / courant above the stable limits (stability studies only)
    scheme: str = "paper"        # numerical scheme
    name: str = "paper_cylinder"
    domain: Domain = field(default_factory=Domain)
    body: Body = field(default_factory=Body)
    inflow: Inflow = field(default_factory=Inflow)
    outflow: Outflow = field(default_factory=Outflow)
    fluid: Fluid = field(default_factory=Fluid)
    sph: SPH = field(default_factory=SPH)
    boundary: Boundary = field(default_factory=Boundary)
    accurate: Accurate = field(default_factory=Accurate)
    start: Start = field(default_factory=Start)
    output: Output = field(default_factory=Output)

    # ---- derived quantities (never stored, always computed from the keys above) ----
    @property
    def h(self) -> float:
        return self.sph.h_factor * self.dp

    @property
    def row_spacing(self) -> float:
        """Lattice spacing across the channel: dp, or W / round(W / dp) between walls when dp does
        not divide the width (e.g. dp = 0.04 in the 2.5 m channel: 63 rows 0.0397 m apart), so that
        the first and last rows sit half a spacing from the walls. Periodic widths need an exact fit."""
        if self.domain.side_walls == "periodic":
            return self.dp
        return self.domain.width / max(1, round(self.domain.width / self.dp))

    @property
    def particle_mass(self) -> float:
        """Fluid particle mass m = rho0 dp dy (dy = :attr:`row_spacing`; rho0 dp^2 on a square lattice)."""
        return self.fluid.rho0 * (self.dp * self.row_spacing)

    @property
    def u_ref(self) -> float:
        """Reference velocity: the mean inflow speed (or 1 m/s when there is no inflow)."""
        return self.inflow.velocity if self.inflow.velocity > 0 else 1.0

    @property
    def l_ref(self) -> float:
        """Reference length: the body diameter (or the channel width when there is no body)."""
        return self.body.diameter if self.body.shape != "none" else self.domain.width

    @property
    def viscosity(self) -> float:
        return self.nu if self.nu > 0 else self.u_ref * self.l_ref / self.re

    @property
    def reynolds(self) -> float:
        return self.u_ref * self.l_ref / self.viscosity

    @property
    def c0(self) -> float:
        return self.fluid.sound_speed_factor * self.u_ref

    @property
    def alpha(self) -> float:
        """Artificial-viscosity alpha from nu = alpha h c0 / 8 (Monaghan 2005, 2D)."""
        return 8.0 * self.viscosity / (self.h * self.c0)

    @property
    def boundary_K(self) -> float:
        """K of the boundary force: the paper's rule, "the square of the largest expected fluid
        speed", taken as the peak of the prescribed inflow (U, or 1.5 U for the parabola)."""
        if self.boundary.K > 0:
            return self.boundary.K
        peak = 1.5 if self.inflow.profile == "parabolic" else 1.0
        return (peak * self.u_ref) ** 2

    @property
    def background_pressure(self) -> float:
        """P_b added to the Tait pressure (Morris et al. 1997; Adami et al. 2013 use one too).

        The Monaghan-Kajtar walls only push, and an open outlet pins the gauge pressure, so
        without P_b the fluid drains out of the outlet and pulls away from the walls and the body
        (measured at dp = 0.05: the wall gap grew from dp/2 to 2h and 13 % of the particles left
        before the inflow had started). P_b must exceed the wake suction (~ rho0 U^2) and stay
        below what the wall force holds at dp/2 (measured: about 5.5 rho0 K); auto is 2 rho0 K.
        The accurate scheme's dummy walls hold any pressure, so there P_b only has to keep the wake
        pressure positive (tensile instability): auto is rho0 K there, K = (peak inflow speed)^2.
        """
        if self.fluid.background_pressure >= 0:
            return self.fluid.background_pressure
        if self.dummy_walls:
            return self.fluid.rho0 * self.boundary_K
        return 2.0 * self.fluid.rho0 * self.boundary_K

    @property
    def ramp_inlet_pressure(self) -> float:
        """Inlet overpressure [Pa] that accelerating the fluid column takes at the steepest point of
        the start-up ramp: rho0 L a_max, a_max = pi U / (2 T) for the cosine ramp (U / T linear),
        T = ramp_steps dt. 0 without an inflow or ramp."""
        if not self.has_inflow or self.start.ramp_steps <= 0:
            return 0.0
        duration = self.start.ramp_steps * self.time_step
        peak = math.pi / 2.0 if self.start.ramp_shape == "cosine" else 1.0
        return self.fluid.rho0 * self.domain.length * peak * self.u_ref / duration

    @property
    def wall_pressure_margin(self) -> float:
        """Pressure [Pa] the Monaghan-Kajtar walls hold beyond P_b: measured about 5.5 rho0 K in
        total at the dp/2 gap (see background_pressure), so 5.5 rho0 K - P_b."""
        return 5.5 * self.fluid.rho0 * self.boundary_K - self.background_pressure

    def start_up_warnings(self) -> list[str]:
        """Conditions known to make a run fail, which are not input errors."""
        out = []
        if (self.has_inflow and self.has_walls and not self.dummy_walls
                and self.ramp_inlet_pressure > 0.3 * self.wall_pressure_margin):
            out.append(f"start.ramp_steps: the ramp is fast: accelerating the fluid column needs about "
                       f"{self.ramp_inlet_pressure:.0f} Pa at the inlet, more than 30 % of the "
                       f"{self.wall_pressure_margin:.0f} Pa the walls hold beyond P_b; fluid may be pushed "
                       f"through the walls at the inlet corners (measured in the 5 m channel at dp = 0.05: "
                       f"3 s and 6 s ramps leaked, 8 s did not)")
        return out

    @property
    def body_half_extent(self) -> float:
        """Half the body's extent along x (and y): D/2, or D/2 (|cos a| + |sin a|) for a square."""
        a = math.radians(self.body.angle)
        if self.body.shape == "square":
            return 0.5 * self.body.diameter * (abs(math.cos(a)) + abs(math.sin(a)))
        return 0.5 * self.body.diameter

    @property
    def dummy_walls(self) -> bool:
        """Walls and body made of dummy particles (Adami et al. 2012), the accurate scheme's
        default; otherwise one line of Monaghan-Kajtar boundary particles (the paper's)."""
        return self.scheme == "accurate" and self.accurate.walls == "dummy"

    @property
    def wall_layers(self) -> int:
        """Dummy-particle layers behind a wall: enough to fill the kernel support 2h."""
        return int(math.ceil(2.0 * self.sph.h_factor - 1e-9))

    @property
    def has_body(self) -> bool:
        return self.body.shape != "none"

    @property
    def has_walls(self) -> bool:
        return self.domain.side_walls != "periodic"

    @property
    def has_inflow(self) -> bool:
        return self.inflow.profile != "none" and not self.domain.periodic_x

    @property
    def dt_cfl(self) -> float:
        """Acoustic (CFL) limit: the paper's h / (2 c0); for the accurate scheme 0.25 h / c0
        (Morris, Fox & Zhu 1997, eq. 31; Adami, Hu & Adams 2012 use the same factor)."""
        if self.scheme == "accurate":
            return 0.25 * self.h / self.c0
        return self.h / (2.0 * self.c0)

    @property
    def cfl_rule(self) -> str:
        """The acoustic limit of :attr:`dt_cfl` as a formula, for messages."""
        return "0.25 h/c0" if self.scheme == "accurate" else "h/(2c)"

    @property
    def dt_viscous(self) -> float:
        """Viscous limit 0.125 h^2 / nu of the fluid-fluid term (Monaghan 1992; Morris et al. 1997)."""
        return 0.125 * self.h**2 / self.viscosity

    @property
    def dt_boundary_viscous(self) -> float | None:
        """Limit of the Pi_ib term, h^2 / (16 beta (m_b/m) nu), or None when no boundary carries it.

        The boundary particles sit dp/beta apart with mass m_b, so near a no-slip surface the
        viscous term is about beta m_b/m times the fluid's. Measured: at D/dp = 25, Re 20 the run
        blew up at dt = 0.125 h^2/(beta nu) (t = 2.9 s) and ran at half of it; the paper's case
        (D/dp = 12.5, Re 20) sits exactly at this limit and runs.
        """
        if not (self.has_body or (self.has_walls and self.domain.side_walls == "no_slip")):
            return None
        if self.dummy_walls:   # dummy particles sit dp apart with the fluid's mass: no extra limit
            return None
        return self.h**2 / (16.0 * self.boundary.beta * self.boundary.mass_ratio * self.viscosity)

    @property
    def time_step(self) -> float:
        """dt: the scene's ``dt``, or courant times the CFL limit (:attr:`dt_cfl`) capped by the
        viscous limits."""
        if self.dt > 0:
            return self.dt
        dt = self.sph.courant * self.dt_cfl
        for limit in (self.dt_viscous, self.dt_boundary_viscous):
            if limit is not None and limit < dt * (1.0 - 1e-9):   # a limit equal to it up to round-off keeps it
                dt = limit
        return dt

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


SECTION_TYPES = {f.name: f.default_factory for f in dataclasses.fields(Scene)
                 if f.default_factory is not dataclasses.MISSING}
SECTIONS = set(SECTION_TYPES)

CHOICES = {
    "scheme": ("paper", "accurate"),
    "accurate.viscosity": ("morris", "artificial"),
    "accurate.walls": ("dummy", "monaghan_kajtar"),
    "accurate.outlet": ("non_reflecting", "pressure"),
    "domain.side_walls": ("no_slip", "free_slip", "periodic"),
    "body.shape": ("circle", "square", "none"),
    "inflow.profile": ("uniform", "parabolic", "none"),
    "sph.tensile": ("paper", "monaghan2000", "off"),
    "sph.viscosity_pairs": ("approaching", "all"),
    "start.ramp_shape": ("cosine", "linear"),
    "start.initial_flow": ("rest", "taylor_green"),
}

# (lower, upper, lower_inclusive) for every numeric key; None = unbounded
RANGES = {
    "re": (0.0, 1e6, False), "nu": (0.0, 1e3, True), "dp": (0.0, 10.0, False),
    "t_end": (0.0, 1e7, False), "dt": (0.0, 1.0, True),
    "domain.length": (0.0, 1e4, False), "domain.width": (0.0, 1e4, False),
    "body.diameter": (0.0, 1e4, False), "body.center_x": (None, None, True),
    "body.center_y": (None, None, True), "body.angle": (-360.0, 360.0, True),
    "accurate.delta": (0.0, 1.0, True), "accurate.shifting": (0.0, 20.0, True),

    "inflow.velocity": (0.0, 1e4, False), "inflow.layers": (3, 50, True),
    "outflow.layers": (3, 50, True),
    "fluid.rho0": (0.0, 1e6, False), "fluid.gamma": (1.0, 20.0, True),
    "fluid.sound_speed_factor": (1.0, 1000.0, True), "fluid.background_pressure": (-1.0, 1e9, True),
    "sph.h_factor": (1.0, 3.0, True), "sph.tensile_exponent": (1.0, 8.0, True),
    "sph.xsph_eps": (0.0, 1.0, True), "sph.shepard_every": (0, 10**9, True),
    "sph.euler_every": (1, 10**9, True), "sph.courant": (0.0, 10.0, False),
    "sph.body_force_x": (None, None, True), "sph.body_force_y": (None, None, True),
    "boundary.beta": (1.0, 10.0, True), "boundary.K": (0.0, 1e8, True),
    "boundary.mass_ratio": (0.0, 100.0, False),
    "start.damping_steps": (0, 10**9, True), "start.ramp_steps": (0, 10**9, True),
    "output.average_window": (0.0, 1e7, False), "output.force_every": (1, 10**6, True),
    "output.progress_every_s": (0.0, 1e6, True),
}


def _field_types(cls) -> dict[str, type]:
    return {f.name: type(f.default) if f.default is not dataclasses.MISSING else None
            for f in dataclasses.fields(cls)}


def _coerce(key: str, value: Any, expected: type) -> Any:
    """Convert a TOML or command-line value to the declared type of ``key``."""
    if isinstance(value, str) and expected is not str:
        text = value.strip()
        try:
            if expected is bool:
                if text.lower() in ("true", "1", "yes", "on"):
                    return True
                if text.lower() in ("false", "0", "no", "off"):
                    return False
                raise ValueError
            if expected is int:
                number = float(text)
                if not math.isfinite(number) or number != int(number):
                    raise ValueError
                return int(number)
            return expected(text)
        except ValueError:
            raise SceneError(f"{key}: expected {expected.__name__}, got {value!r}") from None
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if expected is int and isinstance(value, float) and math.isfinite(value) and value == int(value):
        return int(value)
    if not isinstance(value, expected) or (expected is not bool and isinstance(value, bool)):
        raise SceneError(f"{key}: expected {expected.__name__}, got {value!r}")
    return value


def _check_value(key: str, value: Any) -> None:
    if key in CHOICES and value not in CHOICES[key]:
        raise SceneError(f"{key}: {value!r} is not one of {', '.join(CHOICES[key])}")
    if isinstance(value, float) and not math.isfinite(value):
        raise SceneError(f"{key}: must be finite, got {value!r}")
    if key in RANGES and not isinstance(value, bool):
        lo, hi, lo_incl = RANGES[key]
        if lo is not None and (value < lo or (value == lo and not lo_incl)):
            op = ">=" if lo_incl else ">"
            raise SceneError(f"{key}: must be {op} {lo} (and <= {hi}), got {value!r}")
        if hi is not None and value > hi:
            raise SceneError(f"{key}: must be <= {hi}, got {value!r}")


def _flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    flat = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            if prefix or key not in SECTIONS:
                raise SceneError(f"unknown section [{dotted}] (sections: {', '.join(sorted(SECTIONS))})")
            flat.update(_flatten(value, dotted + "."))
        else:
            flat[dotted] = value
    return flat


def known_keys() -> list[str]:
    keys = []
    for f in dataclasses.fields(Scene):
        if f.name in SECTIONS:
            keys += [f"{f.name}.{g.name}" for g in dataclasses.fields(f.default_factory)]
        else:
            keys.append(f.name)
    return keys


def _apply(flat: dict[str, Any], explicit: set[str]) -> Scene:
    top_types = _field_types(Scene)
    sections: dict[str, dict[str, Any]] = {}
    top: dict[str, Any] = {}
    for key, value in flat.items():
        section, _, name = key.rpartition(".")
        if section:
            types = _field_types(SECTION_TYPES[section]) if section in SECTIONS else {}
            if name not in types:
                raise SceneError(_unknown(key))
            value = _coerce(key, value, types[name])
            _check_value(key, value)
            sections.setdefault(section, {})[name] = value
        else:
            if key not in top_types or key in SECTIONS:
                raise SceneError(_unknown(key))
            value = _coerce(key, value, top_types[key])
            _check_value(key, value)
            top[key] = value
    if "re" in explicit and "nu" in explicit and top.get("nu", 0.0) > 0:
        raise SceneError("re and nu: give the Reynolds number or the viscosity, not both")
    built = {name: SECTION_TYPES[name](**values) for name, values in sections.items()}
    scene = Scene(**top, **built)
    _check_scheme_keys(scene, explicit)
    check_consistency(scene)
    return scene


PAPER_ONLY_KEYS = ("sph.tensile", "sph.tensile_exponent", "sph.viscosity_pairs", "sph.xsph_eps",
                   "sph.xsph_continuity", "sph.shepard_every", "sph.euler_every")


def _check_scheme_keys(scene: Scene, explicit: set[str]) -> None:
    """A key set to a non-default value that the chosen scheme ignores is an error, not a silent
    no-op (a scene file may list every key at its default, as paper_cylinder.toml does)."""
    default = _flatten(Scene().to_dict())
    current = _flatten(scene.to_dict())
    for key in sorted(explicit):
        if current.get(key) == default.get(key):
            continue
        if scene.scheme != "accurate" and key.startswith("accurate."):
            raise SceneError(f"{key}: only used by scheme=accurate (this scene runs scheme={scene.scheme})")
        if scene.scheme == "accurate" and key in PAPER_ONLY_KEYS:
            raise SceneError(f"{key}: only used by scheme=paper (this scene runs scheme=accurate)")
        if scene.dummy_walls and key in ("boundary.beta", "boundary.mass_ratio"):
            raise SceneError(f"{key}: only used by Monaghan-Kajtar walls (accurate.walls=dummy here)")


def _unknown(key: str) -> str:
    import difflib
    close = difflib.get_close_matches(key, known_keys(), n=1)
    hint = f" (did you mean {close[0]}?)" if close else " (see assets/scenes/paper_cylinder.toml for the keys)"
    return f"unknown key {key!r}{hint}"


def check_consistency(scene: Scene) -> None:
    """Checks that involve several keys: geometry, resolution and time-step limits."""
    d, b = scene.domain, scene.body
    if d.length / scene.dp < 4 or d.width / scene.dp < 4:
        raise SceneError(f"dp: {scene.dp} is too coarse for a {d.length} x {d.width} domain (need >= 4 spacings)")
    if d.length / scene.dp * d.width / scene.dp > 5e7:
        raise SceneError(f"dp: {scene.dp} gives more than 5e7 particles; choose a larger spacing")
    if scene.has_body:
        r = scene.body_half_extent
        if b.diameter / scene.dp < 4:
            raise SceneError(f"dp: {scene.dp} does not resolve the body (body.diameter / dp = "
                             f"{b.diameter / scene.dp:.2f}, need >= 4)")
        margin = 2 * scene.h
        room = min(d.length, d.width if scene.has_walls else d.length)
        if 2 * r + 2 * margin > room:
            raise SceneError(f"body.diameter: {b.diameter} does not fit in the {d.length} x {d.width} domain "
                             f"with a kernel support of fluid around it (at most {room - 2 * margin:.4g})")
        if not (r + margin <= b.center_x <= d.length - r - margin):
            raise SceneError(f"body.center_x: {b.center_x} puts the body outside the fluid "
                             f"(allowed {r + margin:.4g} .. {d.length - r - margin:.4g})")
        if scene.has_walls and not (r + margin <= b.center_y <= d.width - r - margin):
            raise SceneError(f"body.center_y: {b.center_y} puts the body outside the channel "
                             f"(allowed {r + margin:.4g} .. {d.width - r - margin:.4g})")
    if d.periodic_x and scene.inflow.profile != "none":
        raise SceneError("inflow.profile: a periodic_x domain has no inflow; set inflow.profile=none")
    if scene.inflow.profile == "parabolic" and d.side_walls == "periodic":
        raise SceneError("inflow.profile: parabolic needs side walls (domain.side_walls is periodic)")
    if scene.start.initial_flow == "taylor_green":
        if scene.has_walls or not d.periodic_x or scene.has_body:
            raise SceneError("start.initial_flow: taylor_green needs a fully periodic box with no body "
                             "(domain.periodic_x=true, domain.side_walls=periodic, body.shape=none)")
        if abs(d.length - d.width) > 1e-9 * d.length:
            raise SceneError(f"start.initial_flow: taylor_green needs a square box "
                             f"(domain.length {d.length} != domain.width {d.width})")
    dt = scene.time_step
    if scene.t_end < dt:
        raise SceneError(f"t_end: {scene.t_end} is shorter than one time step ({dt:.3g})")
    if scene.force_dt:
        return
    if dt > scene.dt_cfl * 1.0000001 and scene.dt > 0:
        raise SceneError(f"dt: {dt:.3g} exceeds the CFL limit {scene.cfl_rule} = {scene.dt_cfl:.3g}")
    if scene.sph.courant > 1.0:
        raise SceneError(f"sph.courant: {scene.sph.courant} exceeds 1 (dt above the CFL limit {scene.cfl_rule})")
    if dt > scene.dt_viscous * 1.0000001:
        raise SceneError(f"dt: {dt:.3g} exceeds the viscous limit 0.125 h^2/nu = {scene.dt_viscous:.3g}")
    wall = scene.dt_boundary_viscous
    if wall is not None and dt > wall * 1.0000001:
        raise SceneError(f"dt: {dt:.3g} exceeds the boundary viscous limit h^2/(16 beta (m_b/m) nu) = {wall:.3g}")


def parse_overrides(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SceneError(f"--set {item!r}: expected KEY=VALUE")
        out[key.strip()] = value
    return out


def load_scene(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Scene:
    """Load a TOML scene (default: the paper's case) and apply dotted-key overrides."""
    flat: dict[str, Any] = {}
    if path is not None and str(path) != "":
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise SceneError(f"cannot read scene {str(path)!r}: {exc.strerror}") from None
        try:
            flat = _flatten(tomllib.loads(text))
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{path}: not valid TOML ({exc})") from None
    explicit = set(flat)
    for key, value in (overrides or {}).items():
        flat[key] = value
        explicit.add(key)
    return _apply(flat, explicit)



COMMAND_DEFAULT_SCHEME = "accurate"


def load_command_scene(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Scene:
    """The scene a command runs: the file, or without one the paper's channel and cylinder
    (Re 20, dp = 0.02) with the accurate scheme, the recommended one; ``--set scheme=paper`` or
    ``assets/scenes/paper_cylinder.toml`` gives the paper's case as published. (``Scene()`` and
    ``load_scene(None)`` stay the paper's case: the validation's paper cases build on them.)"""
    if path is None or str(path) == "":
        return load_scene(None, {"scheme": COMMAND_DEFAULT_SCHEME, **(overrides or {})})
    return load_scene(path, overrides)


def scene_from_dict(data: dict[str, Any], overrides: dict[str, Any] | None = None) -> Scene:
    """Rebuild a scene from :meth:`Scene.to_dict` (e.g. a checkpoint's), with optional overrides;
    every value is checked again as if it came from a file."""
    flat = _flatten(data)
    flat.update(overrides or {})
    return _apply(flat, set(overrides or {}))
