"""Reference values the validation compares with, each with its source and its confinement.

Nothing here is a result of this project: these are published or externally computed numbers.
"""

# Kia, Shafieefar, Valizadeh & Abd Mabodi (2012), ICOPMAS, Tehran: the paper's tables. Its channel
# is 5 m x 2.5 m (walls 10 D apart, no-slip, uniform inflow); its "experiment" columns are the
# unbounded-cylinder data it quotes (Tritton 1959 for C_D, Roshko 1954 for St).
PAPER_SPH_CD = {20: 2.11, 30: 1.90, 40: 1.67, 60: 1.47, 80: 1.45, 100: 1.60}
PAPER_QUOTED_EXPERIMENT_CD = {20: 2.14, 30: 1.84, 40: 1.63, 60: 1.40, 80: 1.32, 100: 1.27}
PAPER_SPH_ST = {60: 0.172, 80: 0.195, 100: 0.212}
PAPER_QUOTED_EXPERIMENT_ST = {60: 0.130, 80: 0.149, 100: 0.162}

# Mesh-converged OpenFOAM v1912 solution of exactly the paper's channel with FREE-SLIP side walls
# (assets/references/channel_freeslip_openfoam.md: simpleFoam/pimpleFoam, O-grids of 30-102 k cells,
# C_D converged to 0.05 %, St to 0.27 %). The blockage-matched reference for the channel.
CHANNEL_FREESLIP = {
    20: {"cd": 2.364, "cd_pressure": 1.439, "cd_viscous": 0.925, "wake_length": 0.903},
    30: {"cd": 1.972, "cd_pressure": 1.260, "cd_viscous": 0.712, "wake_length": 1.524},
    40: {"cd": 1.750, "cd_pressure": 1.159, "cd_viscous": 0.591, "wake_length": 2.128},
    60: {"cd": 1.565, "cd_pressure": 1.093, "cd_viscous": 0.473, "cl_amplitude": 0.155, "st": 0.1496},
    80: {"cd": 1.495, "cd_pressure": 1.085, "cd_viscous": 0.410, "cl_amplitude": 0.275, "st": 0.1649},
    100: {"cd": 1.457, "cd_pressure": 1.089, "cd_viscous": 0.368, "cl_amplitude": 0.368, "st": 0.1761},
}
CHANNEL_FREESLIP_SOURCE = ("OpenFOAM v1912, mesh-converged, paper's channel with free-slip side walls "
                           "(assets/references/channel_freeslip_openfoam.md)")

# Unbounded cylinder (ranges from the literature collected in PAPER.md: Tritton 1959, Dennis & Chang
# 1970, Fornberg 1980, Park et al. 1998, Williamson 1996).
UNBOUNDED_CD_RANGE = {20: (2.0, 2.1), 40: (1.50, 1.58), 100: (1.31, 1.36)}
UNBOUNDED_WAKE_LENGTH = {20: (0.93, 0.93), 40: (2.2, 2.3)}
UNBOUNDED_CL_AMPLITUDE_RE100 = (0.32, 0.34)
UNBOUNDED_SOURCE = ("unbounded cylinder: Tritton 1959, Dennis & Chang 1970, Park et al. 1998; "
                    "St: Williamson 1988 fit")


def williamson_st(re: float) -> float:
    """Williamson (1988) fit of the parallel-shedding Strouhal number,
    St = -3.3265/Re + 0.1816 + 1.6e-4 Re."""
    return -3.3265 / re + 0.1816 + 1.6e-4 * re

# A rotating circular cylinder at Re 100, unbounded: Stojkovic, Breuer & Durst (2002), Phys.
# Fluids 14:3160, Table II (assets/references/bodies.md), mean C_D, mean C_L and St by spin ratio
# alpha = omega D / (2 U); the lift's sign for a counter-clockwise spin (negative, -y).
ROTATING_RE100 = {0.5: {"cd": 1.277, "cl_mean": -1.220, "st": 0.1657},
                  1.0: {"cd": 1.108, "cl_mean": -2.504, "st": 0.1658},
                  1.5: {"cd": 0.818, "cl_mean": -3.900, "st": 0.1626}}
