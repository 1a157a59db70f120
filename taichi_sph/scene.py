"""Scene description: frozen dataclasses, loaded from TOML and ``--set KEY=VALUE`` overrides.

The scene layer is pure Python/NumPy and never touches Taichi. The keys, their types, defaults,
ranges and the schemes that read them come from one table (:mod:`taichi_sph.keys`), the
scheme-dependent rules (time step, walls, background pressure) from the schemes' declarations
(:mod:`taichi_sph.schemes`). An unknown key or a bad value raises :class:`SceneError` with a
one-line message naming the key. The defaults are the paper's channel-and-cylinder case (Kia et
al. 2012, see ``assets/scenes/paper_cylinder.toml``, which lists every key).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from .keys import BY_NAME, KEYS, section_names
from .schemes import SCHEMES
from .shapes import ShapeError, body_shape


class SceneError(ValueError):
    """A scene or override that cannot be run; the message is one line naming the key."""


def _section_class(section: str) -> type:
    """The frozen dataclass of one section, its fields and defaults from the key table."""
    fields = [(key.field, key.type, dataclasses.field(default=key.default))
              for key in KEYS if key.section == section]
    cls = dataclasses.make_dataclass(SECTION_CLASS_NAMES[section], fields, frozen=True)
    cls.__module__ = __name__   # picklable (the validation's worker processes receive scenes)
    return cls


SECTION_CLASS_NAMES = {"domain": "Domain", "body": "Body", "inflow": "Inflow", "outflow": "Outflow",
                       "fluid": "Fluid", "sph": "SPH", "boundary": "Boundary", "accurate": "Accurate",
                       "start": "Start", "output": "Output"}
SECTION_TYPES = {name: _section_class(name) for name in section_names()}
SECTIONS = set(SECTION_TYPES)
Domain, Body, Inflow, Outflow, Fluid, SPH, Boundary, Accurate, Start, Output = (
    SECTION_TYPES[name] for name in SECTION_CLASS_NAMES)


@functools.lru_cache(maxsize=64)
def _shape_of(body):
    return body_shape(body)


def _moves(body) -> bool:
    """A body with a prescribed motion (spin or heave)."""
    return body.spin != 0.0 or body.heave_amplitude > 0.0


def _peak_surface_speed(body, u_ref: float) -> float:
    """|omega| r_max + 2 pi f A of one body (omega = 2 U alpha / D; r_max its circumradius; the
    geometry is built only for a spinning body)."""
    spin = 0.0
    if body.spin != 0.0:
        spin = abs(2.0 * u_ref * body.spin / body.diameter) * _shape_of(body).circumradius
    return spin + 2.0 * math.pi * body.heave_frequency * body.heave_amplitude


def _body_label(k: int) -> str:
    """The key prefix of the k-th body (1-based): ``body.`` for the first, ``body[k].`` after."""
    return "body." if k == 1 else f"body[{k}]."


class _SceneQuantities:
    """What follows from the keys (never stored, always computed); the base of :class:`Scene`."""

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
    def surface_speed(self) -> float:
        """The fastest prescribed body surface speed [m/s]: max over bodies of |omega| r_max +
        2 pi f A (the spin's speed at the outline's farthest point plus the peak heave velocity);
        0 when no body moves."""
        return max((_peak_surface_speed(b, self.u_ref) for b in self.bodies), default=0.0)

    @property
    def c0(self) -> float:
        """Sound speed c0 = factor (U + the fastest body surface speed).

        Weak compressibility keeps the density error of order Ma^2 only while the sound speed is
        about 10 times the fastest flow (Monaghan 1994, J. Comput. Phys. 110:399). Past a fixed
        body that speed scales with U; past a body spinning at alpha = omega D / (2 U) the fluid
        next to it moves at up to (1 + alpha) U, so c0 = 10 U would let the Mach number there
        grow with the spin (measured at alpha = 1.5, D/dp 8: C_D 1.164 at c0 = 10 U, 1.068 at
        20 U, 1.067 at 25 U, docs/bodies.md). For fixed bodies this is the paper's c0 = factor U."""
        return self.fluid.sound_speed_factor * (self.u_ref + self.surface_speed)

    @property
    def alpha(self) -> float:
        """Artificial-viscosity alpha from nu = alpha h c0 / 8 (Monaghan 2005, 2D)."""
        return 8.0 * self.viscosity / (self.h * self.c0)

    @property
    def peak_inflow_speed(self) -> float:
        """The peak of the prescribed inflow [m/s]: U, or 1.5 U for the parabola."""
        return (1.5 if self.inflow.profile == "parabolic" else 1.0) * self.u_ref

    @property
    def boundary_K(self) -> float:
        """K of the boundary force: the paper's rule, "the square of the largest expected fluid
        speed", taken as the peak of the prescribed inflow (:attr:`peak_inflow_speed`)."""
        if self.boundary.K > 0:
            return self.boundary.K
        return self.peak_inflow_speed ** 2

    @property
    def scheme_spec(self):
        """The scheme's declaration (:class:`taichi_sph.schemes.SchemeSpec`)."""
        return SCHEMES[self.scheme]

    @property
    def wall_model(self):
        """The wall model (:class:`taichi_sph.schemes.WallModel`) the scheme uses in this scene."""
        return self.scheme_spec.wall_model(self)

    @property
    def background_pressure(self) -> float:
        """P_b added to the Tait pressure (Morris et al. 1997; Adami et al. 2013 use one too): the
        key, or the wall model's rule (:meth:`taichi_sph.schemes.WallModel.background_pressure`).

        The Monaghan-Kajtar walls only push, and an open outlet pins the gauge pressure, so
        without P_b the fluid drains out of the outlet and pulls away from the walls and the body
        (measured at dp = 0.05: the wall gap grew from dp/2 to 2h and 13 % of the particles left
        before the inflow had started).
        """
        if self.fluid.background_pressure >= 0:
            return self.fluid.background_pressure
        return self.wall_model.background_pressure(self)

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

    def start_up_warnings(self) -> list[str]:
        """Conditions known to make a run fail, which are not input errors (the wall model's)."""
        return self.wall_model.start_up_warnings(self)

    @property
    def bodies(self) -> tuple:
        """Every body of the scene: ``body`` and the ``more_bodies`` of a [[body]] array."""
        return ((self.body,) + tuple(self.more_bodies)) if self.body.shape != "none" else ()

    @property
    def body_shapes(self) -> tuple:
        """The geometry of every body at t = 0 (:class:`taichi_sph.shapes.Shape`)."""
        return tuple(_shape_of(b) for b in self.bodies)

    @property
    def body_names(self) -> tuple[str, ...]:
        """The bodies' names: their ``name`` keys; left at "body" with several bodies, body1, body2, ..."""
        bodies = self.bodies
        if len(bodies) == 1:
            return (bodies[0].name,)
        return tuple(b.name if b.name != "body" else f"body{k}" for k, b in enumerate(bodies, start=1))

    @property
    def moving_bodies(self) -> bool:
        """True when a body has a prescribed motion (spin or heave)."""
        return any(_moves(b) for b in self.bodies)

    @property
    def spinning_bodies(self) -> bool:
        """True when a body turns (spin set): its surface moves faster than its inner particles."""
        return any(b.spin != 0.0 for b in self.bodies)

    @property
    def body_shape(self):
        """The body's geometry (:class:`taichi_sph.shapes.Shape`), or None without a body; built
        once per distinct ``[body]`` table."""
        return _shape_of(self.body)

    @property
    def dummy_walls(self) -> bool:
        """Walls and body made of dummy particles (Adami et al. 2012), the accurate scheme's
        default; otherwise one line of Monaghan-Kajtar boundary particles (the paper's)."""
        return self.wall_model.name == "dummy"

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
    def acting_start_parts(self) -> tuple[str, ...]:
        """The parts of the start-up whose length acts on the run ("damping", "ramp"): the ramp
        only where an inflow ramps."""
        return ("damping", "ramp") if self.has_inflow else ("damping",)

    @property
    def dt_cfl(self) -> float:
        """Acoustic (CFL) limit of the scheme (:attr:`taichi_sph.schemes.SchemeSpec.cfl_factor`):
        the paper's h / (2 c0); for the accurate scheme 0.5 h / c0, twice the 0.25 h / c0 of Morris,
        Fox & Zhu 1997 (eq. 31) and Adami, Hu & Adams 2012, measured to move C_D, St and the lift
        amplitude by less than their run-to-run scatter (docs/performance.md)."""
        return self.scheme_spec.dt_cfl(self)

    @property
    def cfl_rule(self) -> str:
        """The acoustic limit of :attr:`dt_cfl` as a formula, for messages."""
        return self.scheme_spec.cfl_rule

    @property
    def dt_viscous(self) -> float:
        """Viscous limit 0.125 h^2 / nu of the fluid-fluid term (Monaghan 1992; Morris et al. 1997)."""
        return 0.125 * self.h**2 / self.viscosity

    @property
    def dt_boundary_viscous(self) -> float | None:
        """The wall model's own limit (:meth:`taichi_sph.schemes.WallModel.dt_limit`): for the
        Monaghan-Kajtar walls h^2 / (16 beta (m_b/m) nu) of the Pi_ib term; None for dummy walls
        or when no surface carries a viscous term."""
        return self.wall_model.dt_limit(self)

    @property
    def time_step(self) -> float:
        """dt: the scene's ``dt``, or courant times the CFL limit (:attr:`dt_cfl`) capped by the
        viscous limits."""
        if self.dt > 0:
            return self.dt
        dt = self.sph.courant * self.dt_cfl
        for limit in (self.dt_viscous, self.dt_boundary_viscous):
            if limit is not None and limit < dt * (1.0 - 1e-9):   # a limit equal to it up to round-off
                                                                  # keeps it
                dt = limit
        return dt

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


