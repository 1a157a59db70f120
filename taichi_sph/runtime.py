"""The one place that initialises Taichi, and the one list of arch names.

``ti.init(arch=ti.gpu)`` and ``ti.opengl`` crash on machines without a GPU, and Taichi's own
fallback ``[ti.cuda, ti.vulkan, ti.cpu]`` takes a CPU-type Vulkan device (Mesa's llvmpipe) over
the native CPU backend; so ``auto`` asks the drivers first (:mod:`taichi_sph.devices`) and
initialises exactly one arch. A second ``ti.init`` would invalidate every field, so this module
initialises once and refuses a different arch later in the same process.
"""
from __future__ import annotations

import taichi as ti

from .devices import ARCHES, Device, best_device, device_for
_current: dict = {}


def init_taichi(arch: str = "cpu", debug: bool = False, kernel_profiler: bool = False) -> str:
    """Initialise Taichi once for ``arch`` and return the name of the arch actually used.

    ``auto``: CUDA, else a Vulkan GPU, else the CPU (never a CPU-type Vulkan device).
    ``kernel_profiler`` turns on Taichi's per-kernel timer (``ti.profiler``), for the benchmark;
    it adds a little per-launch overhead, so ordinary runs leave it off. Asking for it after
    Taichi was initialised without it raises RuntimeError (it cannot be switched on later)."""
    if arch not in ARCHES:
        raise ValueError(f"--arch: {arch!r} is not one of {', '.join(ARCHES)}")
    if _current:
        if arch not in ("auto", _current["arch"]) and _current["requested"] != arch:
            raise RuntimeError(f"Taichi is already initialised for {_current['arch']}; "
                               f"cannot switch to {arch}")
        if kernel_profiler and not _current["kernel_profiler"]:
            raise RuntimeError("Taichi is already initialised without the kernel profiler")
        return _current["arch"]
    device = best_device() if arch == "auto" else device_for(arch)
    if device is None:
        raise RuntimeError(f"--arch {arch}: no {arch} device on this machine")
    ti.init(arch={"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan}[device.arch], default_fp=ti.f32,
            default_ip=ti.i32, debug=debug, offline_cache=True, log_level=ti.WARN,
            kernel_profiler=bool(kernel_profiler))
    used = str(ti.lang.impl.current_cfg().arch).split(".")[-1]
    if used != device.arch and not (device.arch == "cpu" and used in ("x64", "arm64")):
        raise RuntimeError(f"--arch {arch}: {device.describe()} could not be opened "
                           f"(Taichi fell back to {used})")
    _current.update(arch=used, requested=arch, kernel_profiler=bool(kernel_profiler), device=device)
    return used


def current_device() -> Device:
    """The device Taichi runs on (after :func:`init_taichi`)."""
    if not _current:
        raise RuntimeError("Taichi is not initialised (call init_taichi first)")
    return _current["device"]


def device_summary() -> dict:
    """The device as summary.json and the bench report give it."""
    d = current_device()
    return {"arch": _current["arch"], "name": d.name, "type": d.kind, "float64": d.float64,
            "taichi": ".".join(str(n) for n in ti.__version__)}


def taichi_status() -> dict:
    """{} before :func:`init_taichi`; afterwards the arch used and whether the profiler is on."""
    return {"arch": _current["arch"], "kernel_profiler": _current["kernel_profiler"]} if _current else {}