ROTATING_SOURCE = "Stojkovic, Breuer & Durst (2002), Phys. Fluids 14:3160, Table II (unbounded)"
LOCK_IN_SOURCE = ("lock-in: the wake sheds at the forcing frequency, St = f D / U (Koopmann 1967, "
                  "J. Fluid Mech. 28:501; the band's edges at this A/D not verified)")

# Schafer & Turek (1996), "Benchmark computations of laminar flow around a cylinder", in Flow
# Simulation with High-Performance Computers II, Notes on Numerical Fluid Mechanics 52:547-566,
# test 2D-1 (steady, Re 20, channel 2.2 m x 0.41 m, D = 0.1 m, coefficients with the mean inflow
# speed U = 0.2 m/s): (value, lower bound, upper bound) of the groups' results, their Table 3.
# recirculation_length_m is L_a = x_r - x_e, from the cylinder's rear (x_e = 0.25 m) along y = 0.2 m.
SCHAFER_TUREK_2D1 = {"cd": (5.5795, 5.57, 5.59), "cl": (0.0106, 0.0104, 0.0110),
                     "recirculation_length_m": (0.0845, 0.0842, 0.0852)}
SCHAFER_TUREK_SOURCE = ("Schafer & Turek (1996), Notes Numer. Fluid Mech. 52:547, benchmark 2D-1 "
                        "(Re 20, steady; C_D, C_L with the mean inflow speed)")

# Schafer & Turek (1996), test 2D-2 (periodic shedding, Re 100, the 2D-1 channel, mean inflow speed
# U = 1 m/s): St from the benchmark's Table 4 (0.295-0.305); the drag and lift over a period from the
# FeatFlow reference computations (Q2/P1, level 6), transcribed, not verified against the originals
# (assets/references/schafer_turek_2d2.md). Mean C_D: the midpoints (max + min) / 2 of the two
# FeatFlow data sets, 3.1884 and 3.1958 (the drag oscillates nearly sinusoidally at 2 f, so the
# midpoint is the time mean to about 0.1 %); cl_amplitude: half the peak-to-peak of C_L.
SCHAFER_TUREK_2D2 = {"cd": (3.1884, 3.1958), "st": (0.295, 0.305), "cl_amplitude": (1.0033, 1.0039)}
SCHAFER_TUREK_2D2_SOURCE = ("Schafer & Turek (1996), benchmark 2D-2 (Re 100, periodic): St from their "
                            "Table 4; mean C_D and the C_L amplitude from the FeatFlow reference runs "
                            "(transcribed; assets/references/schafer_turek_2d2.md)")


# ---- the reference a single run is judged against ------------------------------------------------
def _close(a: float, b: float, tol: float = 1e-6) -> bool:
    return abs(a - b) <= tol * max(1.0, abs(b))


def range_error(value, low: float, high: float):
    """Relative error to the nearer end of a reference range [low, high]: 0 inside it, None where
    the value is unknown."""
    if value is None:
        return None
    if value < low:
        return value / low - 1.0
    if value > high:
        return value / high - 1.0
    return 0.0


# A square cylinder in a channel, the set-up of Breuer, Bernsdorf, Zeiser & Durst (2000), Int. J.
# Heat Fluid Flow 21:186 (blockage 1/8, channel 50 D, the square 12.5 D from the inlet, Poiseuille
# inflow, no-slip walls, Re 100 on the peak inflow speed U_max). Their C_D was not found in a text
# we could read, so this is a grid solution computed outside the SPH code: OpenFOAM v1912
# pimpleFoam on two structured mesh families (scripts/openfoam_square_channel.py,
# assets/references/square_channel_openfoam/), each Richardson-extrapolated over three levels
# (observed orders 1.6 and 2.1 for C_D); the two extrapolations (C_D 1.3577 and 1.3668, St 0.1401
# and 0.1393, C_L amplitude 0.1905 and 0.1957 on U_max) and their midpoint, the reference, whose
# half-difference (0.3 % for C_D and St, 1.4 % for the lift) is its uncertainty. On the MEAN
# inflow speed U = 2/3 U_max, as taichi-sph reports: C_D x 9/4, St x 3/2, C_L x 9/4.
SQUARE_CHANNEL_EXTRAPOLATIONS_UMAX = {"cd": (1.3577, 1.3668), "st": (0.1401, 0.1393),
                                      "cl_amplitude": (0.1905, 0.1957)}
