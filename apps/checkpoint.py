"""Restartable checkpoints: one ``checkpoint.npz`` per run folder, written atomically.

The file holds every persistent particle field of the live particles (fluid, walls, body, inflow
and outflow buffers), the step and particle-step counters, the time step, the force history and
the resolved scene, with a SHA-256 of every array in a JSON header. A truncated or altered file
is refused with a one-line :class:`CheckpointError`.
"""
from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

import numpy as np

from .outputs import write_npz

FORMAT = "taichi_sph-checkpoint"
VERSION = 1
NAME = "checkpoint.npz"


class CheckpointError(RuntimeError):
    pass


def _digest(array: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


def resume_arch(used: str | None) -> str:
    """The arch a resume asks for, from the one a run used (Taichi's name): cuda or vulkan as
    they are, else cpu (x64, arm64)."""
    return used if used in ("cuda", "vulkan") else "cpu"


def _requested_arch() -> str:
    """The arch a resume of this run asks for (:func:`resume_arch` of the one it uses)."""
    from taichi_sph.runtime import taichi_status
    return resume_arch(taichi_status().get("arch", "cpu"))


MOTION_ARRAYS = ("body_theta", "body_center")


def write_checkpoint(folder: Path, sim, extra: dict | None = None, wall_time_s: float | None = None) -> Path:
    """``extra``: what a command adds to the header to resume itself (render: its options);
    ``wall_time_s``: the run's wall time so far, all legs (a resume adds its own to it)."""
    data = sim.state_dict()
    header = {"scene": sim.scene.to_dict(), "step_count": int(data["step_count"]),
              "particle_steps": int(data["particle_steps"]), "dt": float(data["dt"]),
              "time_s": float(sim.time), "deterministic": bool(sim.deterministic), "arch": _requested_arch(),
              "extra": extra or {}, "wall_time_s": wall_time_s}
    return save_checkpoint(folder, header, data)


def save_checkpoint(folder: Path, header: dict, state: dict) -> Path:
    """Write ``state`` (records, history_steps, history and the moving bodies' arrays, as
    :meth:`Simulation.state_dict` or :func:`read_checkpoint` give it) under ``header`` (the scene,
    counters and time step, as :func:`write_checkpoint` fills it, or a header that
    :func:`read_checkpoint` returned), with this format, version and checksums, atomically."""
    arrays = {f"rec_{k}": v for k, v in state["records"].items()}
    arrays["history_steps"] = np.asarray(state["history_steps"], dtype=np.int64)
    arrays["history"] = np.asarray(state["history"], dtype=np.float64)
    for name in MOTION_ARRAYS:   # the moving bodies' turn and centre
        if name in state:
            arrays[name] = np.asarray(state[name], dtype=np.float64)
    header = {**header, "format": FORMAT, "version": VERSION,   # a read header's own are replaced
              "checksums": {k: _digest(v) for k, v in arrays.items()}}
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    path = Path(folder) / NAME
    write_npz(path, arrays)
    return path


def read_checkpoint(folder: Path) -> tuple[dict, dict]:
    """(header, state dict for Simulation.load_state_dict); CheckpointError if unusable."""
    path = Path(folder) / NAME if Path(folder).is_dir() else Path(folder)
    if not path.exists():
        raise CheckpointError(f"no checkpoint at {path}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise CheckpointError(f"checkpoint {path} is unreadable (truncated or corrupted: {exc})") from None
    try:
        header = json.loads(bytes(arrays.pop("header")).decode())
    except (KeyError, ValueError, UnicodeDecodeError):
        raise CheckpointError(f"checkpoint {path} has no valid header") from None
    if header.get("format") != FORMAT or header.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {path} is not a {FORMAT} version {VERSION} file")
    sums = header.get("checksums", {})
    if set(sums) != set(arrays):
        raise CheckpointError(f"checkpoint {path} is incomplete (arrays {sorted(set(sums) ^ set(arrays))})")
    for name, array in arrays.items():
        if _digest(array) != sums[name]:
            raise CheckpointError(f"checkpoint {path} is corrupted (checksum of {name} does not match)")
    records = {k[4:]: v for k, v in arrays.items() if k.startswith("rec_")}
    state = {"records": records, "step_count": header["step_count"],
             "particle_steps": header["particle_steps"],
             "dt": header["dt"], "history_steps": arrays["history_steps"], "history": arrays["history"]}
    state.update({name: arrays[name] for name in MOTION_ARRAYS if name in arrays})
    # the earlier legs' wall time: None from a checkpoint that did not record it
    state["wall_time_s"] = header.get("wall_time_s")
    return header, state


def check_new_run_folder(folder: Path) -> None:
    """ValueError if ``folder`` already holds a checkpoint (a continuation is written into a new
    run folder, never over a run's own)."""
    if (Path(folder) / NAME).exists():
        raise ValueError(f"{folder} already holds a checkpoint")


def write_continuation(folder: Path, header: dict, state: dict, note_name: str, note: dict) -> Path:
    """A new run folder that ``taichi-sph run --resume FOLDER`` continues: the checkpoint
    (:func:`save_checkpoint`) and ``note_name`` (JSON) saying what was rebuilt or changed."""
    from .outputs import write_json
    folder = Path(folder)
    check_new_run_folder(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = save_checkpoint(folder, header, state)
    write_json(folder / note_name, note)
    return path
