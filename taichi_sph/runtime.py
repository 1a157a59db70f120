"""The one place that initialises Taichi.

``ti.init(arch=ti.gpu)`` and ``ti.opengl`` crash on machines without a GPU, so ``auto`` asks for
CUDA, then Vulkan, then the CPU explicitly. A second ``ti.init`` would invalidate every field, so
this module initialises once and refuses a different arch later in the same process.
"""
from __future__ import annotations

import taichi as ti

ARCHES = ("auto", "cpu", "cuda", "vulkan")
_current: dict = {}


def init_taichi(arch: str = "cpu", debug: bool = False, kernel_profiler: bool = False) -> str:
    """Initialise Taichi once for ``arch`` and return the name of the arch actually used.

    ``kernel_profiler`` turns on Taichi's per-kernel timer (``ti.profiler``), for the benchmark;
    it adds a little per-launch overhead, so ordinary runs leave it off. Asking for it after
    Taichi was initialised without it raises RuntimeError (it cannot be switched on later)."""
    if arch not in ARCHES:
        raise ValueError(f"--arch: {arch!r} is not one of {', '.join(ARCHES)}")
    if _current:
        if arch not in ("auto", _current["arch"]) and _current["requested"] != arch:
            raise RuntimeError(f"Taichi is already initialised for {_current['arch']}; cannot switch to {arch}")
        if kernel_profiler and not _current["kernel_profiler"]:
            raise RuntimeError("Taichi is already initialised without the kernel profiler")
        return _current["arch"]
    wanted = {"auto": [ti.cuda, ti.vulkan, ti.cpu], "cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan}[arch]
    ti.init(arch=wanted, default_fp=ti.f32, default_ip=ti.i32, debug=debug,
            offline_cache=True, log_level=ti.WARN, kernel_profiler=bool(kernel_profiler))
    used = str(ti.lang.impl.current_cfg().arch).split(".")[-1]
    if arch in ("cuda", "vulkan") and used not in (arch,):
        raise RuntimeError(f"--arch {arch}: not available on this machine (Taichi fell back to {used})")
    _current.update(arch=used, requested=arch, kernel_profiler=bool(kernel_profiler))
    return used


def taichi_status() -> dict:
    """{} before :func:`init_taichi`; afterwards the arch used and whether the profiler is on."""
    return {"arch": _current["arch"], "kernel_profiler": _current["kernel_profiler"]} if _current else {}