_TO_MEAN_U = {"cd": 9 / 4, "st": 3 / 2, "cl_amplitude": 9 / 4}
SQUARE_CHANNEL_RE100 = {k: _TO_MEAN_U[k] * 0.5 * (a + b)
                        for k, (a, b) in SQUARE_CHANNEL_EXTRAPOLATIONS_UMAX.items()}
SQUARE_CHANNEL_SOURCE = ("OpenFOAM v1912 grid solution of Breuer et al. (2000)'s square-cylinder channel "
                         "(blockage 1/8, Re 100 on U_max), computed for this project and Richardson-"
                         "extrapolated on two mesh families (assets/references/square_channel_openfoam/); "
                         "on the mean inflow speed")


def reference_for(scene) -> dict | None:
    """The published or externally computed reference that matches this scene's configuration
    (geometry, confinement, inflow and Re), or None: the paper's channel with free-slip walls
    (OpenFOAM), Schafer-Turek 2D-1 and 2D-2, a circle between free-slip walls at least 40 D apart
    (the unbounded cylinder), the square in Breuer's channel, the spinning cylinder's and the
    tandem pair's channels of the body scenes (OpenFOAM grid solutions).
    Each entry: name, source, and per quantity a (low, high) range."""
    d, b, re = scene.domain, scene.body, round(scene.reynolds, 6)
    if not scene.has_inflow:
        return None
    body_channel = _body_channel_reference(scene)
    if body_channel is not None or len(scene.bodies) > 1:
        return body_channel
    if b.shape == "square":
        side = b.diameter
        if (d.side_walls == "no_slip" and scene.inflow.profile == "parabolic" and _close(b.angle % 90.0, 0.0)
                and _close(d.width / side, 8.0) and _close(d.length / side, 50.0)
                and _close(b.center_x / side, 12.5) and _close(b.center_y, d.width / 2)
                and _close(re, 200.0 / 3.0, tol=1e-4)):
            return {"name": "square cylinder in a channel, blockage 1/8, Re 100 on U_max (66.7 on U)",
                    "source": SQUARE_CHANNEL_SOURCE,
                    "values": {k: (v, v) for k, v in SQUARE_CHANNEL_RE100.items()}}
        return None
    if b.shape != "circle":
        return None
    if (d.side_walls == "free_slip" and scene.inflow.profile == "uniform" and _close(d.length, 5.0)
            and _close(d.width, 2.5) and _close(b.diameter, 0.25) and _close(b.center_x, 2.2)
            and _close(b.center_y, 1.25) and any(_close(re, k) for k in CHANNEL_FREESLIP)):
        ref = CHANNEL_FREESLIP[int(round(re))]
        values = {k: (ref[k], ref[k]) for k in ("cd", "st", "cl_amplitude", "wake_length") if k in ref}
        return {"name": f"paper's channel with free-slip walls (10 D apart), Re {re:g}",
                "source": CHANNEL_FREESLIP_SOURCE, "values": values}
    if (d.side_walls == "no_slip" and scene.inflow.profile == "parabolic" and _close(d.length, 2.2)
            and _close(d.width, 0.41) and _close(b.diameter, 0.1) and _close(b.center_x, 0.2)
            and _close(b.center_y, 0.2)):
        if _close(re, 20.0):
            st = SCHAFER_TUREK_2D1
            return {"name": "Schafer-Turek benchmark 2D-1", "source": SCHAFER_TUREK_SOURCE,
                    "values": {"cd": st["cd"][1:], "cl_mean": st["cl"][1:]}}
        if _close(re, 100.0):
            return {"name": "Schafer-Turek benchmark 2D-2", "source": SCHAFER_TUREK_2D2_SOURCE,
                    "values": dict(SCHAFER_TUREK_2D2)}
    if d.side_walls == "free_slip" and scene.inflow.profile == "uniform" and d.width >= 40.0 * b.diameter:
        values = {}
        key = next((k for k in UNBOUNDED_CD_RANGE if _close(re, k)), None)
        if key is not None:
            values["cd"] = UNBOUNDED_CD_RANGE[key]
        if 50.0 <= re <= 180.0:
            values["st"] = (williamson_st(re), williamson_st(re))
        if _close(re, 100.0):
            values["cl_amplitude"] = UNBOUNDED_CL_AMPLITUDE_RE100
        wake = next((k for k in UNBOUNDED_WAKE_LENGTH if _close(re, k)), None)
        if wake is not None:
            values["wake_length"] = UNBOUNDED_WAKE_LENGTH[wake]
        if values:
            return {"name": f"unbounded cylinder, Re {re:g} "
                            f"(side walls {d.width / b.diameter:g} D apart, free-slip)",
                    "source": UNBOUNDED_SOURCE, "values": values}
    return None


