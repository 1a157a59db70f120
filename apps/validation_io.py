"""Read what the validation runs left behind: each case's summary, forces and final state, and a stored
validation.json.

A case is read from the runner's summaries or from its folder OUT/cases/NAME (summary.json,
forces.csv, final_state.npz, written by ``taichi-sph run``); nothing here compares with a reference.
"""
from __future__ import annotations

import gzip
import json
import os
import subprocess
from pathlib import Path

import numpy as np

from .analytic import wake_length


def git_revision() -> str:
    """``git describe`` of the checkout, or $TAICHI_SPH_REVISION for a copy of the code outside git."""
    if os.environ.get("TAICHI_SPH_REVISION"):
        return os.environ["TAICHI_SPH_REVISION"]
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parent, timeout=10)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run_wake_length(summary: dict, final_state, scene) -> tuple[float | None, str | None]:
    """(L/D, where it came from) of a finished run's steady wake: the mean flow's over its averaging
    window where the run sampled it (``wake_length_samples``: taichi_sph_apps.wake_sampler), else
    one snapshot's, the final state's (``final_state``: a callable that gives it, or None where
    the run kept none; runs from before 2026-12-24)."""
    if summary.get("wake_length_samples"):
        return summary.get("wake_length"), f"window mean of {summary['wake_length_samples']} snapshots"
    state = final_state()
    return (wake_length(state, scene), "final state") if state else (None, None)


def run_wall_time(summary: dict) -> tuple[float | None, bool]:
    """(wall seconds of the whole run, partial): a resumed run's ``wall_time_s`` is its last leg;
    its ``wall_time_all_legs_s`` adds the earlier ones where the checkpoint recorded them, else
    the time is a lower bound (partial True)."""
    if summary.get("resumed_from_step") is None:
        return summary.get("wall_time_s"), False
    total = summary.get("wall_time_all_legs_s")
    return (total, False) if total is not None else (summary.get("wall_time_s"), True)


def load_state(folder: Path) -> dict | None:
    """final_state.npz of a case folder as a dict of arrays, or None."""
    try:
        with np.load(folder / "final_state.npz") as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError):
        return None


def force_columns(folder: Path) -> dict[str, np.ndarray] | None:
    """Every column of a case folder's forces.csv (or its gzipped copy, forces.csv.gz, as stored in
    assets/) by its header name, in the file's order (a run with several bodies has NAME_cd,
    NAME_cl, ... for each), or None where there is none or it cannot be read."""
    path = next((p for p in (folder / "forces.csv", folder / "forces.csv.gz") if p.exists()), None)
    if path is None:
        return None
    try:
        with (gzip.open(path, "rt") if path.suffix == ".gz" else open(path)) as f:
            header = f.readline().strip().split(",")
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError):
        return None
    return {name: table[:, i] for i, name in enumerate(header)}


def body_columns(columns: dict[str, np.ndarray], quantity: str) -> dict[str, np.ndarray]:
    """Each body's column of ``quantity`` ("cd", "cl", ...) in a force history's columns
    (:func:`force_columns`), by body name: NAME_cd for a run with several bodies, the plain column
    of a run with one as "body"."""
    suffix = f"_{quantity}"
    return {"body" if name == quantity else name[: -len(suffix)]: col for name, col in columns.items()
            if name == quantity or name.endswith(suffix)}


def load_forces(folder: Path) -> dict | None:
    """forces.csv of a case folder (:func:`force_columns`): time, C_D and C_L columns (the first
    body's where there are several), or None."""
    columns = force_columns(folder)
    if columns is None:
        return None
    time, _, _, cd, cl = list(columns.values())[:5]
    return {"time": time, "cd": cd, "cl": cl}


