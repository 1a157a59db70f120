"""Force coefficients, their time averages and the Strouhal number, in NumPy.

C_D = F_x / (1/2 rho0 U^2 D), C_L = F_y / (1/2 rho0 U^2 D), with U the mean inflow speed and D the
body diameter (per metre of span in 2D). St = f D / U from the spectral peak of C_L inside the
physical band of shedding, with a signal-to-noise test and its uncertainty (:func:`shedding`).
"""
from __future__ import annotations

import math

import numpy as np


def coefficients(history: dict, rho0: float, u_ref: float, l_ref: float) -> dict[str, np.ndarray]:
    q = 0.5 * rho0 * u_ref**2 * l_ref
    zero = np.zeros_like(history["fx"])
    return {"time": history["time"], "cd": history["fx"] / q, "cl": history["fy"] / q,
            "cd_pressure": history["fx_pressure"] / q, "cd_viscous": history["fx_viscous"] / q,
            "cl_pressure": history["fy_pressure"] / q, "cl_viscous": history["fy_viscous"] / q,
            "cd_background": history.get("fx_background", zero) / q,
            "cl_background": history.get("fy_background", zero) / q}


ST_BAND = (0.05, 0.5)   # St = f D / U of vortex shedding behind bluff bodies, confined or not
# peak power over the median power of the band: measured 97 for the shedding of view_shedding.toml
# (Re 100, D/dp 5) and 3 and 10 for the steady wake of quick_cylinder.toml (Re 20; on llvmpipe
# and on the CPU); the largest of ~30 bins of pure noise reaches about 5-10 over their median
MIN_SNR = 30.0
# a St whose uncertainty exceeds half of it is not one frequency: over t = 30-45 s the D/dp 6.25
# Re 100 wake at the edge of shedding gave "St 0.067 ± 0.047" (its halves peaking at St 0.142 and
# 0.048, four periods in the window); every stored run that sheds stays below a quarter of its St
# (scripts/shedding_survey.py; docs/validation.md, "A St that is not one frequency")
MAX_ST_RELATIVE_UNCERTAINTY = 0.5


def detrended(time: np.ndarray, signal: np.ndarray) -> np.ndarray:
    """The signal less its mean and its linear trend."""
    x = signal - np.mean(signal)
    return x - np.polyval(np.polyfit(time - time[0], x, 1), time - time[0])


def _spectrum(time: np.ndarray, signal: np.ndarray):
    """Hann-windowed power spectrum of the detrended signal: (freqs, power)."""
    n = len(signal)
    dt = float(np.median(np.diff(time)))
    x = detrended(time, signal)
    power = np.abs(np.fft.rfft(x * np.hanning(n))) ** 2
    power[0] = 0.0
    return np.fft.rfftfreq(n, dt), power, x


def _refined(power, k: int) -> float:
    """Bin ``k`` moved to the vertex of a parabola through the log power of bins k-1, k, k+1,
    clamped to half a bin either way (an edge bin that is not a local maximum would move out)."""
    a, b, c = np.log(power[k - 1: k + 2] + 1e-300)
    shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    return k + min(max(shift, -0.5), 0.5)


def _band_bins(freqs, lo: float, hi: float) -> np.ndarray:
    """The bins with lo <= f <= hi that have a neighbour on either side."""
    inside = np.flatnonzero((freqs >= lo) & (freqs <= hi))
    return inside[(inside >= 1) & (inside < len(freqs) - 1)]


def _band_peak(freqs, power, lo: float, hi: float, min_bins: int = 3):
    """(sub-bin peak frequency, peak index, snr) of the largest peak with lo <= f <= hi, or None
    where fewer than ``min_bins`` bins lie there.

    The peak bin is refined by a parabola through the log power of the three bins around it; the
    signal-to-noise ratio is the peak's power over the median power of the band (the noise floor
    there: a narrow peak does not move a median)."""
    inside = _band_bins(freqs, lo, hi)
    if len(inside) < max(min_bins, 1):
        return None
    k = int(inside[np.argmax(power[inside])])
    floor = float(np.median(power[inside]))
    snr = float(power[k] / floor) if floor > 0 else math.inf
    return _refined(power, k) * (freqs[1] - freqs[0]), k, snr


