"""What compute devices this machine has, asked of the drivers themselves, before Taichi starts.

``--arch auto`` must mean the fastest *real* device. Taichi's own fallback list
``[ti.cuda, ti.vulkan, ti.cpu]`` lands on any Vulkan device, including Mesa's llvmpipe
(lavapipe), a Vulkan driver that runs on the CPU about 14 times slower than Taichi's native CPU
backend and ships with ``mesa-vulkan-drivers`` on many Linux desktops. So the drivers are asked
directly, through ctypes (no extra package):

- CUDA: ``libcuda`` ``cuInit``, ``cuDeviceGetCount``, ``cuDeviceGetName``;
- Vulkan: ``libvulkan`` ``vkCreateInstance``, ``vkEnumeratePhysicalDevices``,
  ``vkGetPhysicalDeviceProperties`` (the device type: discrete, integrated, virtual or CPU) and
  ``vkGetPhysicalDeviceFeatures`` (``shaderFloat64``, for the f64 reductions).

Every probe returns an empty list on any failure (library missing, no device, driver error):
the CPU backend is always there.
"""
from __future__ import annotations

import ctypes
import os
import platform
from dataclasses import dataclass
from pathlib import Path

ARCHES = ("auto", "cpu", "cuda", "vulkan")   # every CLI's --arch choices (this module imports no Taichi)
VK_TYPES = {0: "other", 1: "integrated GPU", 2: "discrete GPU", 3: "virtual GPU", 4: "CPU"}
# Taichi's preference among Vulkan devices (its pick_physical_device ranks discrete first)
VK_RANK = {"discrete GPU": 0, "integrated GPU": 1, "virtual GPU": 2, "other": 3, "CPU": 4}
SHADER_FLOAT64 = 39   # index of shaderFloat64 among the VkBool32 members of VkPhysicalDeviceFeatures


@dataclass(frozen=True)
class Device:
    arch: str          # cpu, cuda or vulkan (Taichi's name)
    name: str          # the driver's device name
    kind: str          # "CPU", "discrete GPU", ... (Vulkan's device type; CUDA: "GPU")
    float64: bool      # f64 arithmetic in kernels

    @property
    def is_gpu(self) -> bool:
        return self.kind != "CPU"

    def describe(self) -> str:
        return f"{self.arch}: {self.name} ({self.kind})"


def cpu_device() -> Device:
    model = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    name = model or platform.processor() or platform.machine()
    return Device("cpu", f"{name}, {os.cpu_count()} cores", "CPU", True)


def cuda_devices() -> list[Device]:
    try:
        cuda = ctypes.CDLL("libcuda.so.1" if os.name != "nt" else "nvcuda.dll")
        if cuda.cuInit(0) != 0:
            return []
        count = ctypes.c_int(0)
        if cuda.cuDeviceGetCount(ctypes.byref(count)) != 0:
            return []
        out = []
        for k in range(count.value):
            dev = ctypes.c_int(0)
            buf = ctypes.create_string_buffer(256)
            if cuda.cuDeviceGet(ctypes.byref(dev), k) == 0 and cuda.cuDeviceGetName(buf, 256, dev) == 0:
                out.append(Device("cuda", buf.value.decode(errors="replace"), "GPU", True))
        return out
    except (OSError, AttributeError):
        return []


class _VkInstanceCreateInfo(ctypes.Structure):
    _fields_ = [("sType", ctypes.c_int), ("pNext", ctypes.c_void_p), ("flags", ctypes.c_uint32),
                ("pApplicationInfo", ctypes.c_void_p), ("enabledLayerCount", ctypes.c_uint32),
                ("ppEnabledLayerNames", ctypes.c_void_p), ("enabledExtensionCount", ctypes.c_uint32),
                ("ppEnabledExtensionNames", ctypes.c_void_p)]


def vulkan_devices() -> list[Device]:
    """Every Vulkan physical device, in the driver's order."""
    try:
        vk = ctypes.CDLL("libvulkan.so.1" if os.name != "nt" else "vulkan-1.dll")
    except OSError:
        return []
    try:
        vk.vkCreateInstance.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        vk.vkEnumeratePhysicalDevices.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        vk.vkGetPhysicalDeviceProperties.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        vk.vkGetPhysicalDeviceFeatures.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        vk.vkDestroyInstance.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        info = _VkInstanceCreateInfo(sType=1)   # VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO
        instance = ctypes.c_void_p()
        if vk.vkCreateInstance(ctypes.byref(info), None, ctypes.byref(instance)) != 0:
            return []
        try:
            count = ctypes.c_uint32(0)
            if vk.vkEnumeratePhysicalDevices(instance, ctypes.byref(count), None) != 0 or count.value == 0:
                return []
            handles = (ctypes.c_void_p * count.value)()
            if vk.vkEnumeratePhysicalDevices(instance, ctypes.byref(count), handles) != 0:
                return []
            out = []
            for handle in handles[: count.value]:
                props = ctypes.create_string_buffer(4096)     # VkPhysicalDeviceProperties is ~830 bytes
                vk.vkGetPhysicalDeviceProperties(handle, props)
                feats = (ctypes.c_uint32 * 64)()               # VkPhysicalDeviceFeatures: 55 VkBool32
                vk.vkGetPhysicalDeviceFeatures(handle, feats)
                kind = VK_TYPES.get(int.from_bytes(props.raw[16:20], "little"), "other")
                name = props.raw[20:276].split(b"\0", 1)[0].decode(errors="replace")
                out.append(Device("vulkan", name, kind, bool(feats[SHADER_FLOAT64])))
            return out
        finally:
            vk.vkDestroyInstance(instance, None)
    except (OSError, AttributeError):
        return []


def vulkan_device_taichi_uses(devices: list[Device]) -> Device | None:
    """The Vulkan device Taichi will open: TI_VISIBLE_DEVICE if set, else the best-ranked type."""
    if not devices:
        return None
    visible = os.environ.get("TI_VISIBLE_DEVICE")
    if visible is not None and visible.isdigit() and int(visible) < len(devices):
        return devices[int(visible)]
    return min(devices, key=lambda d: VK_RANK.get(d.kind, 3))


def best_device() -> Device:
    """``--arch auto``: the first CUDA device, else a Vulkan device that is a real GPU (never a
    CPU-type Vulkan device such as llvmpipe), else the native CPU backend."""
    cuda = cuda_devices()
    if cuda:
        return cuda[0]
    vulkan = vulkan_device_taichi_uses(vulkan_devices())
    if vulkan is not None and vulkan.is_gpu:
        return vulkan
    return cpu_device()


def device_for(arch: str) -> Device | None:
    """The device an explicit ``--arch`` will run on (None: that arch has no device here)."""
    if arch == "cpu":
        return cpu_device()
    if arch == "cuda":
        found = cuda_devices()
        return found[0] if found else None
    if arch == "vulkan":
        return vulkan_device_taichi_uses(vulkan_devices())
    raise ValueError(f"arch {arch!r}")