# The run's quantity each reference quantity is compared with, where it is not the same name: a
# reference's C_L amplitude is that of a clean shedding lift, so the run's is taken inside the
# shedding band (taichi_sph.diagnostics.band_amplitude), without the particle noise above it that
# the raw half peak-to-peak carries (on the square at D/dp 10: raw +59 %, band -27 % against the
# grid's 0.434). A run without a band amplitude is compared on its raw one.
COMPARED_AS = {"cl_amplitude": "cl_amplitude_band"}


def compared_quantity(values: dict, key: str) -> str:
    """The name of the run's quantity that a reference's ``key`` is compared with (COMPARED_AS):
    the shedding band's C_L amplitude where ``values`` (a summary or a report row) has one, else
    ``key`` itself (a run from before the band amplitude was recorded)."""
    own = COMPARED_AS.get(key)
    return own if own is not None and values.get(own) is not None else key


def range_errors(values: dict, ranges: dict) -> dict:
    """Each reference quantity's error (:func:`range_error`) of the run's quantity it is compared
    with (:func:`compared_quantity`) in ``values`` (a summary, or a re-averaged window); None where
    the run lacks it or the reference's range starts at 0 (not comparable as a relative error)."""
    return {key: None if low == 0 else range_error(values.get(compared_quantity(values, key)), low, high)
            for key, (low, high) in ranges.items()}


def compare_with_reference(scene, summary: dict) -> dict | None:
    """The matching reference with the run's error against it, per quantity (None: not comparable),
    and under ``compared_as`` the run's quantity each was compared with (:data:`COMPARED_AS`)."""
    ref = reference_for(scene)
    if ref is None:
        return None
    return {**ref, "errors": range_errors(summary, ref["values"]),
            "compared_as": {key: compared_quantity(summary, key) for key in ref["values"]}}

# The body scenes' own channels (free-slip side walls 16 D apart, uniform inflow, Re 100): the
# spinning cylinder (assets/scenes/rotating_cylinder_re100.toml, 5 m x 4 m, D = 0.25 m at
# (1.5, 2.0)) and the tandem pair (tandem_cylinders_re100.toml, 6 m x 4 m, at (1.5, 2.0) and
# (2.25, 2.0)). Their published values are for an unbounded domain (Stojkovic et al.) or were not
# found (the tandem), so these are grid solutions of exactly those channels computed outside
# the SPH code: OpenFOAM v1912 pimpleFoam on O-grids of 64, 96 and 144 cells around each
# circle (scripts/openfoam_cylinders.py, assets/references/cylinders_channel_openfoam/), each
# quantity Richardson-extrapolated over the three levels where their differences shrink
# monotonically, else the finest level's value. Coefficients on U and D.
CYLINDERS_CHANNEL_SOURCE = ("OpenFOAM v1912 grid solution of the scene's own channel (free-slip walls "
                            "16 D apart, uniform inflow), computed for this project over O-grids of 64-144 "
                            "cells around (assets/references/cylinders_channel_openfoam/)")
