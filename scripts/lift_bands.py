"""How a run's lift divides between its shedding peak, the rest of the shedding band and the
particle noise above it, body by body, and whether its mean drag switches between states.

For each body of a run folder (summary.json and forces.csv or forces.csv.gz), over the summary's
averaging window or ``--from T0 [--to T1]``: the rms of the detrended C_L in the peak band
``--peak LO,HI`` (in St = f D / U; default the body's own St +- 15 %), in the rest of the
shedding band (St 0.05-0.5, the band in which a run detects shedding), and above it; the ratio
of the first to the second (how far the shedding peak stands above the band's broadband content,
which is what scatters the St of short windows); and the mean C_D of consecutive blocks of
``--block`` seconds (a wake that switches between two states shows two levels), and the St of
each block, by the run's own shedding detection (:func:`taichi_sph.diagnostics.shedding`, its
limit on the St's relative uncertainty lifted, so that a block says where its peak is), and the
amplitude in each block of the lift's harmonic at the peak band's centre (:func:`peak_amplitude_blocks`): a
self-sustained shedding holds its amplitude, while a stable wake's mode, rung by the start-up or
forced by the particle noise, decays from the start-up's to the noise's level.

``--tone-st ST --noise-from BODY``: the same block St of a steady tone at ST with each body's rms
in the peak band, plus BODY's own lift as the noise. Where those blocks stay at ST while the
body's own wander, the wandering is the wake's, not the noise's scatter of the estimate.
Prints Markdown; ``--json FILE`` writes the numbers.

    python scripts/lift_bands.py assets/validation/bodies/tandem_re100_t60 --from 18 --peak 0.10,0.18 \
        --block 8 --tone-st 0.1205 --noise-from upstream
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from taichi_sph.diagnostics import detrended, shedding
from taichi_sph.scene import scene_from_dict
from taichi_sph_apps.validation_io import body_columns, force_columns

SHEDDING_BAND = (0.05, 0.5)   # St, the band of taichi_sph.diagnostics.shedding


def band_rms(t: np.ndarray, cl: np.ndarray, st_per_hz: float, bands) -> list[float]:
    """The rms of the detrended lift in each St band (lo, hi): the square root of its share of the
    Hann-windowed periodogram's power times the signal's variance (Parseval; the window keeps a
    strong peak's leakage out of the neighbouring bands)."""
    x = detrended(t, cl)
    power = np.abs(np.fft.rfft(x * np.hanning(len(x)))) ** 2
    st = np.fft.rfftfreq(len(x), float(np.median(np.diff(t)))) * st_per_hz
    total = power[1:].sum()
    variance = float(np.mean(x ** 2))
    if total <= 0.0:   # a constant lift
        return [0.0 for _ in bands]
    return [float(np.sqrt(variance * power[(st > 0) & (st >= lo) & (st < hi)].sum() / total))
            for lo, hi in bands]


def blocks(t: np.ndarray, block_s: float) -> list[np.ndarray]:
    """Masks of the consecutive blocks of ``block_s`` seconds (a last one shorter than half a block
    left out)."""
    return [(t >= a) & (t < a + block_s) for a in np.arange(t[0], t[-1] - 0.5 * block_s, block_s)]


def block_st(t: np.ndarray, cl: np.ndarray, st_per_hz: float, block_s: float) -> list[float | None]:
    """St of each block of ``block_s`` seconds by the run's shedding detection (None where it finds
    no shedding), its limit on the relative uncertainty of St lifted."""
    return [shedding(t[b], cl[b], st_per_hz, 1.0, max_relative_uncertainty=np.inf)["st"]
            for b in blocks(t, block_s)]


def peak_amplitude_blocks(t: np.ndarray, cl: np.ndarray, st_per_hz: float, st: float,
                          block_s: float) -> list[float]:
    """The amplitude of the lift's harmonic at ``st`` in each block of ``block_s`` seconds: a
    least-squares fit of a + b t + c cos(2 pi f t) + d sin(2 pi f t), f = st / st_per_hz, to the
    block's lift, and sqrt(c^2 + d^2) (complex demodulation at the shedding frequency; Bloomfield
    2000, Fourier Analysis of Time Series, ch. 7). A steady tone at ``st`` of amplitude A gives A
    in every block of a period or more, a decaying one about its amplitude at the block's middle; a tone away
    from ``st`` by more than 1 / block_s in frequency, or broadband noise, adds little."""
    w = 2.0 * np.pi * st / st_per_hz
    out = []
    for b in blocks(t, block_s):
        tb = t[b] - t[b][0]
        design = np.column_stack([np.ones_like(tb), tb, np.cos(w * tb), np.sin(w * tb)])
        coef = np.linalg.lstsq(design, cl[b], rcond=None)[0]
        out.append(float(np.hypot(coef[2], coef[3])))
    return out


def body_row(name: str, t: np.ndarray, cl: np.ndarray, cd: np.ndarray, st_per_hz: float,
             peak: tuple[float, float], block_s: float) -> dict:
    lo, hi = SHEDDING_BAND
    peak_lo, peak_hi = max(peak[0], lo), min(peak[1], hi)
    rest_bands = [(lo, peak_lo), (peak_hi, hi)]
    at_peak, below, above, noise = band_rms(t, cl, st_per_hz, [(peak_lo, peak_hi), *rest_bands, (hi, np.inf)])
    rest = float(np.hypot(below, above))
    return {"body": name, "peak_band": [peak_lo, peak_hi], "rms_peak": at_peak, "rms_rest_of_band": rest,
            "rms_above_band": noise, "peak_over_rest": at_peak / rest if rest > 0 else None,
            "cd_mean": float(cd.mean()), "cd_block_s": block_s,
            "cd_blocks": [float(cd[b].mean()) for b in blocks(t, block_s)],
            "st_blocks": block_st(t, cl, st_per_hz, block_s),
            "peak_amplitude_blocks": peak_amplitude_blocks(t, cl, st_per_hz, 0.5 * (peak_lo + peak_hi),
                                                           block_s),
            "st_per_hz": st_per_hz}


def analyse(folder: Path, start: float | None, end: float | None, peak: tuple[float, float] | None,
            block_s: float, tone_st: float | None = None, noise_from: str | None = None) -> list[dict]:
    summary = json.loads((folder / "summary.json").read_text())
    scene = scene_from_dict(summary["scene"])
    columns = force_columns(folder)
    if columns is None or "time" not in columns:
        raise ValueError(f"{folder}: no force history (forces.csv or forces.csv.gz)")
    t = columns["time"]
    t0 = summary.get("average_from_s") if start is None else start
    t1 = summary.get("average_to_s") if end is None else end
    window = (t >= t0) & (t <= t1)
    if window.sum() < 16:
        raise ValueError(f"{folder}: fewer than 16 samples in {t0:g}-{t1:g} s")
    bodies = summary.get("bodies") or [{**summary, "name": "body"}]
    tw = t[window]
    lifts = {name: col[window] for name, col in body_columns(columns, "cl").items()}
    drags = {name: col[window] for name, col in body_columns(columns, "cd").items()}
    rows = []
    for body in bodies:
        name = body["name"]
        diameter = body.get("diameter_m") or scene.l_ref
        st_per_hz = diameter / scene.u_ref
        band = peak
        if band is None:
            if not body.get("st"):
                raise ValueError(f"{folder}: {name} has no St; give --peak LO,HI")
            band = (0.85 * body["st"], 1.15 * body["st"])
        rows.append(body_row(name, tw, lifts[name], drags[name], st_per_hz, band, block_s))
    if tone_st is not None:
        if noise_from not in lifts:
            raise ValueError(f"--noise-from {noise_from!r}: no such body (bodies: "
                             f"{', '.join(r['body'] for r in rows)})")
        for r in rows:
            tone = r["rms_peak"] * np.sqrt(2.0) * np.sin(2.0 * np.pi * tone_st / r["st_per_hz"] * tw)
            r["tone"] = {"st": tone_st, "noise_from": noise_from,
                         "st_blocks": block_st(tw, tone + lifts[noise_from], r["st_per_hz"], block_s)}
    return rows


def markdown(folder: Path, rows: list[dict]) -> str:
    def sts(values) -> str:
        return ", ".join("none" if v is None else f"{v:.4f}" for v in values)

    out = [f"Lift bands of {folder} (rms of the detrended C_L; St = f D / U)", "",
           "| body | peak band St | rms in the peak | rms in the rest of St 0.05-0.5 | peak / rest | "
           "rms above St 0.5 | mean C_D | block means of C_D | block St | block amplitude at the peak |",
           "|---" * 10 + "|"]
    for r in rows:
        blocks = ", ".join(f"{v:.4g}" for v in r["cd_blocks"])
        ratio = f"{r['peak_over_rest']:.2f}" if r["peak_over_rest"] is not None else "–"
        band = f"{r['peak_band'][0]:.3g}-{r['peak_band'][1]:.3g}"
        out.append(f"| {r['body']} | {band} | {r['rms_peak']:.4f} | {r['rms_rest_of_band']:.4f} | {ratio} | "
                   f"{r['rms_above_band']:.4f} | {r['cd_mean']:.4f} | {r['cd_block_s']:g} s: {blocks} | "
                   f"{sts(r['st_blocks'])} | {', '.join(f'{v:.3f}' for v in r['peak_amplitude_blocks'])} |")
    for r in rows:
        if "tone" in r:
            tone = r["tone"]
            out.append(f"\n{r['body']}: a steady tone at St {tone['st']:g} of its peak band's rms, plus "
                       f"{tone['noise_from']}'s lift as noise, gives block St {sts(tone['st_blocks'])}")
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--from", dest="start", type=float, default=None, metavar="T0")
    parser.add_argument("--to", dest="end", type=float, default=None, metavar="T1")
    parser.add_argument("--peak", default=None, metavar="LO,HI", help="the shedding peak's band in St")
    parser.add_argument("--block", type=float, default=4.0, help="seconds per block of C_D means (default 4)")
    parser.add_argument("--tone-st", type=float, default=None, metavar="ST",
                        help="also the block St of a steady tone at ST plus --noise-from's lift")
    parser.add_argument("--noise-from", default=None, metavar="BODY", help="the body whose lift is the noise")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    try:
        peak = None
        if args.peak:
            lo, hi = (float(v) for v in args.peak.split(","))
            if not 0 <= lo < hi:
                raise ValueError(f"--peak {args.peak}: expected 0 <= LO < HI")
            peak = (lo, hi)
        if args.block <= 0:
            raise ValueError("--block: must be positive")
        if (args.tone_st is None) != (args.noise_from is None):
            raise ValueError("--tone-st and --noise-from go together")
        rows = analyse(args.folder, args.start, args.end, peak, args.block, args.tone_st, args.noise_from)
    except (OSError, ValueError, KeyError) as exc:
        print(f"lift_bands: error: {exc}", file=sys.stderr)
        return 2
    print(markdown(args.folder, rows))
    if args.json:
        args.json.write_text(json.dumps({"folder": str(args.folder), "bodies": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
