"""Cross-backend equivalence: every shipped scene, both schemes, a square body and the periodic
boxes, run for 200 steps at toy size in deterministic mode on Vulkan and on the CPU, must give
the same particles (counts and kinds), the same state within f32 tolerances and the same force
on the body. Also the blocked scan against NumPy's cumsum and the blocked sum against NumPy's
sum on each arch.

Vulkan here is whatever device Taichi opens (Mesa's llvmpipe on CI: ``.ci/run`` installs
``mesa-vulkan-drivers``). Without a Vulkan device the test skips with the reason, except under
``CI=true``, where a missing device is a failure. Each arch runs in its own process
(tests/backend_worker.py), because Taichi initialises once per process.

Tolerances. f32 arithmetic whose order differs between backends (fused multiply-adds, the
compiler's choices) rounds differently, and particle motion amplifies that. Measured on llvmpipe
against x64 (2-core Xeon, Taichi 1.7.4), the worst case over every scene but two is 3e-4 dp in
position, 6e-5 U in velocity, 3e-6 rho0 in density and 2e-5 of the largest body force, so the
default tolerances are 3e-3 dp, 1e-3 U, 3e-5 rho0 and 2e-4 (STRICT). Three cases amplify the
rounding much faster: the Taylor-Green boxes (a decaying vortex lattice with no walls or inlet to
keep the particles ordered; measured 2e-2 dp and 2e-2 U with the paper scheme, 6e-3 dp and 4e-3 U
with the accurate one, 2e-4 rho0) and the paper scheme's square body (the Monaghan-Kajtar force at
the corners; 4e-2 dp, 1e-2 U, 4e-4 rho0, 5e-4 of the force). They get LOOSE tolerances of 0.1 dp,
0.05 U, 2e-3 rho0 and 5e-3. A lost particle, a wrong scan or a wrong force sum is orders of
magnitude above either.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from taichi_sph.devices import cuda_devices, vulkan_device_taichi_uses, vulkan_devices

sys.path.insert(0, str(Path(__file__).parent))
from backend_worker import CASES, SCAN_SIZES  # noqa: E402
from conftest import FAST_COMPILE  # noqa: E402

STRICT = {"x_dp": 3e-3, "v_u": 1e-3, "rho": 3e-5, "force": 2e-4}
LOOSE = {"x_dp": 0.1, "v_u": 0.05, "rho": 2e-3, "force": 5e-3}
CHAOTIC = {"taylor_green", "taylor_green_accurate", "square_paper"}
WORKER = Path(__file__).parent / "backend_worker.py"
# the arch compared with the CPU: vulkan (CI), or cuda on a GPU machine (scripts/gpu_check.sh)
OTHER = os.environ.get("TAICHI_SPH_EQUIV_ARCH", "vulkan")


def _device_or_skip():
    if OTHER == "cuda":
        found = cuda_devices()
        if not found:
            pytest.skip("TAICHI_SPH_EQUIV_ARCH=cuda but no CUDA device")
        return found[0]
    device = vulkan_device_taichi_uses(vulkan_devices())
    if device is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("CI=true but no Vulkan device: .ci/run must install mesa-vulkan-drivers libvulkan1")
        pytest.skip("no Vulkan device (apt-get install mesa-vulkan-drivers libvulkan1 gives one on the CPU)")
    return device


# The cases whose code paths another case already runs on both archs (the same scheme, boundary
# kinds and sort), left to `-m slow` to keep the default suite near its 10 minutes: on llvmpipe a
# case costs about 24 s (200 steps at 0.12 s). The default cases still cover both schemes, the
# Monaghan-Kajtar and the dummy walls (constant and linear pressure), the inlet and outlet
# buffers, a square body of each scheme, moving bodies, the periodic boxes and f32 sums.
SLOW_CASES = {"quick_cylinder_paper",        # the paper scheme's inflow channel: paper_cylinder
              "paper_cylinder_accurate",     # the accurate scheme's channel: quick_cylinder
              "unbounded_cylinder",          # free-slip walls and the inflow: quick_cylinder
              "poiseuille",                  # the paper scheme, periodic: taylor_green's box
              "taylor_green"}                # the paper scheme, periodic: poiseuille_accurate's axes
DEFAULT_CASES = sorted(set(CASES) - SLOW_CASES)


def _run_workers(root: Path, names: list[str]) -> dict:
    """Both workers over ``names``, side by side: {arch: folder}."""
    _device_or_skip()
    # the workers compile as production runs do (the tolerances above were measured so)
    env = {name: value for name, value in os.environ.items() if name not in FAST_COMPILE}
    procs = {}
    for arch in ("cpu", OTHER):
        log = open(root / f"{arch}.log", "w")
        procs[arch] = (subprocess.Popen([sys.executable, str(WORKER), arch, str(root / arch), *names],
                                        stdout=log, stderr=subprocess.STDOUT, env=env), log)
    for arch, (proc, log) in procs.items():
        proc.wait(timeout=1200)
        log.close()
        assert proc.returncode == 0, f"{arch} worker failed:\n" + (root / f"{arch}.log").read_text()[-3000:]
    return {arch: root / arch for arch in procs}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return _run_workers(tmp_path_factory.mktemp("backends"), DEFAULT_CASES)


@pytest.fixture(scope="module")
def slow_runs(tmp_path_factory):
    return _run_workers(tmp_path_factory.mktemp("backends_slow"), sorted(SLOW_CASES))


def match(xa, xb, period):
    """Index into xb of the nearest particle to each of xa (minimum image on periodic axes)."""
    out = np.empty(len(xa), dtype=np.int64)
    dist = np.empty(len(xa))
    for start in range(0, len(xa), 512):
        d = xa[start:start + 512, None, :].astype(np.float64) - xb[None, :, :]
        for a in range(2):
            if period[a] > 0:
                d[..., a] -= period[a] * np.round(d[..., a] / period[a])
        r = np.hypot(d[..., 0], d[..., 1])
        out[start:start + 512] = np.argmin(r, axis=1)
        dist[start:start + 512] = r[np.arange(len(r)), out[start:start + 512]]
    return out, dist


def test_the_other_arch_runs_on_the_device_it_names(runs):
    device = json.loads((runs[OTHER] / "primitives.json").read_text())["device"]
    assert device["arch"] == OTHER and device["name"] == _device_or_skip().name


def test_the_workers_compile_as_production_runs_do(runs):
    """The suite compiles for start-up (conftest.FAST_COMPILE); the cross-backend workers must not."""
    import taichi as ti
    assert ti.lang.impl.current_cfg().advanced_optimization is False   # the suite's own process
    for arch in ("cpu", OTHER):
        compiled = json.loads((runs[arch] / "primitives.json").read_text())["compile"]
        assert compiled["advanced_optimization"] is True and compiled["opt_level"] >= 1, arch


@pytest.mark.parametrize("arch", ["cpu", OTHER])
def test_blocked_scan_and_sum_match_numpy(runs, arch):
    data = json.loads((runs[arch] / "primitives.json").read_text())
    assert data["scan"] and set(data["scan"].values()) == {0}   # wrong entries per size and block
    assert len(data["scan"]) == 2 * len(SCAN_SIZES)
    assert data["sum"]["f64"] < 1e-12 and data["sum"]["f64/block64"] < 1e-12
    assert data["sum"]["f32"] < 1e-5 and data["sum"]["f32/block64"] < 1e-6   # relative to sum |v|


def test_every_case_is_run_by_the_default_or_the_slow_suite():
    assert SLOW_CASES < set(CASES) and len(DEFAULT_CASES) >= 10


@pytest.mark.parametrize("case", DEFAULT_CASES)
def test_vulkan_matches_cpu(runs, case):
    _compare(runs, case)


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(SLOW_CASES))
def test_vulkan_matches_cpu_in_the_slow_cases(slow_runs, case):
    _compare(slow_runs, case)


def _compare(runs: dict, case: str) -> None:
    a = np.load(runs["cpu"] / f"{case}.npz")
    b = np.load(runs[OTHER] / f"{case}.npz")
    assert int(a["steps"]) == int(b["steps"]) == 200
    assert int(a["alive"]) == int(a["expected"]) and int(b["alive"]) == int(b["expected"])
    np.testing.assert_array_equal(np.bincount(a["kind"], minlength=6), np.bincount(b["kind"], minlength=6))
    dp, u, rho0, period = float(a["dp"]), float(a["u_ref"]), float(a["rho0"]), a["period"]
    tol = LOOSE if case in CHAOTIC else STRICT
    for kind in np.unique(a["kind"]):
        ia, ib = np.flatnonzero(a["kind"] == kind), np.flatnonzero(b["kind"] == kind)
        j, dist = match(a["x"][ia], b["x"][ib], period)
        assert len(np.unique(j)) == len(ia), f"kind {kind}: the nearest-particle matching is not one to one"
        assert dist.max() < tol["x_dp"] * dp, f"kind {kind}: a particle {dist.max() / dp:.3g} dp apart"
        assert np.abs(a["v"][ia] - b["v"][ib][j]).max() < tol["v_u"] * u
        assert np.abs(a["rho"][ia] - b["rho"][ib][j]).max() < tol["rho"] * rho0
    if len(a["fx"]):
        scale = max(np.abs(a["fx"]).max(), np.abs(a["fy"]).max())
        assert scale > 0
        assert np.abs(a["fx"] - b["fx"]).max() < tol["force"] * scale
        assert np.abs(a["fy"] - b["fy"]).max() < tol["force"] * scale