Scene = dataclasses.make_dataclass(
    "Scene",
    [(key.name, key.type, dataclasses.field(default=key.default)) for key in KEYS if not key.section]
    + [(name, cls, dataclasses.field(default_factory=cls)) for name, cls in SECTION_TYPES.items()]
    # the second, third, ... body of a [[body]] array (keys body[2].*, body[3].*, ...)
    + [("more_bodies", tuple, dataclasses.field(default=()))],
    bases=(_SceneQuantities,), frozen=True)
Scene.__module__ = __name__
Scene.__doc__ = """A scene: the top-level keys and one frozen dataclass per section, all from the key
table (:mod:`taichi_sph.keys`); the derived quantities come from :class:`_SceneQuantities`."""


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
    try:
        BY_NAME[key].check(value)
    except ValueError as exc:
        raise SceneError(str(exc)) from None


BODY_INDEX = re.compile(r"body\[(\d+)\]\.(.+)")   # body[2].center_x: a key of the second body


def dotted_keys(table: dict) -> dict[str, Any]:
    """A scene table (a TOML file's, or :meth:`Scene.to_dict`) as dotted keys, every body's
    included (``body.*``, ``body[2].*``, ...): the form scene keys are named and compared in."""
    return _flatten(table)


def _flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    """Dotted keys of a scene table; a ``[[body]]`` array (or a scene's ``more_bodies``) gives
    ``body.*`` for its first table and ``body[k].*`` for the k-th (k = 2, 3, ...)."""
    flat = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if not prefix and key == "body" and isinstance(value, list):
            if not value or not all(isinstance(item, dict) for item in value):
                raise SceneError("[[body]]: expected one or more tables of body keys")
            flat.update(_flatten({"body": value[0]}))
            for k, item in enumerate(value[1:], start=2):
                flat.update(_body_keys(item, k))
        elif not prefix and key == "more_bodies" and isinstance(value, (list, tuple)):
            for k, item in enumerate(value, start=2):
                flat.update(_body_keys(item, k))
        elif isinstance(value, dict):
            if prefix or key not in SECTIONS:
                raise SceneError(f"unknown section [{dotted}] (sections: {', '.join(sorted(SECTIONS))})")
            flat.update(_flatten(value, dotted + "."))
        else:
            flat[dotted] = value
    return flat


