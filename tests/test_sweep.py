"""`taichi-sph sweep` and the Dask runner at toy size: the table and plot, reuse, a worker killed
in the middle of a case, and bad input (one line, exit 2, before any cluster starts)."""
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from taichi_sph_apps.cli import main

SCENES = Path(__file__).resolve().parents[1] / "assets" / "scenes"

pytest.importorskip("distributed")

TOY = ["--set", "dp=0.05", "--set", "start.damping_steps=10", "--set", "start.ramp_steps=40",
       "--set", "output.average_window=0.05", "--arch", "cpu"]
GRID = ["--grid", "re=20,40", "--grid", "t_end=0.1,0.15"]
# the run that a test interrupts: long enough that its loop (about 3 s per simulated second at toy
# size) is still going when the test, polling every 0.2 s, has seen its first progress line and
# signals it (0.6 s, a 2 s loop, sometimes finished first once the suite compiled for start-up)
LONG_T_END = 2.0


def sweep(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "taichi_sph_apps.cli", "sweep", *args], capture_output=True,
                          text=True, timeout=timeout)


def rows(out: Path) -> list[dict]:
    with open(out / "sweep.csv") as handle:
        return list(csv.DictReader(handle))


def attempts(folder: Path) -> int:
    """How many times the runner started or resumed a run in this case folder (its log)."""
    lines = (folder / "log.txt").read_text().splitlines()
    return sum(1 for line in lines
               if line.startswith("# ") and (": starting: " in line or ": resuming" in line))


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    proc = sweep(*GRID, *TOY, "--jobs", "2", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc


def test_sweep_writes_table_and_plot(swept):
    out, proc = swept
    table = rows(out)
    assert [(r["re"], r["t_end"]) for r in table] == [("20", "0.1"), ("20", "0.15"), ("40", "0.1"),
                                                      ("40", "0.15")]
    assert list(table[0]) == ["case", "re", "t_end", "status", "cd", "cd_pressure", "cd_viscous", "cl_mean",
                              "st", "wall_time_s", "reason"]
    for r in table:
        summary = json.loads((out / "cases" / r["case"] / "summary.json").read_text())
        assert r["status"] == "ok" and summary["scene"]["re"] == float(r["re"])
        assert summary["scene"]["t_end"] == float(r["t_end"]) and summary["scene"]["dp"] == 0.05
        assert summary["scene"]["scheme"] == "accurate"   # what `taichi-sph run` uses without a scene
        assert abs(float(r["cd"]) - summary["cd"]) < 1e-5 * max(1.0, abs(summary["cd"]))
        assert abs(float(r["cd_pressure"]) + float(r["cd_viscous"]) - float(r["cd"])) < 1e-4
        assert float(r["wall_time_s"]) > 0
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    settings = json.loads((out / "sweep.json").read_text())
    assert settings["grids"] == [["re", ["20", "40"]], ["t_end", ["0.1", "0.15"]]]
    assert settings["set"]["dp"] == "0.05" and settings["scene"] is None
    assert "4 case(s) submitted" in proc.stderr


def test_second_sweep_reuses_every_case(swept):
    out, _ = swept
    summaries = sorted((out / "cases").glob("*/summary.json"))
    before = {p: p.stat().st_mtime_ns for p in summaries}
    logs = {p: (p.parent / "log.txt").read_text() for p in summaries}
    proc = sweep(*GRID, *TOY, "--jobs", "2", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "reusing 4 finished case(s)" in proc.stderr and "submitted" not in proc.stderr
    assert {p: p.stat().st_mtime_ns for p in summaries} == before
    assert {p: (p.parent / "log.txt").read_text() for p in summaries} == logs
    assert [r["status"] for r in rows(out)] == ["ok"] * 4


def _bad(args, capsys):
    try:
        rc = main(["sweep", *args])
    except SystemExit as exc:   # argparse
        rc = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err


@pytest.mark.parametrize("grid, says", [
    (["--grid", "re="], "empty value"), (["--grid", "re"], "expected KEY=V1,V2"),
    (["--grid", "=1"], "no key"),
    (["--grid", "re=20,,40"], "empty value"), (["--grid", "no_such_key=1,2"], "not a scene key"),
    (["--grid", "re=20", "--grid", "re=40"], "given twice"), ([], "at least one"),
    (["--grid", "re=20,-5"], "case re=-5: re"),   # refused by the scene's own checks, before anything runs
    (["--grid", "re=20", "--jobs", "2", "--scheduler", "tcp://127.0.0.1:1"], "--jobs"),
])
def test_bad_input_one_line_exit_2(grid, says, tmp_path, capsys):
    out = tmp_path / "out"
    rc, err = _bad([*grid, *TOY, "--out", str(out)], capsys)
    assert rc == 2 and len(err) == 1 and err[0].startswith("taichi-sph: error: ") and says in err[0], err
    assert not (out / "cases").exists()


def test_out_of_another_sweep_is_refused(swept, capsys):
    out, _ = swept
    rc, err = _bad(["--grid", "re=20,60", *TOY, "--out", str(out)], capsys)
    assert rc == 2 and len(err) == 1 and "holds another sweep" in err[0], err
    assert json.loads((out / "sweep.json").read_text())["grids"][0] == ["re", ["20", "40"]]   # unchanged


def test_unreachable_scheduler_fails_fast(tmp_path, capsys):
    start = time.perf_counter()
    rc, err = _bad(["--grid", "re=20", *TOY, "--set", "t_end=0.1", "--scheduler", "tcp://127.0.0.1:9",
                    "--out", str(tmp_path / "out")], capsys)
    assert rc == 2 and len(err) == 1 and "cannot reach" in err[0], err
    assert time.perf_counter() - start < 30


def test_killed_worker_case_reruns(tmp_path):
    """kill -9 the worker running the long case: its run stops (SIGTERM from the worker's death),
    Dask reschedules the task, the case resumes and finishes; the short case runs once."""
    import psutil
    from distributed import Client, LocalCluster

    out = tmp_path.resolve() / "killed"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      memory_limit=0) as cluster, Client(cluster) as client:
        proc = subprocess.Popen([sys.executable, "-m", "taichi_sph_apps.cli", "sweep",
                                 "--grid", f"t_end={LONG_T_END},0.1", *TOY,
                                 "--set", "output.progress_every_s=0.2",
                                 "--scheduler", cluster.scheduler_address, "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            long_case = out / "cases" / f"t_end={LONG_T_END}"
            workers = set(client.run(os.getpid).values())
            victim = None
            deadline = time.time() + 120
            while victim is None and time.time() < deadline and proc.poll() is None:
                time.sleep(0.2)
                log = long_case / "log.txt"
                if not log.exists() or "  step " not in log.read_text():
                    continue   # not in its run loop yet
                for pid in workers:
                    for child in psutil.Process(pid).children():
                        if str(long_case) in " ".join(child.cmdline()):
                            victim = pid
            assert victim is not None, "the long case never ran on a worker"
            assert "status" not in (long_case / "log.txt").read_text().split("# ")[-1]   # mid-run
            os.kill(victim, signal.SIGKILL)
            stdout, stderr = proc.communicate(timeout=180)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    assert [r["status"] for r in rows(out)] == ["ok", "ok"]
    assert attempts(long_case) == 2 and attempts(out / "cases" / "t_end=0.1") == 1
    log = (long_case / "log.txt").read_text()
    summary = json.loads((long_case / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["sim_time_s"] >= LONG_T_END - 1e-3
    # killed in its run loop: the run got SIGTERM, wrote a checkpoint and an "interrupted" summary,
    # and the rescheduled task (once the run had let go of the folder's lock) resumed it
    assert "status      interrupted (SIGTERM" in log and "resuming from its checkpoint" in log
    assert summary["resumed_from_step"] > 0
    assert f"t_end={LONG_T_END} ok resumed" in stderr


def test_validation_cases_run_on_dask_and_are_reused(tmp_path):
    """run_cases (validate, stability): a scene-less case is the paper's case (its scheme passed to
    `run`, which would take the accurate one), a declared divergence counts as finished, and a
    second call reuses both without starting a cluster."""
    import io

    from taichi_sph_apps.validation_cases import Case, cached_summary, run_cases

    toy = {"dp": 0.05, "start.damping_steps": 10, "t_end": 0.1, "output.average_window": 0.05}
    fast_ramp = {"dp": 0.05, "start.damping_steps": 10, "start.ramp_steps": 50, "t_end": 0.3,
                 "output.average_window": 0.1}   # measured: fluid pushed out of the channel at step 80
    cases = [Case("paper_toy", "toy", None, {**toy, "start.ramp_steps": 40}),
             Case("paper_fast_ramp", "toy", None, fast_ramp,
                  {"expect": "diverged", "expect_why": "too fast"})]
    log = io.StringIO()
    results = run_cases(cases, tmp_path, 2, "cpu", stream=log)
    assert results["paper_toy"]["status"] == "ok", log.getvalue()
    assert results["paper_toy"]["scene"]["scheme"] == "paper"
    assert results["paper_fast_ramp"]["status"] == "diverged", log.getvalue()
    assert all(c.as_declared(results) and cached_summary(c, tmp_path) is not None for c in cases)
    log = io.StringIO()
    again = run_cases(cases, tmp_path, 2, "cpu", stream=log)
    assert "reusing 2 finished case(s)" in log.getvalue() and "submitted" not in log.getvalue()
    assert {k: v["status"] for k, v in again.items()} == {"paper_toy": "ok", "paper_fast_ramp": "diverged"}


def test_run_stopped_by_sigterm_is_retried(tmp_path):
    """SIGTERM to the run itself (a batch job's time limit) while its worker lives: the run
    checkpoints, the task raises RunInterrupted, Dask retries it and the retry resumes."""
    import psutil

    out = tmp_path.resolve() / "term"
    case = out / "cases" / "re=20"
    proc = subprocess.Popen([sys.executable, "-m", "taichi_sph_apps.cli", "sweep", "--grid", "re=20", *TOY,
                             "--set", f"t_end={LONG_T_END}", "--set", "output.progress_every_s=0.2",
                             "--jobs", "1",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        run = None
        deadline = time.time() + 120
        while run is None and time.time() < deadline and proc.poll() is None:
            time.sleep(0.2)
            if (case / "log.txt").exists() and "  step " in (case / "log.txt").read_text():
                run = next((p for p in psutil.process_iter(["cmdline"])
                            if "taichi_sph_apps.cli" in (p.info["cmdline"] or []) and str(case) in
                            (p.info["cmdline"] or [])), None)
        assert run is not None, "the case never ran"
        run.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    log = (case / "log.txt").read_text()
    assert attempts(case) == 2 and "status      interrupted (SIGTERM" in log
    assert "resuming from its checkpoint" in log
    assert json.loads((case / "summary.json").read_text())["resumed_from_step"] > 0
    assert [r["status"] for r in rows(out)] == ["ok"]


def test_a_case_bar_only_on_a_terminal():
    import io

    from taichi_sph_apps.dask_runner import case_bar

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    assert case_bar(3, "sweep", io.StringIO()) is None   # logs and CI: the plain lines
    shown = Terminal()
    bar = case_bar(3, "sweep", shown)
    bar.write("sweep: [1/3] a ok", file=shown)
    bar.update(1)
    bar.close()
    text = shown.getvalue()
    assert "sweep: [1/3] a ok" in text and "1/3" in text and "case" in text


def test_the_commands_turn_runner_failures_and_ctrl_c_into_exit_statuses(capsys):
    from taichi_sph_apps.dask_runner import RunnerError, run_for_command

    def broken(client):
        raise RunnerError("the local cluster did not start")

    def interrupted(client):
        raise KeyboardInterrupt

    assert run_for_command("stability", None, 1, lambda client: {"a": {}}, "1 case, {where}") == {"a": {}}
    assert run_for_command("stability", None, 1, broken, "1 case, {where}") == 2
    assert "taichi-sph: error: the local cluster did not start" in capsys.readouterr().err
    assert run_for_command("stability", None, 1, interrupted, "1 case, {where}") == 130


def test_the_plot_draws_each_line_in_the_order_of_its_x_values(tmp_path, monkeypatch):
    """A grid given out of order (1.0, 0.5, 1.5) still gives lines from left to right."""
    from matplotlib.axes import Axes

    from taichi_sph_apps.sweep import SweepCase, plot_sweep
    drawn = []
    original = Axes.plot

    def spy(self, *args, **kwargs):
        drawn.append(list(args[0]))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Axes, "plot", spy)
    values = ["1.0", "0.5", "1.5"]
    cases = [SweepCase(name=f"s={v}", params={"s": v}, overrides={}, scene=None) for v in values]
    results = {f"s={v}": {"status": "ok", "cd": float(v), "st": 0.2} for v in values}
    plot_sweep(tmp_path / "p.png", cases, results, [("s", values)], "t")
    assert drawn and all(x == sorted(x) for x in drawn)
    assert (tmp_path / "p.png").stat().st_size > 0


def test_a_changed_polygon_file_is_another_sweep(tmp_path):
    """The polygon a sweep's body reads is part of the sweep: sweep.json keeps its SHA-256, and the
    same grid over a changed outline is refused in the same folder."""
    from taichi_sph.scene import SceneError
    from taichi_sph_apps.sweep import build_sweep, claim_folder, sweep_settings
    poly = tmp_path / "body.csv"
    poly.write_text("x,y\n-0.1,-0.1\n0.1,-0.1\n0.1,0.1\n-0.1,0.1\n-0.1,-0.1\n")
    overrides = {"body.shape": "polygon", "body.file": str(poly)}
    grids = [("re", ["20", "40"])]
    out = tmp_path / "out"
    out.mkdir()
    settings = sweep_settings(None, grids, overrides, build_sweep(None, grids, overrides))
    assert list(settings["body_files_sha256"]) == [str(poly)]
    claim_folder(out, settings)
    claim_folder(out, settings)                       # the same sweep again: accepted
    poly.write_text("x,y\n-0.1,-0.1\n0.12,-0.1\n0.1,0.1\n-0.1,0.1\n-0.1,-0.1\n")
    changed = sweep_settings(None, grids, overrides, build_sweep(None, grids, overrides))
    with pytest.raises(SceneError, match="polygon files differ"):
        claim_folder(out, changed)


def test_a_grid_over_the_time_step_notes_a_start_up_in_steps():
    """Cases at different dp with the start-up in steps start for different times: the sweep says
    so and names the keys that keep one start-up in seconds; given in seconds, on one time step,
    or a ramp in a scene without an inflow, it says nothing of it."""
    from taichi_sph_apps.sweep import build_sweep, start_note
    grids = [("dp", ["0.05", "0.025"])]
    steps = {"start.damping_steps": "10", "start.ramp_steps": "40"}
    cases = build_sweep(None, grids, steps)
    note = start_note(cases)
    assert note and "--set start.damping_time=SECONDS --set start.ramp_time=SECONDS" in note
    coarse, fine = sorted(cases, key=lambda c: -c.scene.time_step)
    assert f"the ramp {40 * fine.scene.time_step:.3g} to {40 * coarse.scene.time_step:.3g} s" in note
    half = start_note(build_sweep(None, grids, {"start.damping_time": "0.1", "start.ramp_steps": "40"}))
    assert half and "start.ramp_time" in half and "damping_time" not in half
    seconds = {"start.damping_time": "0.1", "start.ramp_time": "0.4"}
    assert start_note(build_sweep(None, grids, seconds)) is None
    assert start_note(build_sweep(None, [("re", ["20", "40"])], steps)) is None
    no_inflow = start_note(build_sweep(str(SCENES / "taylor_green.toml"), [("dp", ["0.1", "0.05"])],
                                       {"start.damping_steps": "0", "start.ramp_steps": "40"}))
    assert no_inflow is None
