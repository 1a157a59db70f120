"""Stability monitor, forced time steps, checkpoints, resume and interruption, at toy size."""
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import small_scene
from taichi_sph_apps.checkpoint import CheckpointError, read_checkpoint, write_checkpoint
from taichi_sph_apps.headless import format_report, run_headless

# a gentle toy start: at dp = 0.05 a ramp to U in 200 steps (0.75 s) pulls fluid through the wall
# at the inlet corners by t = 0.55 s (measured); 800 steps (3 s) runs clean
GENTLE = {"start.ramp_steps": 800}


def test_forced_time_step_four_times_the_limit_is_stopped_before_the_first_step(tmp_path):
    scene = small_scene(force_dt="true", dt=4 * 0.00375, t_end=1.0)
    summary = run_headless(scene, tmp_path, "cpu")
    assert summary["status"] == "diverged"
    assert (summary["steps"] == 0 and "acoustic limit" in summary["reason"]
            and "4x the CFL" in summary["reason"])
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "diverged"


def test_forced_time_step_twice_the_limit_diverges_with_step_particle_and_cause(tmp_path):
    scene = small_scene(force_dt="true", dt=2 * 0.00375, t_end=1.0)
    summary = run_headless(scene, None, "cpu")
    assert summary["status"] == "diverged"
    reason = summary["reason"]
    assert "at step" in reason and "particle" in reason and "2x the CFL" in reason
    assert summary["steps"] <= 30          # stopped within a few quick checks, not after 100 steps


def test_stable_run_reports_its_warnings(tmp_path):
    scene = small_scene(t_end=0.4, **GENTLE)
    summary = run_headless(scene, None, "cpu")
    stab = summary["stability"]
    assert summary["status"] == "ok" and stab["checks"] >= 2
    assert 0.0 < stab["max_density_error"] < 0.3 and 0.005 < stab["max_mach"] < 0.2   # the start-up moves
                                                                                      # the fluid
    assert set(stab["warnings"]) == {"density_over_1pct", "mach_over_0.1", "penetrations", "force_limit",
                                     "fluid_volume"}
    # the fluid fills its region: its volume stays within the tolerance, so no warning
    assert stab["warnings"]["fluid_volume"] == 0
    assert stab["max_fluid_volume_error"] < stab["fluid_volume_tolerance"]
    assert "fluid volume off > " in format_report(summary)
    for key in ("max_density_error_at", "max_mach_at"):   # where and when each largest value was seen
        seen = stab[key]
        assert 0 < seen["step"] <= summary["steps"] and 0.0 < seen["t"] <= summary["sim_time_s"] + 1e-9
        assert 0.0 <= seen["y"] <= scene.domain.width and -0.1 <= seen["x"] <= scene.domain.length + 0.1
    assert "max |rho/rho0 - 1|" in format_report(summary) and " s, (" in format_report(summary)
    # one fixed body: the window's recirculation length is sampled (40 snapshots, the window being
    # longer than the run: from its first step to its last) and reported
    assert summary["wake_length_samples"] == 40
    assert summary["wake_length_from_s"] == 0.0
    assert summary["wake_length_to_s"] == pytest.approx(summary["sim_time_s"])
    assert "wake L/D" in format_report(summary)


def test_the_monitor_counts_a_fluid_volume_that_is_off():
    """The fluid's volume sum m / rho against the initial fluid's: every density 5 % up (the same
    particles crowded into less room, as when the fluid region empties) is a 4.8 % deficit, a
    warning past the 1 % + 2 dp / L tolerance (3 % here), with its step and time."""
    from taichi_sph.simulation import Simulation
    from taichi_sph.state import FLUID
    from taichi_sph_apps.headless import StabilityMonitor
    scene = small_scene(t_end=0.1)
    sim = Simulation(scene)
    monitor = StabilityMonitor(sim)
    monitor.check()   # the layout as built: the fluid fills its region exactly
    assert monitor.warnings["fluid_volume"] == 0 and monitor.max_fluid_volume_error < 1e-6
    assert monitor.fluid_volume_tolerance == pytest.approx(0.01 + 2 * scene.dp / scene.domain.length)
    rho = sim.state.p.rho.to_numpy()
    kind = sim.state.p.kind.to_numpy()
    rho[kind == FLUID] *= 1.05
    sim.state.p.rho.from_numpy(rho)
    monitor.check()
    report = monitor.report()
    assert monitor.warnings["fluid_volume"] == 1
    assert report["max_fluid_volume_error"] == pytest.approx(1 - 1 / 1.05, rel=1e-4)
    assert report["max_fluid_volume_error_at"]["volume_ratio"] == pytest.approx(1 / 1.05, rel=1e-4)


def _records(sim):
    return sim.state.records()


@pytest.mark.parametrize("scheme", ["paper", "accurate"])
def test_checkpoint_resume_reproduces_the_run_exactly_in_deterministic_mode(tmp_path, scheme):
    from taichi_sph.simulation import Simulation
    scene = small_scene(t_end=1.0, scheme=scheme, **GENTLE)
    straight = Simulation(scene, deterministic=True)
    straight.run_steps(120)
    first = Simulation(scene, deterministic=True)
    first.run_steps(60)
    write_checkpoint(tmp_path, first)
    header, state = read_checkpoint(tmp_path)
    assert header["step_count"] == 60
    resumed = Simulation(scene, deterministic=True)
    resumed.load_state_dict(state)
    resumed.run_steps(60)
    a, b = _records(straight), _records(resumed)
    assert a["kind"].shape == b["kind"].shape
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    ha, hb = straight.force_history(), resumed.force_history()
    np.testing.assert_array_equal(ha["step"], hb["step"])
    np.testing.assert_allclose(ha["fx"], hb["fx"], rtol=1e-9, atol=1e-12)