def _body_keys(table: dict, k: int) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise SceneError(f"body[{k}]: expected a table of body keys")
    return {f"body[{k}].{name}": value for name, value in table.items()}


def known_keys() -> list[str]:
    return [key.name for key in KEYS]


def _apply(flat: dict[str, Any], explicit: set[str], overridden: set[str] | None = None) -> Scene:
    """The checked scene of ``flat``; ``explicit``: the keys a file or an override set, ``overridden``
    (default: all of them): those set by an override, a layer above the file's."""
    sections: dict[str, dict[str, Any]] = {}
    top: dict[str, Any] = {}
    extra_bodies: dict[int, dict[str, Any]] = {}
    for name, value in flat.items():
        indexed = BODY_INDEX.fullmatch(name)
        if indexed:   # a key of the second, third, ... body: checked against its body.* row
            k, field_name = int(indexed.group(1)), indexed.group(2)
            key = BY_NAME.get(f"body.{field_name}")
            if key is None or k < 2:
                raise SceneError(_unknown(name) if key is None
                                 else f"{name}: the first body's keys are body.*")
            value = _coerce(name, value, key.type)
            _check_value(key.name, value)
            extra_bodies.setdefault(k, {})[field_name] = value
            continue
        key = BY_NAME.get(name)
        if key is None:
            raise SceneError(_unknown(name))
        value = _coerce(name, value, key.type)
        _check_value(name, value)
        if key.section:
            sections.setdefault(key.section, {})[key.field] = value
        else:
            top[name] = value
    if "re" in explicit and "nu" in explicit and top.get("nu", 0.0) > 0:
        raise SceneError("re and nu: give the Reynolds number or the viscosity, not both")
    if 0.0 < top.get("nu", 0.0) < 1e-12:
        raise SceneError(f"nu: {top['nu']} m^2/s is below 1e-12 (Re far beyond the 1e6 the re key allows)")
    built = {name: SECTION_TYPES[name](**values) for name, values in sections.items()}
    if sorted(extra_bodies) != list(range(2, 2 + len(extra_bodies))):
        missing = sorted(set(range(2, max(extra_bodies) + 1)) - set(extra_bodies))
        raise SceneError(f"body[{missing[0]}]: the bodies must be numbered 2, 3, ... without gaps")
    more = tuple(Body(**extra_bodies[k]) for k in sorted(extra_bodies))
    scene = Scene(**top, **built, more_bodies=more)
    _check_scheme_keys(scene, explicit)
    check_consistency(scene)   # the time step is valid before a start in seconds is turned into steps
    return _start_in_steps(scene, explicit, explicit if overridden is None else overridden)