def shedding(time: np.ndarray, cl: np.ndarray, l_ref: float, u_ref: float, min_periods: float = 3.0,
             min_amplitude: float = 0.02, min_snr: float = MIN_SNR, band=ST_BAND,
             max_relative_uncertainty: float = MAX_ST_RELATIVE_UNCERTAINTY) -> dict:
    """Vortex shedding in the lift: St = f D / U with its uncertainty, or st None (steady wake).

    The peak is searched only inside the physical band ``band`` of St (0.05-0.5: shedding behind
    bluff bodies from Re ~ 50 up, confined or not), so particle noise at higher frequencies, which
    can hold more power than the shedding, does not hide it. The wake counts as shedding when the
    peak stands ``min_snr`` times above the band's median power, its amplitude (from the power
    within two bins of the peak) is at least ``min_amplitude``, the window holds at least
    ``min_periods`` periods, and the peak is one frequency across the window. The uncertainty of
    St is the larger of half a frequency bin (1/(2T)) and half the difference between the peaks
    of the window's two halves, each searched within an octave of the whole window's peak (f/2 to
    2 f: the lift's third harmonic, which can outweigh a half's growing shedding near the band's
    top, is not another frequency); it must be at most ``max_relative_uncertainty`` of the St.
    Returns {"st", "frequency_hz", "amplitude", "snr", "st_uncertainty", "no_shedding"}, the last
    None where the wake sheds, else why it does not count as shedding.
    """
    out = {"st": None, "frequency_hz": None, "amplitude": 0.0, "snr": None, "st_uncertainty": None,
           "no_shedding": "fewer than 16 lift samples in the window"}
    n = len(cl)
    if n < 16:
        return out
    freqs, power, x = _spectrum(time, cl)
    to_f = u_ref / l_ref
    lo, hi = band[0] * to_f, band[1] * to_f
    peak = _band_peak(freqs, power, lo, hi)
    if peak is None:
        out["no_shedding"] = f"the window resolves fewer than 3 frequencies in St {band[0]:g}-{band[1]:g}"
        return out
    f_peak, k, snr = peak
    # amplitude of a sinusoid with the peak band's share of the variance
    total = power[1:].sum()
    near = power[max(k - 2, 1): k + 3].sum()
    amplitude = math.sqrt(2.0 * (near / total if total > 0 else 0.0) * np.var(x))
    out.update(amplitude=amplitude, snr=snr)
    duration = time[-1] - time[0]
    if snr < min_snr:
        out["no_shedding"] = f"no shedding peak: the largest stands {snr:.0f} times the band's noise floor"
        return out
    if amplitude < min_amplitude:
        out["no_shedding"] = f"no shedding peak: its amplitude {amplitude:.3f} is below {min_amplitude:g}"
        return out
    if f_peak * duration < min_periods:
        out["no_shedding"] = (f"the window holds {f_peak * duration:.1f} periods of its peak, "
                              f"fewer than {min_periods:g}")
        return out
    spread, halves = 0.0, None
    half = n // 2
    if half >= 16:
        octave = (max(lo, 0.5 * f_peak), min(hi, 2.0 * f_peak))
        halves = [_band_peak(*_spectrum(time[s], cl[s])[:2], *octave, min_bins=1)
                  for s in (slice(0, half), slice(half, n))]
        if all(h is not None for h in halves):
            spread = 0.5 * abs(halves[0][0] - halves[1][0])
    st = f_peak / to_f
    uncertainty = max(half_bin_strouhal(duration, l_ref, u_ref), spread / to_f)
    if uncertainty > max_relative_uncertainty * st:
        out["no_shedding"] = ("no one shedding frequency: the window's halves peak at St "
                              f"{halves[0][0] / to_f:.3f} and {halves[1][0] / to_f:.3f}"
                              if spread / to_f >= uncertainty else
                              f"the window resolves St {st:.3f} only to ± {uncertainty:.3f}")
        return out
    out.update(st=st, frequency_hz=f_peak, st_uncertainty=uncertainty, no_shedding=None)
    return out


