"""Shedding detection on synthetic lift signals: found under particle noise that holds more power
than the shedding (at 10 times its frequency), with St within its stated uncertainty; pure noise
and a steady wake with small noise give no St."""
import numpy as np
import pytest

from taichi_sph.diagnostics import shedding, summarise_forces

D, U = 0.25, 1.0


def _signal(st, amplitude, noise, seconds=12.0, dt=0.0015, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, dt)
    f = st * U / D
    cl = amplitude * np.sin(2 * np.pi * f * t + 0.3)
    # particle noise: a band of high-frequency content (about 10 times the shedding frequency),
    # plus white noise at a tenth of its rms across the whole spectrum, the shedding band included
    high = np.fft.irfft(np.fft.rfft(rng.normal(size=len(t))) * (np.fft.rfftfreq(len(t), dt) > 5 * f), len(t))
    return t, cl + noise * high / np.std(high) + 0.1 * noise * rng.normal(size=len(t))


def test_shedding_under_stronger_high_frequency_noise_is_found():
    t, cl = _signal(0.2, 0.28, noise=0.9)       # noise rms 0.9 against a shedding rms of 0.2
    s = shedding(t, cl, D, U)
    assert s["st"] is not None and s["snr"] > 10
    assert abs(s["st"] - 0.2) <= s["st_uncertainty"] and s["st_uncertainty"] < 0.02


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_noise_alone_and_a_steady_wake_give_no_st(seed):
    t, cl = _signal(0.2, 0.0, noise=0.5, seed=seed)
    assert shedding(t, cl, D, U)["st"] is None
    t, cl = _signal(0.2, 0.005, noise=0.01)     # below the amplitude a wake needs to count as shedding
    assert shedding(t, cl, D, U)["st"] is None


def test_a_frequency_outside_the_physical_band_is_not_shedding():
    t, cl = _signal(0.9, 0.3, noise=0.0)        # St 0.9: no bluff-body shedding is that fast
    assert shedding(t, cl, D, U)["st"] is None


def test_a_peak_whose_halves_disagree_is_not_one_shedding_frequency():
    # a wake at the edge of shedding (as the D/dp 6.25 Re 100 rung over 30-45 s): an oscillation at
    # St 0.14 over the window's first half and a stronger one at St 0.055 over its second; the
    # whole window peaks near the slow one (four periods of it), the halves an octave apart
    t = np.arange(0.0, 15.0, 0.003)
    f_fast, f_slow = 0.14 * U / D, 0.055 * U / D
    cl = np.where(t < 7.5, 0.2 * np.sin(2 * np.pi * f_fast * t), 0.3 * np.sin(2 * np.pi * f_slow * t))
    s = shedding(t, cl, D, U)
    assert s["st"] is None and s["st_uncertainty"] is None
    assert s["no_shedding"].startswith("no one shedding frequency")
    # the same test lets a steady shedding through, with the reason cleared
    steady = shedding(t, 0.2 * np.sin(2 * np.pi * f_fast * t), D, U)
    assert steady["st"] == pytest.approx(0.14, abs=steady["st_uncertainty"]) and steady["no_shedding"] is None
    # and with the rule relaxed the disagreeing window gives its St with the large uncertainty
    loose = shedding(t, cl, D, U, max_relative_uncertainty=10.0)
    assert loose["st"] is not None and loose["st_uncertainty"] > 0.5 * loose["st"]


def test_a_third_harmonic_at_the_band_s_top_is_not_another_frequency():
    # a shedding still growing: over the window's first half the lift's third harmonic (St 0.525,
    # just above the band) outweighs the weak fundamental at St 0.175 and leaks into the band's
    # top bin; the halves are compared within an octave of the window's peak, so the St stands
    t = np.arange(0.0, 12.0, 0.003)
    f0 = 0.175 * U / D
    weak, strong = 0.05 * np.sin(2 * np.pi * f0 * t), 0.3 * np.sin(2 * np.pi * f0 * t)
    harmonic = 0.4 * np.sin(2 * np.pi * 3 * f0 * t)
    cl = np.where(t < 6.0, weak + harmonic, strong + 0.1 * harmonic)
    s = shedding(t, cl, D, U)
    assert s["no_shedding"] is None
    assert s["st"] == pytest.approx(0.175, abs=s["st_uncertainty"]) and s["st_uncertainty"] < 0.02


@pytest.mark.parametrize("seed", [1, 2])
def test_a_wake_without_shedding_says_why(seed):
    t, cl = _signal(0.2, 0.0, noise=0.5, seed=seed)
    assert shedding(t, cl, D, U)["no_shedding"].startswith("no shedding peak: the largest stands")
    t, cl = _signal(0.2, 0.005, noise=0.0)
    assert "amplitude 0.005 is below 0.02" in shedding(t, cl, D, U)["no_shedding"]
    t, cl = _signal(0.06, 0.3, noise=0.0, seconds=10.0)    # St 0.06 over 10 s: under 3 periods
    assert "2.5 periods of its peak, fewer than 3" in shedding(t, cl, D, U)["no_shedding"]
    assert "fewer than 16" in shedding(t[:10], cl[:10], D, U)["no_shedding"]