def _start_in_steps(scene: Scene, explicit: set[str], overridden: set[str]) -> Scene:
    """A start-up given in seconds (start.damping_time, start.ramp_time) as the step counts the run
    uses: round(time / dt), at least one step. Of the steps and the time, the one set in the upper
    layer wins (an override over the scene file, either over a stored scene's values), and a time
    that loses is dropped; both set in one layer are refused."""
    def layer(key: str) -> int:
        return 2 if key in overridden else 1 if key in explicit else 0

    changes = {}
    for part in ("damping", "ramp"):
        steps_key, time_key = f"start.{part}_steps", f"start.{part}_time"
        seconds = getattr(scene.start, f"{part}_time")
        if seconds <= 0:
            continue
        if layer(steps_key) == layer(time_key) > 0:
            raise SceneError(f"{steps_key} and {time_key}: give the steps or the time, not both")
        if layer(steps_key) > layer(time_key):
            changes[f"{part}_time"] = 0.0
            continue
        steps = max(1, int(round(seconds / scene.time_step)))
        limit = BY_NAME[steps_key].bounds[1]
        if steps > limit:
            raise SceneError(f"{time_key}: {seconds:g} s is {steps:.3g} steps of {scene.time_step:.3g} s, "
                             f"more than the {limit:.0e} allowed")
        changes[f"{part}_steps"] = steps
    if all(getattr(scene.start, k) == v for k, v in changes.items()):
        return scene
    return dataclasses.replace(scene, start=dataclasses.replace(scene.start, **changes))


def _check_scheme_keys(scene: Scene, explicit: set[str]) -> None:
    """A key set to a non-default value that the chosen scheme or wall model does not read is an
    error, not a silent no-op (a scene file may list every key at its default, as
    paper_cylinder.toml does). Who reads a key is its row of the key table."""
    for name in sorted(explicit):
        indexed = BODY_INDEX.fullmatch(name)
        if indexed:
            key, body = BY_NAME[f"body.{indexed.group(2)}"], scene.more_bodies[int(indexed.group(1)) - 2]
            value = getattr(body, key.field)
        else:
            key, body = BY_NAME[name], scene.body
            value = getattr(getattr(scene, key.section), key.field) if key.section else getattr(scene, name)
        if value == key.default:
            continue
        if key.schemes is not None and scene.scheme not in key.schemes:
            raise SceneError(f"{name}: only used by scheme={'/'.join(key.schemes)} "
                             f"(this scene runs scheme={scene.scheme})")
        walls = scene.wall_model.name
        if key.walls is not None and walls not in key.walls:
            raise SceneError(f"{name}: only used by {'/'.join(key.walls)} walls "
                             f"(this scene has {walls} walls)")
        if key.shapes is not None and body.shape not in key.shapes:
            raise SceneError(f"{name}: only used by body.shape={'/'.join(key.shapes)} "
                             f"(this body has shape {body.shape})")
    for k, body in enumerate(scene.bodies, start=1):
        if body.shape == "polygon" and not body.file:
            label = _body_label(k)
            raise SceneError(f"{label}file: a polygon body needs the CSV of its vertices ({label}file=PATH)")
        if k > 1 and body.shape == "none":
            raise SceneError(f"body[{k}].shape: only the first body may be none (no body at all)")