def test_corrupted_or_truncated_checkpoint_is_refused(tmp_path):
    from taichi_sph.simulation import Simulation
    sim = Simulation(small_scene(t_end=0.2))
    sim.run_steps(5)
    path = write_checkpoint(tmp_path, sim)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CheckpointError, match="unreadable"):
        read_checkpoint(tmp_path)
    # a complete file with one array altered: caught by its checksum
    write_checkpoint(tmp_path, sim)
    with np.load(path) as npz:
        arrays = {k: npz[k].copy() for k in npz.files}
    arrays["rec_rho"][0] += 1.0
    np.savez(path, **arrays)
    with pytest.raises(CheckpointError, match="checksum of rec_rho"):
        read_checkpoint(tmp_path)
    from taichi_sph_apps.cli import main
    assert main(["run", "--resume", str(tmp_path), "--arch", "cpu"]) == 2


def test_resume_may_change_the_end_time_and_the_averaging_window_only(tmp_path, capsys):
    """A finished run continued to a later t_end with a new averaging window: the summary averages
    over the new window at the end of the longer run (what a ladder rung extended into saturated
    shedding needs); a change of anything else is refused in one line with exit status 2."""
    from taichi_sph_apps.cli import main
    toy = ["--set", "dp=0.05", "--set", "start.damping_steps=10", "--arch", "cpu",
           "--set", "output.progress_every_s=0"]
    assert main(["run", *toy, "--set", "t_end=0.3", "--set", "output.average_window=0.1",
                 "--out", str(tmp_path), "--checkpoint-every", "1000"]) == 0
    assert main(["run", "--resume", str(tmp_path), "--set", "t_end=0.45",
                 "--set", "output.average_window=0.3"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["scene"]["output"]["average_window"] == 0.3 and summary["scene"]["t_end"] == 0.45
    assert summary["average_from_s"] == pytest.approx(0.15, abs=summary["dt_s"])
    capsys.readouterr()
    assert main(["run", "--resume", str(tmp_path), "--set", "t_end=0.6", "--set", "re=40"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--resume" in err and "not re" in err


def _cli(*args):
    return [sys.executable, "-m", "taichi_sph_apps.cli", "run", *args]


def test_sigterm_writes_a_checkpoint_and_resume_ends_with_the_same_drag(tmp_path):
    common = ["--set", "dp=0.05", "--set", "start.damping_steps=40", "--set", "start.ramp_steps=800",
              "--set", "t_end=1.2", "--set", "output.progress_every_s=0.2", "--arch", "cpu",
              "--deterministic"]
    straight = tmp_path / "straight"
    subprocess.run(_cli(*common, "--out", str(straight)), check=True, capture_output=True, timeout=300)
    killed = tmp_path / "killed"
    proc = subprocess.Popen(_cli(*common, "--out", str(killed), "--checkpoint-every", "100"),
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline:          # wait for the first progress line, then terminate
        line = proc.stderr.readline()
        if "step" in line and "particles" in line:
            break
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, out
    partial = json.loads((killed / "summary.json").read_text())
    assert partial["status"] == "interrupted" and "--resume" in partial["reason"]
    assert (killed / "checkpoint.npz").exists()
    subprocess.run(_cli("--resume", str(killed), "--arch", "cpu"), check=True, capture_output=True,
                   timeout=300)
    a = json.loads((straight / "summary.json").read_text())
    b = json.loads((killed / "summary.json").read_text())
    assert b["status"] == "ok" and b["resumed_from_step"] == partial["steps"] and b["steps"] == a["steps"]
    assert b["cd"] == pytest.approx(a["cd"], rel=1e-6)
    # the resumed summary's wall time is its own leg; the whole run's adds the interrupted leg
    assert b["wall_time_all_legs_s"] == pytest.approx(partial["wall_time_s"] + b["wall_time_s"], abs=1.0)


BAD_INPUTS = [
    ["--set", "dp=-1"], ["--set", "dp=nan"], ["--set", "re=0"], ["--set", "t_end=-1"], ["--set", "dt=1"],
    ["--set", "no_such_key=1"], ["--set", "body.center_x=100"], ["--set", "body.diameter=10"],
    ["--set", "domain.length=5.01"], ["--set", "sph.courant=2"], ["--set", "sph.shepard_every=1.5"],
    ["--set", "inflow.profile=weird"], ["--set", "dp=1e-5"], ["--set", "re"], ["--set", "=3"],
    ["--set", "dp=0.05", "--set", "nu=0.01", "--set", "re=30"], ["--checkpoint-every", "abc", "--out", "x"],
    ["--checkpoint-every", "-5", "--out", "x"], ["--checkpoint-every", "100"], ["--resume", "/nonexistent"],
    ["--resume", "/nonexistent", "--set", "re=40"], ["/nonexistent.toml"], ["--arch", "opengl"],
]


@pytest.mark.parametrize("args", BAD_INPUTS, ids=lambda a: " ".join(a))
def test_bad_run_input_is_one_line_and_exit_2(args, capsys, tmp_path, monkeypatch):
    from taichi_sph_apps.cli import main
    monkeypatch.chdir(tmp_path)
    try:
        code = main(["run", *args])
    except SystemExit as exc:      # argparse errors exit through SystemExit(2)
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("taichi-sph: error:"), err


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    from taichi_sph_apps.cli import main
    target = tmp_path / "a_file"
    target.write_text("x")
    assert main(["run", "--set", "dp=0.05", "--set", "t_end=0.01", "--out", str(target)]) == 2
    assert "is not a folder" in capsys.readouterr().err
