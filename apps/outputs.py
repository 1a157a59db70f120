"""Result files written atomically: a temporary file in the same folder, then a rename.

A run that is killed never leaves a half-written summary or force table behind.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np


def write_atomic(path: Path, text: str) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_npz(path: Path, arrays: dict) -> None:
    """NumPy arrays to ``path`` (.npz, compressed), atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".npz", dir=path.parent)
    os.close(fd)
    try:
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json(path: Path, data: dict) -> None:
    write_atomic(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def write_forces_csv(path: Path, time, fx, fy, cd, cl) -> None:
    table = np.column_stack([time, fx, fy, cd, cl])
    lines = ["time,fx,fy,cd,cl"] + [",".join(f"{v:.9g}" for v in row) for row in table]
    write_atomic(path, "\n".join(lines) + "\n")