def half_bin_strouhal(duration: float, l_ref: float, u_ref: float) -> float:
    """Half the frequency bin of a window of ``duration`` seconds, 1 / (2 T), as a Strouhal number
    (f D / U): the least St uncertainty that a spectrum of that window can give."""
    return (0.5 / duration) / (u_ref / l_ref)


SHEDDING_KEYS = ("st", "st_uncertainty", "shedding_snr", "shedding_frequency_hz", "st_source", "no_shedding")


def wake_shedding(bodies: list[dict]) -> dict:
    """Several bodies' summaries: the scene's St is that of the body whose lift oscillates most in
    the shedding band (``cl_amplitude_band``), among those with a shedding peak. The bodies of one
    wake shed at one frequency, and a body that does not shed itself can show another's harmonic
    instead: the tandem pair's upstream cylinder, sheltered 3 D ahead of the one that sheds, has
    its largest band peak at 3 times the downstream cylinder's shedding (D/dp 10, 2026-12-22).
    Returns the :data:`SHEDDING_KEYS` of that body, ``st_source`` naming it; {} for one body;
    for several of which none sheds, each body's reason in ``no_shedding``."""
    shedding_bodies = [b for b in bodies if b.get("st") is not None]
    if len(bodies) < 2:
        return {}
    if not shedding_bodies:
        return {"no_shedding": "; ".join(f"{b['name']}: {b.get('no_shedding') or 'no shedding peak'}"
                                         for b in bodies)}
    strongest = max(shedding_bodies, key=lambda b: b.get("cl_amplitude_band") or 0.0)
    return {**{k: strongest.get(k) for k in SHEDDING_KEYS},
            "st_source": f"{strongest['name']}'s {strongest.get('st_source') or 'lift'}"}


def band_amplitude(time: np.ndarray, signal: np.ndarray, l_ref: float, u_ref: float, band=ST_BAND) -> float:
    """sqrt(2) times the rms of the signal's content with St = f D / U inside ``band`` (the
    amplitude of a sinusoid of that variance): the lift of vortex shedding without the noise
    above the band (a steady wake's lift noise sits at St 1.25-2.5 and does not move with c0:
    docs/validation.md) nor a slow drift below."""
    n = len(signal)
    if n < 16:
        return 0.0
    dt = float(np.median(np.diff(time)))
    spectrum = np.fft.rfft(detrended(time, signal))
    st = np.fft.rfftfreq(n, dt) * l_ref / u_ref
    spectrum[(st < band[0]) | (st > band[1])] = 0.0
    return float(math.sqrt(2.0) * np.std(np.fft.irfft(spectrum, n)))


def strouhal(time: np.ndarray, cl: np.ndarray, l_ref: float, u_ref: float, min_periods: float = 3.0,
             min_amplitude: float = 0.02):
    """(St, frequency, amplitude) of :func:`shedding` (St and frequency None for a steady wake)."""
    s = shedding(time, cl, l_ref, u_ref, min_periods=min_periods, min_amplitude=min_amplitude)
    return s["st"], s["frequency_hz"], s["amplitude"]


def vortex_lift(cl: np.ndarray, heave_acceleration: np.ndarray, diameter: float, u_ref: float) -> np.ndarray:
    """The lift of the wake's vorticity on a circular cylinder heaving across the flow: the total
    lift minus the potential-flow added-mass force F_pot = -rho (pi D^2 / 4) y'' (Lighthill 1986,
    J. Fluid Mech. 173:667; Govardhan & Williamson 2000, J. Fluid Mech. 420:85, eq. 2.5):

        C_vortex = C_L - C_pot,    C_pot = -(pi D / (2 U^2)) y''.

    Near lock-in the two parts can be of equal size and opposite phase, so the total lift may show
    no peak at the frequency at which the wake sheds."""
    return cl + (math.pi * diameter / (2.0 * u_ref**2)) * np.asarray(heave_acceleration)


