"""The parts of the GPU path that run on the CPU too: the blocked scan and sum against NumPy,
the particle balance of the monitor, the arch choice of ``auto`` and a resume's arch, and a
capacity overflow that never lets the count pass the capacity."""
import sys
from pathlib import Path

import pytest

from conftest import small_scene
from taichi_sph import devices
from taichi_sph.devices import Device
from taichi_sph.state import DEAD

sys.path.insert(0, str(Path(__file__).parent))
from backend_worker import SCAN_SIZES, primitives  # noqa: E402


def test_blocked_scan_and_sum_match_numpy_on_the_cpu():
    data = primitives()
    assert len(data["scan"]) == 2 * len(SCAN_SIZES) and set(data["scan"].values()) == {0}
    assert data["sum"]["f64"] < 1e-12 and data["sum"]["f64/block64"] < 1e-12
    assert data["sum"]["f32"] < 1e-5 and data["sum"]["f32/block64"] < 1e-6


def test_level_sizes_cross_block_boundaries():
    from taichi_sph.blocked import level_sizes
    assert level_sizes(64) == [] and level_sizes(65) == [2] and level_sizes(4097) == [65, 2]
    assert level_sizes(10_000_000)[-1] <= 64


@pytest.fixture(scope="module")
def inflow_run():
    """The paper's channel at toy size, run until particles have been spawned (not mutated by tests)."""
    from taichi_sph.simulation import Simulation
    sim = Simulation(small_scene(**{"start.ramp_steps": 800}))
    sim.run_steps(300)
    return sim


def test_the_balance_holds_while_the_inlet_spawns(inflow_run):
    alive, expected = inflow_run.particle_balance()
    assert int(inflow_run.state.spawned[None]) > 0
    assert alive == expected


def test_a_lost_particle_stops_the_run_with_step_and_count():
    from taichi_sph.simulation import Simulation
    from taichi_sph_apps.headless import Diverged, StabilityMonitor
    sim = Simulation(small_scene(**{"start.ramp_steps": 800}))
    sim.run_steps(20)
    monitor = StabilityMonitor(sim)
    monitor.check()
    kinds = sim.state.p.kind.to_numpy()
    kinds[[10, 500, 900]] = DEAD               # as a wrong neighbour sort would drop them
    sim.state.p.kind.from_numpy(kinds)
    sim.run_steps(1)
    with pytest.raises(Diverged, match=r"3 particles lost at step 21 .*expected"):
        monitor.check()


def test_run_headless_reports_lost_particles_as_diverged(monkeypatch):
    from taichi_sph.state import ParticleState
    from taichi_sph_apps.headless import run_headless
    original = ParticleState.balance

    def losing(self, kinds):        # a sort that loses a particle every step
        alive, expected = original(self, kinds)
        return alive - 1, expected
    monkeypatch.setattr(ParticleState, "balance", losing)
    summary = run_headless(small_scene(t_end=0.5, **{"start.ramp_steps": 800}), None, "cpu")
    assert summary["status"] == "diverged" and "particles lost" in summary["reason"]


def test_auto_never_prefers_a_cpu_type_vulkan_device(monkeypatch):
    llvmpipe = Device("vulkan", "llvmpipe (LLVM 15.0.6, 256 bits)", "CPU", True)
    gpu = Device("vulkan", "Some Discrete GPU", "discrete GPU", False)
    monkeypatch.setattr(devices, "cuda_devices", lambda: [])
    monkeypatch.setattr(devices, "vulkan_devices", lambda: [llvmpipe])
    assert devices.best_device().arch == "cpu"
    monkeypatch.setattr(devices, "vulkan_devices", lambda: [llvmpipe, gpu])
    monkeypatch.delenv("TI_VISIBLE_DEVICE", raising=False)
    assert devices.best_device() == gpu
    cuda = Device("cuda", "NVIDIA H100", "GPU", True)
    monkeypatch.setattr(devices, "cuda_devices", lambda: [cuda])
    assert devices.best_device() == cuda


def test_auto_on_this_machine_is_a_real_device():
    """Whatever the drivers here report, auto is CUDA, a Vulkan GPU or the native CPU."""
    best = devices.best_device()
    assert best.arch == "cpu" or best.is_gpu
    if not devices.cuda_devices() and all(not d.is_gpu for d in devices.vulkan_devices()):
        assert best.arch == "cpu"


def test_a_resume_uses_the_arch_of_the_run_it_resumes(tmp_path):
    from taichi_sph.simulation import Simulation
    from taichi_sph_apps.checkpoint import read_checkpoint, write_checkpoint
    sim = Simulation(small_scene(t_end=0.2))
    sim.run_steps(5)
    write_checkpoint(tmp_path, sim)
    header, _ = read_checkpoint(tmp_path)
    assert header["arch"] == "cpu"


def test_refused_spawns_never_push_the_count_past_the_capacity():
    from taichi_sph.simulation import CapacityError, Simulation
    sim = Simulation(small_scene(**{"start.damping_steps": 0, "start.ramp_steps": 1}))
    cap = sim.state.capacity
    n = sim.particle_count
    # leave room for fewer spawns than one inlet column makes
    sim.state.capacity = n + 3
    sim.scheme.open.state.capacity = n + 3
    with pytest.raises(CapacityError):
        sim.run_steps(200)
    assert sim.particle_count <= n + 3 < cap