def _unknown(key: str) -> str:
    import difflib
    close = difflib.get_close_matches(key, known_keys(), n=1)
    hint = (f" (did you mean {close[0]}?)" if close
            else " (see assets/scenes/paper_cylinder.toml for the keys)")
    return f"unknown key {key!r}{hint}"


def _check_bodies(scene: Scene) -> None:
    """Every body resolved, inside the fluid with a kernel support around it, clear of the walls
    and of the other bodies over the whole of its prescribed motion."""
    d, margin = scene.domain, 2 * scene.h
    regions = []
    names = scene.body_names
    if len(set(names)) != len(names):
        raise SceneError(f"body.name: the bodies' names must differ ({', '.join(names)})")
    for k, b in enumerate(scene.bodies, start=1):
        label = _body_label(k)
        try:
            shape = _shape_of(b)
            rx, ry = shape.half_extent()
        except ShapeError as exc:
            raise SceneError(str(exc) if k == 1 else str(exc).replace("body.", label, 1)) from None
        if b.diameter / scene.dp < 4:
            raise SceneError(f"dp: {scene.dp} does not resolve the body ({label}diameter / dp = "
                             f"{b.diameter / scene.dp:.2f}, need >= 4)")
        if b.spin != 0.0:
            rx = ry = shape.circumradius
        moving = " over its motion" if _moves(b) else ""
        ry_swept = ry + b.heave_amplitude
        if 2 * rx + 2 * margin > d.length or (scene.has_walls and 2 * ry_swept + 2 * margin > d.width):
            culprit = "heave_amplitude" if scene.has_walls and 2 * ry + 2 * margin <= d.width < \
                2 * ry_swept + 2 * margin else "diameter"
            raise SceneError(f"{label}{culprit}: the body ({2 * rx:.4g} x {2 * ry_swept:.4g} m{moving}) does "
                             f"not fit in the {d.length} x {d.width} domain with a kernel support of fluid "
                             "around it")
        if not (rx + margin <= b.center_x <= d.length - rx - margin):
            raise SceneError(f"{label}center_x: {b.center_x} puts the body outside the fluid "
                             f"(allowed {rx + margin:.4g} .. {d.length - rx - margin:.4g})")
        if scene.has_walls and not (ry_swept + margin <= b.center_y <= d.width - ry_swept - margin):
            what = f"{label}heave_amplitude: {b.heave_amplitude}" if moving and b.heave_amplitude > 0 \
                else f"{label}center_y: {b.center_y}"
            raise SceneError(f"{what} puts the body into a wall or outside the channel{moving} "
                             "(centre allowed "
                             f"{ry_swept + margin:.4g} .. {d.width - ry_swept - margin:.4g})")
        regions.append((label, shape.swept_region(b.spin != 0.0, b.heave_amplitude), bool(moving)))
    for i, (label_a, region_a, moving_a) in enumerate(regions):
        for label_b, region_b, moving_b in regions[i + 1:]:
            gap = region_a.distance(region_b)
            if gap < scene.dp:
                what = "overlap" if region_a.intersects(region_b) else f"are {gap:.3g} m apart"
                motion = " over their motion" if (moving_a or moving_b) else ""
                raise SceneError(f"{label_b}center_x: the bodies {label_a[:-1]} and {label_b[:-1]} {what}"
                                 f"{motion}; at least one particle spacing ({scene.dp} m) of fluid must "
                                 "fit between them")