SUMMARY_KEYS = ("cd", "cd_uncertainty", "cd_drift", "cd_pressure", "cd_viscous", "cd_background",
                "cl_background", "cl_background_rms", "cl_mean", "cl_pressure", "cl_viscous", "cl_rms",
                "cl_amplitude",
                "cl_amplitude_band",
                "st", "st_uncertainty", "shedding_snr", "shedding_frequency_hz", "st_source",
                "no_shedding", "average_from_s", "average_to_s")


def smoothed_amplitude(time: np.ndarray, cl: np.ndarray, l_ref: float, u_ref: float) -> float:
    """Half the peak-to-peak of C_L smoothed over a quarter of D/U (removes the particle noise,
    keeps any shedding, whose period is about 6 D/U)."""
    if len(cl) == 0:
        return 0.0
    dt = float(np.median(np.diff(time))) if len(time) > 1 else 1.0
    width = max(1, int(round(0.25 * l_ref / u_ref / dt)))
    smooth = np.convolve(cl, np.ones(width) / width, mode="valid") if len(cl) >= width else cl
    return float(0.5 * (smooth.max() - smooth.min()))


def block_statistics(time: np.ndarray, cd: np.ndarray, cl: np.ndarray, block_s: float, l_ref: float,
                     u_ref: float) -> dict:
    """Batch means: the record cut into consecutive blocks of ``block_s`` seconds, and in each the
    mean C_D, the C_L amplitude (:func:`smoothed_amplitude`, an extreme, and
    :func:`band_amplitude`, from the variance, so steadier) and St (:func:`shedding`).

    For each quantity: ``values`` (one per block), ``mean``, ``scatter`` (the standard deviation
    across blocks: how far one ``block_s`` average strays) and ``standard_error`` (scatter /
    sqrt(blocks): the uncertainty of the mean of the whole record, for blocks longer than the
    signal's correlation time; Flyvbjerg & Petersen 1989, J. Chem. Phys. 91:461). Blocks
    without shedding give St None and are left out of its statistics."""
    time = np.asarray(time, dtype=float)
    # the record covers its samples' intervals: N samples at dt span N dt
    span = time[-1] - time[0] + float(np.median(np.diff(time))) if len(time) > 1 else 0.0
    n_blocks = int(span / block_s + 1e-9)
    values = {"cd": [], "cl_amplitude": [], "cl_amplitude_band": [], "st": []}
    for b in range(n_blocks):
        sel = (time >= time[0] + b * block_s) & (time < time[0] + (b + 1) * block_s)
        values["cd"].append(float(np.mean(cd[sel])))
        values["cl_amplitude"].append(smoothed_amplitude(time[sel], cl[sel], l_ref, u_ref))
        values["cl_amplitude_band"].append(band_amplitude(time[sel], cl[sel], l_ref, u_ref))
        values["st"].append(shedding(time[sel], cl[sel], l_ref, u_ref)["st"])
    out = {"blocks": n_blocks, "block_s": block_s}
    for key, vals in values.items():
        v = np.array([x for x in vals if x is not None], dtype=float)
        scatter = float(np.std(v, ddof=1)) if len(v) > 1 else None
        out[key] = {"values": vals, "mean": float(np.mean(v)) if len(v) else None, "scatter": scatter,
                    "standard_error": scatter / math.sqrt(len(v)) if scatter is not None else None}
    return out


# the window's two halves' mean C_D differing by more than this share of the mean: the mean is
# still moving (a shedding wake's drag oscillates at twice St, so over halves of several periods
# its means differ by a few tenths of a per cent; docs/validation.md)
MAX_CD_DRIFT = 0.01