def _int_keys(obj):
    """JSON object keys that were integers (Re) made integers again."""
    if isinstance(obj, dict):
        return {int(k) if isinstance(k, str) and k.isdigit() else k: _int_keys(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_int_keys(v) for v in obj]
    return obj


def load_validation(path: Path) -> dict:
    """A validation.json as the report's renderers read it (the Re keys of the ladders as integers)."""
    return _int_keys(json.loads(Path(path).read_text()))


def group_cases(cases) -> dict[str, list]:
    """The cases by their group, in list order."""
    by_group: dict[str, list] = {}
    for case in cases:
        by_group.setdefault(case.group, []).append(case)
    return by_group


class CaseOutputs:
    """The runner's summaries and the case folders OUT/cases/NAME, as the evaluators read them.

    A case the runner did not hand over (``--report-only`` reuses finished cases only) is looked
    up in its folder: a summary of the same scene that ended diverged or failed counts with its
    status and reason; otherwise the case is pending (running now) or missing (not started).
    ``folders`` names a case's folder where it is not OUT/cases/NAME (a run made outside
    ``validate``)."""

    def __init__(self, results: dict, out: Path, folders: dict | None = None):
        self.results = results
        self.out = out
        self.folders = folders or {}
        self._disk: dict[str, dict] = {}

    def folder(self, case) -> Path:
        return self.folders.get(case.name, self.out / "cases" / case.name)

    def summary(self, case) -> dict:
        if case.name in self.results:
            return self.results[case.name]
        if case.meta.get("skip"):
            return {}
        if case.name not in self._disk:
            self._disk[case.name] = self._unfinished_summary(case)
        return self._disk[case.name]

    def _unfinished_summary(self, case) -> dict:
        """The folder's summary when it records a failure of this very scene, else a pending status."""
        from taichi_sph.scene import SceneError, scene_from_dict

        from .validation_cases import _canonical, _running_elsewhere
        try:
            s = json.loads((self.folder(case) / "summary.json").read_text())
            stored = scene_from_dict(s.get("scene") or {}).to_dict()
            same = _canonical(stored) == _canonical(case.resolved().to_dict())
        except (OSError, ValueError, SceneError):
            s, same = {}, False
        if same and s.get("status") not in (None, "ok"):
            return s
        pid = _running_elsewhere(self.folder(case)) if self.folder(case).exists() else None
        if pid:
            return {"status": "pending", "reason": f"running now, process {pid}"}
        return {"status": "missing",
                "reason": "no output yet: not started, or its output is for another scene"}

    def ok(self, case) -> bool:
        return self.summary(case).get("status") == "ok"

    def state(self, case) -> dict | None:
        return load_state(self.folder(case))

    def forces(self, case) -> dict | None:
        return load_forces(self.folder(case))

    def base(self, case) -> dict:
        """The row every table starts from: status, reason, cost and the case's meta."""
        s = self.summary(case)
        status = s.get("status", "missing")
        reason = s.get("reason")
        # a long case run elsewhere (a GPU) counts when finished
        if case.meta.get("skip") and not self.ok(case):
            status, reason = "not run", case.meta["skip"]
            try:   # an earlier attempt left in the case folder, e.g. at a larger time step
                earlier = json.loads((self.folder(case) / "summary.json").read_text())
                reason += (f"; an earlier attempt at dt = {earlier.get('dt_s', 0):.3g} s ended "
                           f"{earlier.get('status')}: {earlier.get('reason')}")
            except (OSError, ValueError):
                pass
        wall_s, partial = run_wall_time(s)
        return {"case": case.name, "status": status, "reason": reason,
                "wall_time_s": wall_s, "wall_time_partial": partial, "particles": s.get("particles"),
                "steps": s.get("steps"),
                "arch": s.get("arch"), "particle_steps_per_second": s.get("particle_steps_per_second"),
                "active_terms": s.get("active_terms"), **case.meta}

    def coefficients(self, case, keys=("cd", "cd_pressure", "cd_viscous", "st", "st_uncertainty",
                                       "cl_amplitude", "cl_amplitude_band", "average_from_s",
                                       "average_to_s")) -> dict:
        """:meth:`base` plus the summary's coefficients when the case finished."""
        row = self.base(case)
        if self.ok(case):
            row.update({k: self.summary(case).get(k) for k in keys})
        return row

    def add_steady_wake_length(self, row, case) -> None:
        """row["wake_length"]: L/D for a finished case below the shedding Re whose wake stayed
        steady; other rows get no key. The run's own mean over its averaging window where its
        summary has one (``wake_length_samples``: taichi_sph_apps.wake_sampler), else one
        snapshot's, the final state's (runs from before 2026-12-24; such a value scatters by a few
        per cent between snapshots); ``row["wake_length_from"]`` says which."""
        from .validation_cases import SHEDDING_RE
        if not self.ok(case):
            return
        summary = self.summary(case)
        re_ = case.meta["re"] if "re" in case.meta else case.resolved().reynolds
        if re_ >= SHEDDING_RE or summary.get("st") is not None:
            return
        row["wake_length"], row["wake_length_from"] = run_wake_length(summary, lambda: self.state(case),
                                                                      case.resolved())