def check_consistency(scene: Scene) -> None:
    """Checks that involve several keys: geometry, resolution and time-step limits."""
    d = scene.domain
    if d.length / scene.dp < 4 or d.width / scene.dp < 4:
        raise SceneError(f"dp: {scene.dp} is too coarse for a {d.length} x {d.width} domain "
                         "(need >= 4 spacings)")
    if d.length / scene.dp * d.width / scene.dp > 5e7:
        raise SceneError(f"dp: {scene.dp} gives more than 5e7 particles; choose a larger spacing")
    if scene.more_bodies and not scene.has_body:
        raise SceneError("body.shape: the first body of a [[body]] array cannot be none")
    _check_bodies(scene)
    nu = scene.viscosity
    if not (math.isfinite(nu) and nu > 0.0):   # U D / Re under- or overflows for extreme inputs
        raise SceneError(f"re: {scene.re:g} with a reference speed of {scene.u_ref:g} m/s and length "
                         f"{scene.l_ref:g} m gives a kinematic viscosity of {nu:g} m^2/s; it must be "
                         "positive and finite")
    layer = scene.accurate.shifting_body_layer
    if scene.accurate.shifting_near_body != "full" and layer > 2.0 * scene.sph.h_factor:
        raise SceneError(f"accurate.shifting_body_layer: {layer} dp reaches beyond the kernel support "
                         f"2 h = {2.0 * scene.sph.h_factor:g} dp, where no body particle is seen")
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
        raise SceneError(f"sph.courant: {scene.sph.courant} exceeds 1 "
                         f"(dt above the CFL limit {scene.cfl_rule})")
    if dt > scene.dt_viscous * 1.0000001:
        raise SceneError(f"dt: {dt:.3g} exceeds the viscous limit 0.125 h^2/nu = {scene.dt_viscous:.3g}")
    wall = scene.dt_boundary_viscous
    if wall is not None and dt > wall * 1.0000001:
        raise SceneError(f"dt: {dt:.3g} exceeds the boundary viscous limit "
                         f"h^2/(16 beta (m_b/m) nu) = {wall:.3g}")


def parse_overrides(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SceneError(f"--set {item!r}: expected KEY=VALUE")
        out[key.strip()] = value
    return out


def load_scene(path: str | Path | None = None, overrides: dict[str, Any] | None = None,
               defaults: dict[str, Any] | None = None) -> Scene:
    """Load a TOML scene (default: the paper's case) and apply dotted-key overrides. ``defaults``:
    keys in the file's layer (the file's own values win over them), below the overrides."""
    flat: dict[str, Any] = dict(defaults or {})
    if path is not None and str(path) != "":
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise SceneError(f"cannot read scene {str(path)!r}: {exc.strerror}") from None
        try:
            flat.update(_flatten(tomllib.loads(text)))
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{path}: not valid TOML ({exc})") from None
        for name, value in list(flat.items()):   # polygon files: from the scene file's folder
            if (name == "body.file" or (BODY_INDEX.fullmatch(name) and name.endswith(".file"))) \
                    and isinstance(value, str) and value and not Path(value).is_absolute():
                flat[name] = str((path.parent / value).resolve())
    explicit = set(flat)
    for key, value in (overrides or {}).items():
        flat[key] = value
        explicit.add(key)
    return _apply(flat, explicit, set(overrides or {}))



COMMAND_DEFAULT_SCHEME = "accurate"
# The start-up of a run with no scene file and the accurate scheme: the paper's 2500 + 15000 steps
# are 3.75 s of damping and a 22.5 s ramp at its time step of 0.5 h/c0 (1.5 ms at dp = 0.02), which
# would leave a 40 s run 4 s of developed flow before its averaging window; these are 1.875 s and
# 11.25 s there, the start-up this default had at 0.25 h/c0 before 2026-12-18.
COMMAND_DEFAULT_START = {"start.damping_steps": 1250, "start.ramp_steps": 7500}


def load_command_scene(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Scene:
    """The scene a command runs: the file, or without one the paper's channel and cylinder
    (Re 20, dp = 0.02) with the accurate scheme, the recommended one; ``--set scheme=paper`` or
    ``assets/scenes/paper_cylinder.toml`` gives the paper's case as published. (``Scene()`` and
    ``load_scene(None)`` stay the paper's case: the validation's paper cases build on them.)"""
    if path is None or str(path) == "":
        overrides = {"scheme": COMMAND_DEFAULT_SCHEME, **(overrides or {})}
        # the default start sits in the file's layer, so that a start in seconds replaces it
        start = COMMAND_DEFAULT_START if str(overrides["scheme"]) == COMMAND_DEFAULT_SCHEME else None
        return load_scene(None, overrides, defaults=start)
    return load_scene(path, overrides)


def scene_from_dict(data: dict[str, Any], overrides: dict[str, Any] | None = None) -> Scene:
    """Rebuild a scene from :meth:`Scene.to_dict` (e.g. a checkpoint's), with optional overrides;
    every value is checked again as if it came from a file."""
    flat = _flatten(data)
    flat.update(overrides or {})
    return _apply(flat, set(overrides or {}))