# the spinning cylinder at alpha = 1: Richardson at orders 2.14 (C_D), 2.57 (C_L) and 2.01 (St),
# 0.5 %, 0.06 % and 1.2 % beyond the finest level; at alpha = 1.5 at orders 1.89, 1.89 and 1.89,
# 0.9 %, 0.1 % and 1.3 % beyond it; at alpha = 0.5 at orders 2.44, 2.99 and 2.04, 0.2 %, 0.04 %
# and 1.2 % beyond it (a spin without a grid solution keeps Stojkovic's unbounded values)
ROTATING_CHANNEL_RE100 = {0.5: {"cd": 1.3859, "cl_mean": -1.2692, "st": 0.1748},
                          1.0: {"cd": 1.2219, "cl_mean": -2.5965, "st": 0.1756},
                          1.5: {"cd": 0.9496, "cl_mean": -4.0349, "st": 0.1746}}
# the tandem pair: the upstream cylinder's C_D (extrapolated at order 2.85; the finest level 0.04 %
# above), the downstream one's (order 1.98), and St from the downstream cylinder's lift, the one
# that sheds (order 1.59, 1.1 % above the finest level; the upstream lift's gives 0.1202)
TANDEM_CHANNEL_RE100 = {"cd": 1.2342, "cd_downstream": -0.0392, "st": 0.1205}
_ROTATING_CHANNEL = (5.0, 4.0, ((1.5, 2.0),))
_TANDEM_CHANNEL = (6.0, 4.0, ((1.5, 2.0), (2.25, 2.0)))


def _in_body_channel(scene, length: float, width: float, centres) -> bool:
    """The scene is the body scenes' channel: free-slip walls, uniform inflow, Re 100, and
    circles of D = 0.25 m at exactly ``centres``, none heaving."""
    d = scene.domain
    return (d.side_walls == "free_slip" and scene.inflow.profile == "uniform" and _close(d.length, length)
            and _close(d.width, width) and _close(round(scene.reynolds, 6), 100.0)
            and len(scene.bodies) == len(centres)
            and all(b.shape == "circle" and _close(b.diameter, 0.25) and _close(b.center_x, x)
                    and _close(b.center_y, y) and b.heave_amplitude == 0.0
                    for b, (x, y) in zip(scene.bodies, centres)))


def _body_channel_reference(scene) -> dict | None:
    """The grid solution of the spinning cylinder's or the tandem pair's channel, or None."""
    if _in_body_channel(scene, *_TANDEM_CHANNEL) and all(b.spin == 0.0 for b in scene.bodies):
        return {"name": "two cylinders 3 D apart in tandem, Re 100, free-slip walls 16 D apart "
                        "(the upstream cylinder's C_D)",
                "source": CYLINDERS_CHANNEL_SOURCE,
                "values": {k: (TANDEM_CHANNEL_RE100[k],) * 2 for k in ("cd", "st")}}
    if _in_body_channel(scene, *_ROTATING_CHANNEL):
        spin = next((a for a in ROTATING_CHANNEL_RE100 if _close(scene.body.spin, a)), None)
        if spin is not None:
            return {"name": f"cylinder spinning at alpha = {spin:g}, Re 100, free-slip walls 16 D apart",
                    "source": CYLINDERS_CHANNEL_SOURCE,
                    "values": {k: (v, v) for k, v in ROTATING_CHANNEL_RE100[spin].items()}}
    return None