def test_the_summary_says_why_its_wake_does_not_shed_and_the_report_prints_it():
    from taichi_sph.diagnostics import SUMMARY_KEYS
    t, cl = _signal(0.2, 0.0, noise=0.5)
    coeffs = {"time": t, "cd": np.full_like(t, 2.4), "cl": cl, "cd_pressure": np.full_like(t, 1.4),
              "cd_viscous": np.full_like(t, 1.0)}
    out = summarise_forces(coeffs, 10.0, D, U)
    assert set(out) == set(SUMMARY_KEYS)
    assert out["cl_pressure"] is None and out["cl_viscous"] is None   # a history without the lift's split
    assert out["st"] is None and out["no_shedding"].startswith("no shedding peak")


def test_the_summary_reports_st_with_uncertainty_and_snr():
    t, cl = _signal(0.18, 0.4, noise=0.3)
    coeffs = {"time": t, "cd": np.full_like(t, 1.4), "cl": cl, "cd_pressure": np.full_like(t, 1.0),
              "cd_viscous": np.full_like(t, 0.4)}
    out = summarise_forces(coeffs, 10.0, D, U)
    assert out["st"] == pytest.approx(0.18, abs=out["st_uncertainty"]) and out["shedding_snr"] > 10


def test_a_locked_wake_hidden_by_the_added_mass_force_is_found_in_the_vortex_lift():
    """A heaving circle near the lift's phase switch: the vortex force (locked to the forcing)
    and the potential added-mass force cancel in the total lift, which shows no shedding peak;
    the vortex lift (total minus the potential part) gives St = f D / U."""
    from taichi_sph.diagnostics import vortex_lift
    amplitude, f = 0.0625, 0.594
    t, noise = _signal(0.2, 0.0, noise=0.1)
    w = 2 * np.pi * f
    accel = -amplitude * w * w * np.sin(w * t)
    c_pot = -(np.pi * D / (2 * U**2)) * accel
    vortex = -c_pot + 0.01 * np.cos(w * t)             # locked, nearly opposite to the potential part
    total = c_pot + vortex + noise
    assert shedding(t, total, D, U)["st"] is None
    s = shedding(t, vortex_lift(total, accel, D, U), D, U)
    assert s["st"] is not None
    assert abs(s["st"] - f * D / U) <= s["st_uncertainty"]
    coeffs = {"time": t, "cd": np.full_like(t, 1.4), "cl": total, "cd_pressure": np.full_like(t, 1.0),
              "cd_viscous": np.full_like(t, 0.4)}
    summary = summarise_forces(coeffs, 10.0, D, U, cl_vortex=vortex_lift(total, accel, D, U))
    assert summary["st"] == pytest.approx(f * D / U, abs=summary["st_uncertainty"])
    assert summary["st_source"].startswith("vortex lift")


def test_the_band_amplitude_keeps_the_shedding_and_drops_the_noise_above_the_band():
    """cl_amplitude_band: the amplitude of a shedding sinusoid under strong noise at ten times
    its frequency, to a few per cent; noise alone above the band gives almost nothing."""
    from taichi_sph.diagnostics import band_amplitude
    t, cl = _signal(0.2, 0.3, noise=0.3)
    assert band_amplitude(t, cl, D, U) == pytest.approx(0.3, rel=0.05)
    t, noise = _signal(0.2, 0.0, noise=0.3)
    assert band_amplitude(t, noise, D, U) < 0.1 * 0.3 * np.sqrt(2)
    coeffs = {"time": t, "cd": np.full_like(t, 1.4), "cl": cl, "cd_pressure": np.full_like(t, 1.0),
              "cd_viscous": np.full_like(t, 0.4)}
    summary = summarise_forces(coeffs, 10.0, D, U)
    assert summary["cl_amplitude_band"] < summary["cl_amplitude"]