def drag_drift(cd: np.ndarray) -> tuple[float | None, float | None]:
    """(uncertainty, drift) of the mean C_D over a window, from the means of its two halves:
    the uncertainty is half their difference (the St's is defined the same way, :func:`shedding`),
    the drift is the second half's mean less the first's, over the whole mean. A drift beyond
    :data:`MAX_CD_DRIFT` says the flow was not yet statistically stationary: a later or longer
    window would give another mean. The samples are evenly spaced in time (one per step or per
    ``output.force_every`` steps). (None, None) for fewer than 32 samples."""
    n = len(cd)
    if n < 32:
        return None, None
    first, second = float(np.mean(cd[: n // 2])), float(np.mean(cd[n // 2:]))
    mean = float(np.mean(cd))
    drift = (second - first) / abs(mean) if mean != 0 else None
    return 0.5 * abs(second - first), drift


def _background_share(coeffs: dict, sel) -> dict:
    """Mean C_D, mean C_L and rms C_L of the background pressure's share of the body force over
    ``sel`` (None where the history does not carry it)."""
    if "cd_background" not in coeffs:
        return {"cd_background": None, "cl_background": None, "cl_background_rms": None}
    cl_b = coeffs["cl_background"][sel]
    return {"cd_background": float(np.mean(coeffs["cd_background"][sel])),
            "cl_background": float(np.mean(cl_b)),
            "cl_background_rms": float(np.sqrt(np.mean((cl_b - np.mean(cl_b)) ** 2)))}


def summarise_forces(coeffs: dict, window: float, l_ref: float, u_ref: float, cl_vortex=None) -> dict:
    """Means over the last ``window`` seconds: C_D and its split, C_L mean/rms/amplitude, St.

    St comes from the total lift, or from ``cl_vortex`` (:func:`vortex_lift`, a heaving circle)
    when given; ``st_source`` says which."""
    t = coeffs["time"]
    if len(t) == 0:
        return {k: None for k in SUMMARY_KEYS}
    sel = t >= t[-1] - window
    cl = coeffs["cl"][sel]
    shed = shedding(t[sel], cl if cl_vortex is None else np.asarray(cl_vortex)[sel], l_ref, u_ref)
    cd_uncertainty, cd_drift = drag_drift(coeffs["cd"][sel])
    return {
        "cd": float(np.mean(coeffs["cd"][sel])),
        "cd_uncertainty": cd_uncertainty,
        "cd_drift": cd_drift,
        "cd_pressure": float(np.mean(coeffs["cd_pressure"][sel])),
        "cd_viscous": float(np.mean(coeffs["cd_viscous"][sel])),
        # the background pressure's share of the pressure part: zero in the continuum (a constant
        # pressure on a closed body), so its mean and the rms of its lift measure a discretisation error
        **_background_share(coeffs, sel),
        "cl_mean": float(np.mean(cl)),
        # the mean lift's split, as the drag's: the pressure on the body and its wall shear (a
        # spinning cylinder's Magnus lift has both)
        **{key: float(np.mean(coeffs[key][sel])) if key in coeffs else None
           for key in ("cl_pressure", "cl_viscous")},
        "cl_rms": float(np.sqrt(np.mean((cl - np.mean(cl)) ** 2))),
        "cl_amplitude": smoothed_amplitude(t[sel], cl, l_ref, u_ref),
        "cl_amplitude_band": band_amplitude(t[sel], cl, l_ref, u_ref),
        "st": shed["st"],
        "st_uncertainty": shed["st_uncertainty"],
        "shedding_snr": shed["snr"],
        "shedding_frequency_hz": shed["frequency_hz"],
        "no_shedding": shed["no_shedding"],
        "st_source": ("lift" if cl_vortex is None
                      else "vortex lift (lift minus the potential added-mass force)"),
        "average_from_s": float(t[sel][0]),
        "average_to_s": float(t[sel][-1]),
    }
