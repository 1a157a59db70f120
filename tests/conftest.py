import os

import pytest

# Taichi's compile settings for the suite: optimise for start-up, not for speed. The suite's scenes
# are tiny and run tens of steps, so compiling is most of its time, and CI starts with a cold
# offline cache. Measured on the 2-core sandbox, cold cache: one body-in-a-box Simulation 45 s ->
# 11 s, tests/test_bodies.py 790 s -> 148 s; the paper channel's bench step 5-7 % slower. Taichi
# reads each ti.init setting from a TI_<NAME> environment variable, so the suite's subprocesses
# (CLI runs, sweep workers) inherit them. Production runs keep Taichi's defaults, and so does the
# cross-backend check (tests/test_backends.py drops these for its workers).
FAST_COMPILE = {"TI_ADVANCED_OPTIMIZATION": "0", "TI_OPT_LEVEL": "0"}


def pytest_configure(config):
    for name, value in FAST_COMPILE.items():
        os.environ.setdefault(name, value)


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """One Taichi initialisation for the whole suite, on the CPU (CI has no GPU)."""
    from taichi_sph.runtime import init_taichi
    return init_taichi("cpu")


def small_scene(**overrides):
    """The paper's case at toy size: coarse spacing, short start-up."""
    from taichi_sph.scene import load_scene
    base = {"dp": "0.05", "start.damping_steps": "40", "start.ramp_steps": "200"}
    base.update({k: str(v) for k, v in overrides.items()})
    return load_scene(None, base)
