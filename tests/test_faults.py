"""Faults: an --out that fills up or turns read-only during a run gives one line and leaves the
earlier files whole; results are readable by others (umask, not 0600); kill -9 with
--checkpoint-every resumes losing at most one interval. The disk faults use a small tmpfs
(root only; skipped where mounting is not allowed)."""
import json
import os
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

RUN = [sys.executable, "-m", "taichi_sph_apps.cli", "run", "--set", "dp=0.05",
       "--set", "start.damping_steps=40", "--set", "start.ramp_steps=800", "--arch", "cpu"]


def own_lines(stderr: str) -> list[str]:
    """The command's own stderr lines: without Taichi's runtime log lines ("[W 12/24/26 ...]
    ... ticache.lock failed", printed at exit when another process holds the shared kernel
    cache, as the other test worker or a run beside the suite may), which are not ours."""
    return [line for line in stderr.strip().splitlines() if not re.match(r"\[[WIE] \d", line)]


@pytest.fixture
def tmpfs(tmp_path):
    """mount(size) -> a fresh tmpfs of that size under tmp_path (all unmounted afterwards);
    skips where mounting is not allowed (not root)."""
    mounted = []

    def mount(size: str) -> Path:
        where = tmp_path / f"tmpfs{len(mounted)}"
        where.mkdir()
        if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs",
                                                str(where)], capture_output=True).returncode != 0:
            pytest.skip("cannot mount a tmpfs here (needs root)")
        mounted.append(where)
        return where
    yield mount
    for where in mounted:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


def test_a_full_disk_gives_one_line_and_keeps_the_earlier_files(tmpfs):
    tmpfs = tmpfs("64k")        # full after the first files
    earlier = json.dumps({"status": "ok", "note": "an earlier run"})
    (tmpfs / "summary.json").write_text(earlier)
    proc = subprocess.run(RUN + ["--set", "t_end=0.2", "--out", str(tmpfs)], capture_output=True, text=True,
                          timeout=300)
    lines = own_lines(proc.stderr)
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr and lines[-1].startswith("taichi-sph: error: cannot write")
    assert "No space left on device" in lines[-1]
    assert (tmpfs / "summary.json").read_text() == earlier          # untouched
    assert not [p for p in tmpfs.iterdir() if p.name.startswith(".")]   # no temporary file left behind


def test_a_read_only_out_during_the_run_gives_one_line(tmpfs):
    roomy_tmpfs = tmpfs("16m")  # room for the run to get going before the fault
    proc = subprocess.Popen(RUN + ["--set", "t_end=2", "--set", "output.progress_every_s=0.2", "--out",
                                   str(roomy_tmpfs), "--checkpoint-every", "100"],
                            stderr=subprocess.PIPE, text=True)
    seen = []
    deadline = time.time() + 200
    while time.time() < deadline:
        line = proc.stderr.readline()
        seen.append(line)
        if line.startswith("  step") or not line:
            break
    assert line, "the run ended before its first progress line:\n" + "".join(seen)
    subprocess.run(["mount", "-o", "remount,ro", str(roomy_tmpfs)], check=True)
    err = proc.communicate(timeout=300)[1]
    assert proc.returncode == 3 and "Traceback" not in err
    assert own_lines(err)[-1].startswith("taichi-sph: error: cannot write")
    assert (roomy_tmpfs / "checkpoint.npz").exists()              # the one written before, whole


def test_results_are_readable_by_others(tmp_path):
    old = os.umask(0o022)
    try:
        subprocess.run(RUN + ["--set", "t_end=0.05", "--out", str(tmp_path)], check=True, capture_output=True,
                       timeout=300)
    finally:
        os.umask(old)
    for name in ("summary.json", "forces.csv", "final_state.npz"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name


def test_kill_9_with_checkpoints_resumes_losing_at_most_one_interval(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(RUN + ["--set", "t_end=1.5", "--set", "output.progress_every_s=0.1",
                                   "--out", str(out), "--checkpoint-every", "100", "--deterministic"],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline:
        line = proc.stderr.readline()
        assert line, "the run ended before it could be killed"
        if line.startswith("  step 3") and (out / "checkpoint.npz").exists():   # past a few checkpoints
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    from taichi_sph_apps.checkpoint import read_checkpoint
    header, _ = read_checkpoint(out)
    killed_at = int(line.split("step ")[1].split("/")[0])
    assert killed_at - header["step_count"] <= 100 + 10     # one interval (and the chunk in flight)
    resumed = subprocess.run([sys.executable, "-m", "taichi_sph_apps.cli", "run", "--resume", str(out)],
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["resumed_from_step"] == header["step_count"]
    assert summary["arch"] in ("x64", "arm64")                # the arch of the run it resumed