def test_block_statistics_give_each_block_and_the_scatter_of_the_means():
    """Batch means of a shedding lift and a drag with a known noise: four 12 s blocks, each with
    the sinusoid's St and amplitude; C_D's block scatter is the noise's std over sqrt(samples per
    block) (white noise), and its standard error that over sqrt(4)."""
    from taichi_sph.diagnostics import block_statistics
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 48.0, 0.01)
    f = 0.7                      # St 0.175 at D = 0.25 m, U = 1 m/s
    cl = 0.4 * np.sin(2 * np.pi * f * t)
    cd = 1.5 + 0.05 * rng.standard_normal(len(t))
    b = block_statistics(t, cd, cl, 12.0, 0.25, 1.0)
    assert b["blocks"] == 4 and len(b["cd"]["values"]) == 4
    assert b["cd"]["mean"] == pytest.approx(1.5, abs=2e-3)
    expected = 0.05 / np.sqrt(1200)
    assert 0.3 * expected < b["cd"]["scatter"] < 3 * expected
    assert b["cd"]["standard_error"] == pytest.approx(b["cd"]["scatter"] / 2)
    assert all(st == pytest.approx(0.175, rel=0.03) for st in b["st"]["values"])
    assert b["cl_amplitude"]["mean"] == pytest.approx(0.4, rel=0.02)
    assert b["cl_amplitude_band"]["mean"] == pytest.approx(0.4, rel=0.02)
    steady = block_statistics(t, cd, 0.01 * np.ones_like(t), 12.0, 0.25, 1.0)
    assert steady["st"]["values"] == [None] * 4 and steady["st"]["mean"] is None


def _drag(seconds=12.0, dt=0.0015, ramp=0.0, st=0.18, seed=3):
    """A shedding wake's drag: mean 1.4, oscillating at twice St (amplitude 0.01), particle noise
    (rms 0.05), and a linear creep of ``ramp`` (a share of the mean over the record)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, dt)
    cd = (1.4 * (1 + ramp * t / seconds) + 0.01 * np.sin(4 * np.pi * st * U / D * t)
          + 0.05 * rng.normal(size=len(t)))
    return t, cd


def test_a_stationary_drag_has_a_small_uncertainty_and_no_drift():
    from taichi_sph.diagnostics import MAX_CD_DRIFT, drag_drift
    _, cd = _drag()
    uncertainty, drift = drag_drift(cd)
    assert abs(drift) < 0.1 * MAX_CD_DRIFT and uncertainty < 0.001 * 1.4


def test_a_creeping_drag_is_reported_as_drift_with_its_uncertainty():
    """A drag rising 4 % over the window (the rotating cylinder's, docs/validation.md): the halves'
    means differ by about 2 % of the mean, and the uncertainty is half that difference."""
    from taichi_sph.diagnostics import MAX_CD_DRIFT, drag_drift
    t, cd = _drag(ramp=0.04)
    uncertainty, drift = drag_drift(cd)
    assert drift == pytest.approx(0.02, rel=0.1) and drift > MAX_CD_DRIFT
    first, second = cd[: len(cd) // 2].mean(), cd[len(cd) // 2:].mean()
    assert uncertainty == pytest.approx(0.5 * (second - first))
    coeffs = {"time": t, "cd": cd, "cl": np.zeros_like(t), "cd_pressure": cd, "cd_viscous": np.zeros_like(t)}
    summary = summarise_forces(coeffs, 12.0, D, U)
    assert summary["cd_drift"] == pytest.approx(drift)
    assert summary["cd_uncertainty"] == pytest.approx(uncertainty)
    assert drag_drift(cd[:20]) == (None, None)


def test_the_stability_matrix_drift_is_the_last_half_of_the_run(tmp_path):
    """`taichi-sph stability`'s C_D drift: drag_drift over the run's second half. A drag rising 8 %
    over the run: third and last quarter means 1.4 (1 + 0.08 x 0.625) and 1.4 (1 + 0.08 x 0.875),
    over the last half's 1.4 (1 + 0.08 x 0.75): +1.89 %. No force history: None."""
    from taichi_sph_apps.stability import _drift
    t = np.arange(0.0, 10.0, 0.01)
    cd = 1.4 * (1 + 0.08 * t / 10.0)
    np.savetxt(tmp_path / "forces.csv", np.column_stack([t, 0 * t, 0 * t, cd, 0 * t]),
               delimiter=",", header="time,fx,fy,cd,cl", comments="")
    assert _drift(tmp_path) == pytest.approx(0.02 / 1.06, rel=1e-3)
    assert _drift(tmp_path / "absent") is None


def test_the_report_warns_of_a_drag_that_is_not_stationary():
    """The printed report gives C_D ± its uncertainty and a warning line only past MAX_CD_DRIFT."""
    from taichi_sph_apps.headless import _drift_line, _plus_minus
    assert _plus_minus(0.0123) == " ± 0.0123" and _plus_minus(None) == ""
    assert _drift_line({"cd_drift": 0.004}) == []
    (line,) = _drift_line({"cd_drift": 0.0436})
    assert line.startswith("warning") and "+4.4 %" in line
    two = {"bodies": [{"name": "upstream", "cd_drift": 0.001}, {"name": "downstream", "cd_drift": -0.03}]}
    (line,) = _drift_line(two)
    assert "of downstream" in line and "-3.0 %" in line
