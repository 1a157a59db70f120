"""Evaluate the validation cases against their references and write report.md, validation.json and plots.

Every number in the report is read from the case outputs (summary.json, forces.csv,
final_state.npz) written by the runs of :mod:`taichi_sph_apps.validation_cases`; the references
come from :mod:`taichi_sph_apps.references`, each with its source and confinement.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np

from taichi_sph.diagnostics import strouhal

from . import references as ref
from .analytic import observed_order, poiseuille_error, richardson, taylor_green_error, wake_length
from .machine import machine_description
from .outputs import write_atomic, write_json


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


def _rel(value, reference):
    if value is None or reference is None:
        return None
    return (value - reference) / reference


def _pct(x, digits=1):
    return "–" if x is None else f"{100 * x:+.{digits}f} %"


def _abs_pct(x, digits=1):
    return "–" if x is None else f"{100 * x:.{digits}f} %"


def _num(x, fmt="{:.3f}"):
    return "–" if x is None else fmt.format(x)


def _load_state(folder: Path) -> dict | None:
    try:
        with np.load(folder / "final_state.npz") as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError):
        return None


def _load_forces(folder: Path) -> dict | None:
    try:
        table = np.loadtxt(folder / "forces.csv", delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError):
        return None
    return {"time": table[:, 0], "cd": table[:, 3], "cl": table[:, 4]}


def window_statistics(forces: dict, start_s: float, l_ref: float, u_ref: float, shedding: bool) -> dict:
    """How the statistical error of mean C_D (and St) shrinks with the averaging window T.

    The record after ``start_s`` is cut into non-overlapping windows of length T; the error at T is
    the standard deviation of the window means (of St from each window) relative to the mean.
    Windows need at least 3 samples of the statistic to count."""
    t, cd, cl = forces["time"], forces["cd"], forces["cl"]
    sel = t >= start_s
    t, cd, cl = t[sel], cd[sel], cl[sel]
    if len(t) < 100:
        return {"windows": []}
    span = t[-1] - t[0]
    rows = []
    for length in (0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0):
        count = int(span // length)
        if count < 3:
            continue
        means, sts = [], []
        for k in range(count):
            w = (t >= t[0] + k * length) & (t < t[0] + (k + 1) * length)
            means.append(float(np.mean(cd[w])))
            if shedding:
                st, _, _ = strouhal(t[w], cl[w], l_ref, u_ref, min_periods=2.0)
                if st is not None:
                    sts.append(st)
        row = {"window_s": length, "count": count,
               "cd_rel_error": float(np.std(means, ddof=1) / abs(np.mean(means)))}
        if shedding and len(sts) >= 3:
            row["st_rel_error"] = float(np.std(sts, ddof=1) / np.mean(sts))
        rows.append(row)

    def needed(key):
        """(shortest window with a spread <= 1 %, or an extrapolation e ~ T^-k from the two
        longest windows; whether it was extrapolated)."""
        pts = [(r["window_s"], r[key]) for r in rows if r.get(key)]
        below = [w for w, e in pts if e <= 0.01]
        if below:
            return min(below), False
        if len(pts) >= 2:
            (w1, e1), (w2, e2) = pts[-2], pts[-1]
            if e2 < e1:
                k = math.log(e1 / e2) / math.log(w2 / w1)
                return float(w2 * (e2 / 0.01) ** (1.0 / k)), True
        return None, False

    cd_needed, cd_extrapolated = needed("cd_rel_error")
    st_needed, st_extrapolated = needed("st_rel_error") if shedding else (None, False)
    return {"windows": rows, "start_s": float(start_s), "record_s": float(span),
            "window_for_1pct_cd_s": cd_needed, "cd_extrapolated": cd_extrapolated,
            "window_for_1pct_st_s": st_needed, "st_extrapolated": st_extrapolated}


class CaseOutputs:
    """The runner's summaries and the case folders OUT/cases/NAME, as the evaluators read them.

    A case the runner did not hand over (``--report-only`` reuses finished cases only) is looked
    up in its folder: a summary of the same scene that ended diverged or failed counts with its
    status and reason; otherwise the case is pending (running now) or missing (not started)."""

    def __init__(self, results: dict, out: Path):
        self.results = results
        self.out = out
        self._disk: dict[str, dict] = {}

    def folder(self, case) -> Path:
        return self.out / "cases" / case.name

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
            same = _canonical(scene_from_dict(s.get("scene") or {}).to_dict()) == _canonical(case.resolved().to_dict())
        except (OSError, ValueError, SceneError):
            s, same = {}, False
        if same and s.get("status") not in (None, "ok"):
            return s
        pid = _running_elsewhere(self.folder(case)) if self.folder(case).exists() else None
        if pid:
            return {"status": "pending", "reason": f"running now, process {pid}"}
        return {"status": "missing", "reason": "no output yet: not started, or its output is for another scene"}

    def ok(self, case) -> bool:
        return self.summary(case).get("status") == "ok"

    def state(self, case) -> dict | None:
        return _load_state(self.folder(case))

    def base(self, case) -> dict:
        """The row every table starts from: status, reason, cost and the case's meta."""
        s = self.summary(case)
        status = s.get("status", "missing")
        reason = s.get("reason")
        if case.meta.get("skip") and not self.ok(case):   # a long case run elsewhere (a GPU) counts when finished
            status, reason = "not run", case.meta["skip"]
            try:   # an earlier attempt left in the case folder, e.g. at a larger time step
                earlier = json.loads((self.folder(case) / "summary.json").read_text())
                reason += (f"; an earlier attempt at dt = {earlier.get('dt_s', 0):.3g} s ended "
                           f"{earlier.get('status')}: {earlier.get('reason')}")
            except (OSError, ValueError):
                pass
        return {"case": case.name, "status": status, "reason": reason,
                "wall_time_s": s.get("wall_time_s"), "particles": s.get("particles"), "steps": s.get("steps"),
                "arch": s.get("arch"), "particle_steps_per_second": s.get("particle_steps_per_second"),
                "active_terms": s.get("active_terms"), **case.meta}

    def coefficients(self, case, keys=("cd", "cd_pressure", "cd_viscous", "st", "cl_amplitude")) -> dict:
        """:meth:`base` plus the summary's coefficients when the case finished."""
        row = self.base(case)
        if self.ok(case):
            row.update({k: self.summary(case).get(k) for k in keys})
        return row

    def add_steady_wake_length(self, row, case) -> None:
        """row["wake_length"]: L/D from the final state, for a finished case below the shedding Re
        whose wake stayed steady (a snapshot says nothing of a shedding wake); other rows get no key."""
        from taichi_sph_apps.validation_cases import SHEDDING_RE
        if not self.ok(case):
            return
        re_ = case.meta["re"] if "re" in case.meta else case.resolved().reynolds
        if re_ >= SHEDDING_RE or self.summary(case).get("st") is not None:
            return
        state = self.state(case)
        row["wake_length"] = wake_length(state, case.resolved()) if state else None


def _range_error(value, lo, hi):
    """0 inside [lo, hi], else the relative distance to the nearer end."""
    if value is None:
        return None
    return 0.0 if lo <= value <= hi else _rel(value, lo if value < lo else hi)


def _group(cases) -> dict[str, list]:
    by_group: dict[str, list] = {}
    for case in cases:
        by_group.setdefault(case.group, []).append(case)
    return by_group


def _paper_table(cases, io: CaseOutputs) -> list[dict]:
    rows = []
    for case in cases:
        re_ = case.meta["re"]
        row = io.coefficients(case, ("cd", "cd_pressure", "cd_viscous", "st", "cl_amplitude", "cl_rms"))
        row.update({"paper_cd": ref.PAPER_SPH_CD.get(re_), "experiment_cd": ref.PAPER_QUOTED_EXPERIMENT_CD.get(re_),
                    "paper_st": ref.PAPER_SPH_ST.get(re_), "experiment_st": ref.PAPER_QUOTED_EXPERIMENT_ST.get(re_),
                    "freeslip_cd": ref.CHANNEL_FREESLIP[re_]["cd"], "freeslip_st": ref.CHANNEL_FREESLIP[re_].get("st")})
        row["err_cd_paper"] = _rel(row.get("cd"), row["paper_cd"])
        row["err_cd_experiment"] = _rel(row.get("cd"), row["experiment_cd"])
        row["err_st_paper"] = _rel(row.get("st"), row["paper_st"])
        row["err_st_experiment"] = _rel(row.get("st"), row["experiment_st"])
        rows.append(row)
    return rows


def _channel_row(case, io: CaseOutputs) -> dict:
    """One free-slip-channel run (a ladder level, an ablation case) against the OpenFOAM reference."""
    reference = ref.CHANNEL_FREESLIP[case.meta["re"]]
    row = io.coefficients(case)
    io.add_steady_wake_length(row, case)
    row["err_cd"] = _rel(row.get("cd"), reference["cd"])
    row["err_st"] = _rel(row.get("st"), reference.get("st"))
    return row


def _ladder(cases, io: CaseOutputs) -> dict:
    """Resolution ladder(s) in the free-slip channel, by Re, coarse to fine, with Richardson extrapolation."""
    from taichi_sph_apps.validation_cases import SHEDDING_RE
    by_re: dict[int, list] = {}
    for case in cases:
        by_re.setdefault(case.meta["re"], []).append(case)
    blocks = {}
    for re_, group in sorted(by_re.items()):
        group.sort(key=lambda c: -c.meta["dp"])
        reference = ref.CHANNEL_FREESLIP[re_]
        levels = [_channel_row(case, io) for case in group]
        rich_cd = richardson([r.get("cd") for r in levels])
        rich_st = richardson([r.get("st") for r in levels]) if re_ >= SHEDDING_RE else None
        for r in levels:
            r["err_cd_vs_extrapolated"] = _rel(r.get("cd"), rich_cd["extrapolated"])
        blocks[re_] = {"levels": levels, "reference": reference, "richardson_cd": rich_cd,
                       "richardson_st": rich_st,
                       "err_extrapolated_cd": _rel(rich_cd["extrapolated"], reference["cd"]),
                       "err_extrapolated_st": _rel(rich_st["extrapolated"], reference.get("st")) if rich_st else None}
    return blocks


def _window_statistics(cases, io: CaseOutputs) -> dict:
    """Averaging-window statistics from the longest runs of the paper table (Re 20 and 100)."""
    from taichi_sph_apps.validation_cases import SHEDDING_RE
    stats = {}
    for case in cases:
        if case.meta["re"] not in (20, 100) or not io.ok(case):
            continue
        scene = case.resolved()
        forces = _load_forces(io.folder(case))
        ramp_end = (scene.start.damping_steps + scene.start.ramp_steps) * scene.time_step
        start = ramp_end + 0.25 * (scene.t_end - ramp_end)
        if forces is not None:
            stats[case.meta["re"]] = window_statistics(forces, start, scene.l_ref, scene.u_ref,
                                                       case.meta["re"] >= SHEDDING_RE)
    return stats


def _unbounded_row(case, io: CaseOutputs) -> dict:
    """One wide-domain run against the unbounded-cylinder references (C_D range, Williamson St, L/D)."""
    from taichi_sph_apps.validation_cases import SHEDDING_RE
    re_ = case.meta["re"]
    row = io.coefficients(case)
    io.add_steady_wake_length(row, case)
    lo, hi = ref.UNBOUNDED_CD_RANGE[re_]
    row["cd_range"] = [lo, hi]
    row["err_cd_range"] = _range_error(row.get("cd"), lo, hi)
    row["st_williamson"] = ref.williamson_st(re_) if re_ >= SHEDDING_RE else None
    row["err_st"] = _rel(row.get("st"), row["st_williamson"])
    if re_ in ref.UNBOUNDED_WAKE_LENGTH:
        row["wake_length_ref"] = list(ref.UNBOUNDED_WAKE_LENGTH[re_])
        row["err_wake"] = _rel(row.get("wake_length"), sum(ref.UNBOUNDED_WAKE_LENGTH[re_]) / 2)
    return row


def _analytic_levels(cases, measure, io: CaseOutputs) -> dict:
    """One variant of an analytic scene, coarse to fine: the error measure of each final state and
    the observed order of the L2 error against dp."""
    levels = []
    for case in cases:
        row = io.base(case)
        if io.ok(case):
            state = io.state(case)
            if state is not None:
                row.update(measure(state, case.resolved()))
        levels.append(row)
    levels.sort(key=lambda r: -r["dp"])
    return {"levels": levels, "order": observed_order([r["dp"] for r in levels], [r.get("l2_error") for r in levels])}


def _analytic(cases, measure, io: CaseOutputs) -> dict:
    """The paper scheme's analytic scenes, by viscosity-pair variant."""
    variants: dict[str, list] = {}
    for case in cases:
        variants.setdefault(case.meta["pairs"], []).append(case)
    return {pairs: _analytic_levels(group, measure, io) for pairs, group in variants.items()}


def evaluate(cases, results: dict, out: Path) -> dict:
    """All numbers of the report, from the case outputs."""
    by_group = _group(cases)
    io = CaseOutputs(results, out)
    data: dict = {}
    table_cases = by_group.get("paper_table", [])
    data["paper_table"] = _paper_table(table_cases, io)
    data["paper_table_dp"] = table_cases[0].resolved().dp if table_cases else None
    data["ladder"] = _ladder(by_group.get("ladder", []), io)
    data["window_statistics"] = _window_statistics(table_cases, io)
    data["unbounded"] = [_unbounded_row(case, io) for case in by_group.get("unbounded", [])]
    data["poiseuille"] = _analytic(by_group.get("poiseuille", []), poiseuille_error, io)
    data["taylor_green"] = _analytic(by_group.get("taylor_green", []), taylor_green_error, io)
    total = sum((results.get(c.name, {}).get("wall_time_s") or 0.0) for c in cases)
    data["cost"] = {"cases": len(cases), "finished": sum(1 for c in cases if io.ok(c)), "sum_wall_time_s": total}
    if any(g in by_group for g in ACCURATE_GROUPS):
        data["accurate"] = evaluate_accurate(by_group, io, data["ladder"])
    return data


# ---------------------------------------------------------------------------------------------
# The accurate scheme (scheme = "accurate", issue 6): its cases, the issue's targets, the ablation.

ACCURATE_GROUPS = ("accurate_ladder", "accurate_unbounded", "accurate_confinement", "ablation",
                   "poiseuille_accurate", "taylor_green_accurate", "schafer_turek")
# the issue's targets, as relative tolerances (equal_time_ratio: accurate error / paper error at equal wall time)
TARGETS = {"finest_vs_richardson": 0.03, "unbounded_cd": 0.03, "unbounded_st": 0.03, "unbounded_cl_amplitude": 0.10,
           "unbounded_wake_length": 0.05, "confinement_cd": 0.01, "equal_time_ratio": 1.0 / 3.0}
# what each ablation switch (meta["off"]) does, as set by apps/validation_cases.ABLATION
ABLATION_SWITCHES = {
    "viscosity": "artificial viscosity on all pairs instead of the Morris laminar viscosity",
    "walls": "Monaghan-Kajtar repulsive walls and body instead of Adami dummy particles",
    "delta": "no delta-SPH density diffusion",
    "shifting": "no particle shifting",
    "outlet": "fixed-pressure outlet (P = 0) instead of the non-reflecting one",
    "background_pressure": "background pressure P_b = 0",
}
ABLATION_TIE = 0.005   # |error| with and without an ingredient closer than 0.5 % points: no clear difference
EQUAL_TIME_METHOD = (
    "for each finished accurate-scheme run, the paper ladder's |error| of the same quantity at the same Re is "
    "interpolated at the accurate run's wall time, linearly in log |error| against log wall time (a straight "
    "line on the log-log plot) between the two paper runs whose wall times bracket it; the ratio is accurate "
    "|error| / interpolated paper |error|. A run outside the paper ladder's range of wall times is not compared "
    "(no extrapolation)")


def _target(error, tolerance, why=None) -> dict:
    """A pass/fail entry: pass is None where the error is not known (why says so where it matters)."""
    passed = None if error is None else abs(error) <= tolerance
    if why is not None:
        passed = False
    return {"error": error, "tolerance": tolerance, "pass": passed, "why": why}


def _finest_vs_richardson(block: dict) -> dict:
    """Whether the finest rung of a ladder is within TARGETS["finest_vs_richardson"] of its Richardson value."""
    levels = block["levels"]
    finest = levels[-1]
    out = {"d_over_dp": finest["d_over_dp"], "status": finest["status"], "reason": finest.get("reason")}
    for key, rich in (("cd", block["richardson_cd"]), ("st", block["richardson_st"])):
        if rich is None:
            continue
        tol = TARGETS["finest_vs_richardson"]
        if len(levels) < 3:
            out[key] = {"error": None, "pass": None, "tolerance": tol,
                        "why": f"this set has {len(levels)} levels; Richardson extrapolation needs three"}
        elif finest["status"] != "ok":
            out[key] = {"error": None, "pass": None, "tolerance": tol, "why": f"D/dp {finest['d_over_dp']:g} {finest['status']}"}
        elif rich["extrapolated"] is None:
            out[key] = {"error": None, "pass": None, "tolerance": tol, "why": rich["note"]}
        else:
            out[key] = _target(_rel(finest.get(key), rich["extrapolated"]), tol)
    return out


def _accurate_ladder(cases, io: CaseOutputs) -> dict:
    """The paper ladder's evaluation, plus the errors of the C_D split and of the C_L amplitude and
    the finest-rung-against-Richardson check."""
    blocks = _ladder(cases, io)
    for block in blocks.values():
        for r in block["levels"]:
            for key in ("cd_pressure", "cd_viscous", "cl_amplitude"):
                r[f"err_{key}"] = _rel(r.get(key), block["reference"].get(key))
        block["finest_vs_richardson"] = _finest_vs_richardson(block)
    return blocks


def _loglog_interpolate(points: list[tuple[float, float]], t: float):
    """(value at t, how): log e linear in log t between the two points (t_k, e_k) that bracket t;
    (None, why) outside their range or with fewer than two points."""
    if len(points) < 2:
        return None, f"{len(points)} paper run(s) with this error: nothing to interpolate"
    ts = [p[0] for p in points]
    if not ts[0] <= t <= ts[-1]:
        return None, f"outside the paper ladder's wall times ({ts[0]:.0f}-{ts[-1]:.0f} s)"
    k = min(max(int(np.searchsorted(ts, t)), 1), len(points) - 1)
    (t0, e0), (t1, e1) = points[k - 1], points[k]
    f = 0.0 if t1 == t0 else (math.log(t) - math.log(t0)) / (math.log(t1) - math.log(t0))
    return math.exp(math.log(e0) + f * (math.log(e1) - math.log(e0))), "interpolated"


def equal_time_comparison(paper_ladder: dict, accurate_ladder: dict) -> dict:
    """The accurate scheme's |error| over the paper scheme's at equal wall time (EQUAL_TIME_METHOD):
    C_D at every ladder Re, St where the wake sheds."""
    rows = []
    for re_, block in accurate_ladder.items():
        paper = paper_ladder.get(re_)
        if paper is None:
            continue
        for key, label in (("err_cd", "C_D"), ("err_st", "St")):
            if key == "err_st" and block["richardson_st"] is None:
                continue
            points = sorted((r["wall_time_s"], abs(r[key])) for r in paper["levels"] if r.get(key) and r.get("wall_time_s"))
            for r in block["levels"]:
                if r.get(key) is None or not r.get("wall_time_s"):
                    continue
                paper_err, how = _loglog_interpolate(points, r["wall_time_s"])
                ratio = abs(r[key]) / paper_err if paper_err else None
                rows.append({"re": re_, "quantity": label, "d_over_dp": r["d_over_dp"], "wall_time_s": r["wall_time_s"],
                             "accurate_error": abs(r[key]), "paper_error_at_equal_time": paper_err, "how": how,
                             "ratio": ratio, "pass": None if ratio is None else ratio <= TARGETS["equal_time_ratio"]})
    ratios = sorted(r["ratio"] for r in rows if r["ratio"] is not None)
    return {"rows": rows, "method": EQUAL_TIME_METHOD, "target": TARGETS["equal_time_ratio"], "compared": len(ratios),
            "within_target": sum(1 for x in ratios if x <= TARGETS["equal_time_ratio"]),
            "min_ratio": ratios[0] if ratios else None, "max_ratio": ratios[-1] if ratios else None,
            "median_ratio": float(np.median(ratios)) if ratios else None}


def _accurate_unbounded_row(case, io: CaseOutputs) -> dict:
    """The wide-domain row of :func:`_unbounded_row`, plus the C_L amplitude at Re 100 and the issue's
    targets. Ranges count with their nearer end (0 inside); the C_L amplitude against 0.33, the
    middle of 0.32-0.34, as the issue states its target."""
    row = _unbounded_row(case, io)
    targets = {"cd": _target(row["err_cd_range"], TARGETS["unbounded_cd"])}
    if row["st_williamson"] is not None:
        targets["st"] = _target(row["err_st"], TARGETS["unbounded_st"])
    if row["re"] == 100:
        lo, hi = ref.UNBOUNDED_CL_AMPLITUDE_RE100
        row["cl_amplitude_ref"] = [lo, hi]
        row["err_cl_amplitude"] = _rel(row.get("cl_amplitude"), 0.5 * (lo + hi))
        targets["cl_amplitude"] = _target(row["err_cl_amplitude"], TARGETS["unbounded_cl_amplitude"])
    if "wake_length_ref" in row:
        row["err_wake_range"] = _range_error(row.get("wake_length"), *row["wake_length_ref"])
        sheds = row.get("st") is not None
        targets["wake_length"] = _target(row["err_wake_range"], TARGETS["unbounded_wake_length"],
                                         f"the wake sheds (St {row['st']:.3f}) where it should be steady" if sheds else None)
    row["targets"] = targets
    return row


def _confinement(cases, wide_rows: list[dict], io: CaseOutputs) -> dict | None:
    """C_D at each side-wall spacing (the confinement cases and the wide domain of the same Re) and
    its change against the wide domain (40 D)."""
    if not cases:
        return None
    res = {c.meta["re"] for c in cases}
    rows = [_unbounded_row(c, io) for c in cases] + [dict(r) for r in wide_rows if r["re"] in res]
    rows.sort(key=lambda r: r["width_d"])
    wide = next((r for r in rows if r["width_d"] == 40.0), None)
    for r in rows:
        r["blockage"] = 1.0 / r["width_d"]
        r["change_cd_vs_40d"] = _rel(r.get("cd"), wide.get("cd")) if wide else None
    widest = rows[-1]
    change = widest["change_cd_vs_40d"] if widest is not wide else None
    return {"re": sorted(res), "rows": rows, "widest_d": widest["width_d"], "change_cd_40d_to_widest": change,
            "target": _target(change, TARGETS["confinement_cd"])}


ABLATION_PHRASES = {"helps": "it helps {}", "does not help": "it does not help {} (the error is smaller without it)",
                    "no clear difference": "it makes no clear difference to {}"}
ABLATION_QUANTITIES = (("cd", "C_D", "err_cd"), ("st", "St", "err_st"), ("cl_amplitude", "C_L amplitude", "err_cl_amplitude"))


def _ablation_effect(label: str, on, off) -> tuple[str, str]:
    """(verdict, text) for one quantity's |error| with the ingredient (on) and without it (off)."""
    diff = abs(off) - abs(on)
    verdict = "helps" if diff > ABLATION_TIE else "does not help" if diff < -ABLATION_TIE else "no clear difference"
    return verdict, f"{label} error {_pct(on)} with it, {_pct(off)} without ({verdict})"


def ablation_verdict(row: dict, baseline: dict | None) -> dict:
    """Whether an ingredient helped, per quantity, from the errors with it (baseline) and without it (row)."""
    name = f"`{row['off']}` off ({row['switch']})"
    verdict = {"helps": [], "does not help": [], "no clear difference": [], "sentence": None}
    if baseline is None or baseline["status"] != "ok":
        status = "missing" if baseline is None else baseline["status"]
        verdict["sentence"] = f"{name}: the baseline is {status}, so there is nothing to compare with yet."
        return verdict
    if row["status"] != "ok":
        why = f" ({row['reason']})" if row.get("reason") else ""
        if row["status"] in ("pending", "missing", "not run"):
            verdict["sentence"] = f"{name}: {row['status']}{why}."
        else:
            verdict["helps"].append("stability")
            verdict["sentence"] = (f"{name}: the run {row['status']}{why}, where the baseline finished: "
                                   "the ingredient is needed for the run to finish.")
        return verdict
    parts = []
    for key, label, err in ABLATION_QUANTITIES:
        on, off = baseline.get(err), row.get(err)
        if key == "st" and baseline.get("st") is not None and row.get("st") is None:
            verdict["helps"].append(label)
            parts.append(f"the wake sheds with it (St {baseline['st']:.4f}) and not without it")
        elif key == "st" and baseline.get("st") is None and row.get("st") is not None:
            verdict["does not help"].append(label)
            parts.append(f"the wake sheds without it (St {row['st']:.4f}) and not with it")
        elif on is not None and off is not None:
            v, text = _ablation_effect(label, on, off)
            verdict[v].append(label)
            parts.append(text)
    summary = "; ".join(phrase.format(", ".join(verdict[v])) for v, phrase in ABLATION_PHRASES.items() if verdict[v])
    cost = f"wall time {_num(baseline.get('wall_time_s'), '{:.0f}')} s with it, {_num(row.get('wall_time_s'), '{:.0f}')} s without"
    verdict["sentence"] = f"{name}: " + "; ".join(parts + [cost]) + (f". In short: {summary}." if summary else ".")
    return verdict


def _ablation(cases, accurate_ladder: dict, io: CaseOutputs) -> dict | None:
    """Each ingredient off in turn against the baseline: the accurate ladder's level of the same Re and dp."""
    if not cases:
        return None
    re_, dp = cases[0].meta["re"], cases[0].meta["dp"]
    levels = accurate_ladder.get(re_, {}).get("levels", [])
    baseline = next((r for r in levels if abs(r["dp"] - dp) < 1e-12), None)
    rows = []
    for case in cases:
        row = _channel_row(case, io)
        row["err_cl_amplitude"] = _rel(row.get("cl_amplitude"), ref.CHANNEL_FREESLIP[re_].get("cl_amplitude"))
        row["switch"] = ABLATION_SWITCHES.get(row["off"], row["off"])
        for key in ("cd", "st", "cl_amplitude", "wall_time_s"):
            row[f"change_{key}"] = _rel(row.get(key), baseline.get(key)) if baseline else None
        row["verdict"] = ablation_verdict(row, baseline)
        rows.append(row)
    return {"re": re_, "dp": dp, "d_over_dp": 0.25 / dp, "baseline": baseline, "rows": rows}


def _schafer_turek_row(case, io: CaseOutputs) -> dict:
    """Benchmark 2D-1: C_D, C_L (the mean lift) and the recirculation length L_a = (L/D) D behind the
    rear surface, against Schafer & Turek's values and ranges."""
    row = io.coefficients(case, ("cd", "cd_pressure", "cd_viscous", "cl_mean", "st"))
    row["cl"] = row.pop("cl_mean", None)
    io.add_steady_wake_length(row, case)
    wl = row.get("wake_length")
    row["recirculation_length_m"] = None if wl is None else wl * case.resolved().body.diameter
    for key, (value, lo, hi) in ref.SCHAFER_TUREK_2D1.items():
        row[f"{key}_ref"] = [value, lo, hi]
        row[f"err_{key}"] = _rel(row.get(key), value)
        row[f"in_range_{key}"] = None if row.get(key) is None else bool(lo <= row[key] <= hi)
    return row


def evaluate_accurate(by_group: dict, io: CaseOutputs, paper_ladder: dict) -> dict:
    """The accurate scheme's numbers: whatever groups of ACCURATE_GROUPS the case list holds."""
    ladder = _accurate_ladder(by_group.get("accurate_ladder", []), io)
    unbounded = [_accurate_unbounded_row(c, io) for c in by_group.get("accurate_unbounded", [])]
    return {"targets": TARGETS, "ladder": ladder, "equal_time": equal_time_comparison(paper_ladder, ladder),
            "unbounded": unbounded,
            "confinement": _confinement(by_group.get("accurate_confinement", []), unbounded, io),
            "ablation": _ablation(by_group.get("ablation", []), ladder, io),
            "poiseuille": _analytic_levels(by_group.get("poiseuille_accurate", []), poiseuille_error, io),
            "taylor_green": _analytic_levels(by_group.get("taylor_green_accurate", []), taylor_green_error, io),
            "schafer_turek": [_schafer_turek_row(c, io) for c in by_group.get("schafer_turek", [])]}


def make_plots(data: dict, out: Path, machine: str) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for re_, block in data["ladder"].items():
        pts = [(r["wall_time_s"], abs(r["err_cd"]), r["d_over_dp"]) for r in block["levels"]
               if r.get("err_cd") is not None and r.get("wall_time_s")]
        if pts:
            t, e, n = zip(*pts)
            axes[0].loglog(t, e, "o-", label=f"C_D, Re {re_}")
            for ti_, ei, ni in pts:
                axes[0].annotate(f"D/dp={ni:g}", (ti_, ei), fontsize=7, xytext=(3, 3), textcoords="offset points")
        pts = [(r["wall_time_s"], abs(r["err_st"])) for r in block["levels"]
               if r.get("err_st") is not None and r.get("wall_time_s")]
        if pts:
            t, e = zip(*pts)
            axes[0].loglog(t, e, "s--", label=f"St, Re {re_}")
    axes[0].set_xlabel("wall-clock time of the run [s]")
    axes[0].set_ylabel("|relative error| vs OpenFOAM (free-slip channel)")
    axes[0].set_title("Paper scheme: error against run time")
    axes[0].grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    for group, marker in (("poiseuille", "o"), ("taylor_green", "s")):
        for pairs, block in data.get(group, {}).items():
            pts = [(r["wall_time_s"], r["l2_error"]) for r in block["levels"] if r.get("l2_error") and r.get("wall_time_s")]
            if pts:
                t, e = zip(*pts)
                axes[1].loglog(t, e, marker + "-", label=f"{group}, viscosity on {pairs} pairs")
    axes[1].set_xlabel("wall-clock time of the run [s]")
    axes[1].set_ylabel("relative L2 velocity error")
    axes[1].set_title("Analytic scenes: error against run time")
    axes[1].grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=8)
    fig.suptitle(f"taichi_sph validation, {machine}", fontsize=8)
    fig.tight_layout()
    path = out / "error_vs_runtime.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path.name)

    fig, ax = plt.subplots(figsize=(6, 4))
    for re_, stats in data["window_statistics"].items():
        rows = stats["windows"]
        if rows:
            ax.loglog([r["window_s"] for r in rows], [r["cd_rel_error"] for r in rows], "o-", label=f"mean C_D, Re {re_}")
            st_rows = [r for r in rows if r.get("st_rel_error")]
            if st_rows:
                ax.loglog([r["window_s"] for r in st_rows], [r["st_rel_error"] for r in st_rows], "s--", label=f"St, Re {re_}")
    ax.axhline(0.01, color="k", lw=0.8, ls=":")
    ax.set_xlabel("averaging window T [s]  (D/U = 0.25 s)")
    ax.set_ylabel("relative statistical error (spread of window values)")
    ax.set_title("Statistical error against the averaging window (paper table runs)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "averaging_window.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path.name)
    schemes = _plot_schemes(data, out, machine, plt)
    if schemes:
        written.append(schemes)
    return written


def _plot_schemes(data: dict, out: Path, machine: str, plt) -> str | None:
    """|error| of C_D (every ladder Re) and of St (shedding Re) against wall time, both schemes."""
    acc = data.get("accurate")
    if not acc or not any(r.get("wall_time_s") and r.get("err_cd") is not None
                          for b in acc["ladder"].values() for r in b["levels"]):
        return None
    res = sorted(set(data["ladder"]) | set(acc["ladder"]))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = (("paper", data["ladder"], {"marker": "o", "ls": "-"}),
              ("accurate", acc["ladder"], {"marker": "s", "ls": "--", "mfc": "none"}))
    for scheme, ladder, style in styles:
        for re_, block in ladder.items():
            for ax, key, label in ((axes[0], "err_cd", "C_D"), (axes[1], "err_st", "St")):
                pts = [(r["wall_time_s"], abs(r[key]), r["d_over_dp"]) for r in block["levels"]
                       if r.get(key) and r.get("wall_time_s")]
                if not pts:
                    continue
                t, e, n = zip(*pts)
                ax.loglog(t, e, color=f"C{res.index(re_)}", label=f"{scheme} scheme, {label} at Re {re_}", **style)
                for ti_, ei, ni in pts:
                    ax.annotate(f"{ni:g}", (ti_, ei), fontsize=7, xytext=(3, 3), textcoords="offset points")
    for ax, label in ((axes[0], "C_D"), (axes[1], "St")):
        ax.set_xlabel("wall-clock time of the run [s]")
        ax.set_ylabel(f"|relative error| of {label} vs OpenFOAM (free-slip channel)")
        ax.set_title(f"{label}: paper (filled, solid) and accurate (open, dashed) scheme; labels D/dp", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        if ax.has_data():
            ax.legend(fontsize=7)
    fig.suptitle(f"Error against run time, both schemes, on {machine}", fontsize=8)
    fig.tight_layout()
    path = out / "error_vs_runtime_schemes.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def _pass(target: dict | None) -> str:
    if not target or target.get("pass") is None:
        return "–"
    return "pass" if target["pass"] else "miss"


def _wall(r: dict) -> str:
    return _num(r.get("wall_time_s"), "{:.0f}")


def _richardson_lines(block: dict) -> list[str]:
    """The Richardson extrapolation of a ladder block (C_D, and St where the wake sheds)."""
    rc = block["richardson_cd"]
    lines = [f"Richardson C_D: order {_num(rc['order'], '{:.2f}')}, extrapolated {_num(rc['extrapolated'], '{:.4f}')} "
             f"({_pct(block['err_extrapolated_cd'])} from the reference)" + (f"; {rc['note']}" if rc["note"] else "") + "."]
    if block["richardson_st"]:
        rs = block["richardson_st"]
        lines.append(f"Richardson St: order {_num(rs['order'], '{:.2f}')}, extrapolated {_num(rs['extrapolated'], '{:.4f}')} "
                     f"({_pct(block['err_extrapolated_st'])} from the reference)" + (f"; {rs['note']}" if rs["note"] else "") + ".")
    return lines


def _render_accurate_ladder(acc: dict) -> list[str]:
    L = ["### 6.1 Resolution ladder in the free-slip channel", "",
         f"The paper ladder's channel, start and reference ({ref.CHANNEL_FREESLIP_SOURCE}); C_D split into its pressure "
         "and viscous parts, each against the reference's split; C_L amplitude against the reference at Re 100. "
         f"Target: the finest rung within {100 * TARGETS['finest_vs_richardson']:.0f} % of the Richardson value.", ""]
    if not acc["ladder"]:
        return L + ["No accurate-scheme ladder cases in this set.", ""]
    for re_, block in acc["ladder"].items():
        rf = block["reference"]
        L += [f"#### Re {re_} (reference C_D {rf['cd']} = {rf['cd_pressure']} + {rf['cd_viscous']}"
              + (f", St {rf['st']}, C_L amplitude {rf['cl_amplitude']}" if rf.get("st") else "") + ")", "",
              "| D/dp | particles | steps | wall s | C_D | err | C_D pressure | err | C_D viscous | err | err vs Richardson | St | err | C_L amplitude | err | L/D | status |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in block["levels"]:
            L.append(f"| {r['d_over_dp']:g} | {_num(r['particles'], '{:d}')} | {_num(r['steps'], '{:d}')} | {_wall(r)} | "
                     f"{_num(r.get('cd'), '{:.4f}')} | {_pct(r['err_cd'])} | {_num(r.get('cd_pressure'))} | {_pct(r['err_cd_pressure'])} | "
                     f"{_num(r.get('cd_viscous'))} | {_pct(r['err_cd_viscous'])} | {_pct(r['err_cd_vs_extrapolated'])} | "
                     f"{_num(r.get('st'), '{:.4f}')} | {_pct(r['err_st'])} | {_num(r.get('cl_amplitude'))} | "
                     f"{_pct(r['err_cl_amplitude'])} | {_num(r.get('wake_length'), '{:.2f}')} | {r['status']} |")
        L += [""] + _richardson_lines(block)
        unfinished = [f"D/dp {r['d_over_dp']:g} {r['status']}" for r in block["levels"] if r["status"] != "ok"]
        if unfinished:
            L.append(f"Unfinished levels: {', '.join(unfinished)} (reasons in 6.8).")
        fv = block["finest_vs_richardson"]
        for key, label in (("cd", "C_D"), ("st", "St")):
            if key in fv:
                t = fv[key]
                L.append(f"Finest rung (D/dp {fv['d_over_dp']:g}) {label} against the Richardson value: "
                         + (f"{_pct(t['error'], 2)}, {_pass(t)} (target ±{100 * t['tolerance']:.0f} %)."
                            if t["error"] is not None else f"not checked: {t['why']}."))
        L.append("")
    return L


def _render_equal_time(acc: dict, plots: list[str]) -> list[str]:
    et = acc["equal_time"]
    L = ["### 6.2 Error against run time, both schemes", ""]
    if "error_vs_runtime_schemes.png" in plots:
        L += ["![error against run time, both schemes](error_vs_runtime_schemes.png)", ""]
    L += ["Wall times are those of the validation runs on the machine named above (cases run side by side).", "",
          "| Re | quantity | accurate D/dp | wall s | accurate abs(error) | paper abs(error) at that wall time | ratio | target ≤ 1/3 |",
          "|---|---|---|---|---|---|---|---|"]
    for r in et["rows"]:
        paper = _abs_pct(r["paper_error_at_equal_time"]) if r["paper_error_at_equal_time"] is not None else r["how"]
        L.append(f"| {r['re']} | {r['quantity']} | {r['d_over_dp']:g} | {_wall(r)} | {_abs_pct(r['accurate_error'])} | {paper} | "
                 f"{_num(r['ratio'], '{:.2f}')} | {_pass({'pass': r['pass']})} |")
    L.append("")
    if et["compared"]:
        L.append(f"At equal wall time the accurate scheme's error is {et['min_ratio']:.2f} to {et['max_ratio']:.2f} times the "
                 f"paper scheme's (median {et['median_ratio']:.2f}) over {et['compared']} comparison(s); "
                 f"{et['within_target']} of {et['compared']} meet the target of at most one third.")
    else:
        L.append("No comparison at equal wall time yet: no finished accurate-scheme ladder run lies within the paper "
                 "ladder's range of wall times.")
    L += ["", f"How: {et['method']}.", ""]
    return L


def _render_accurate_unbounded(acc: dict) -> list[str]:
    L = ["### 6.3 Wide domain against unbounded references", "",
         f"The wide domain of section 4 (side walls 40 D apart); references: {ref.UNBOUNDED_SOURCE}; C_L amplitude at Re 100 "
         f"{ref.UNBOUNDED_CL_AMPLITUDE_RE100[0]}-{ref.UNBOUNDED_CL_AMPLITUDE_RE100[1]} (Park et al. 1998). Targets: C_D within "
         f"{100 * TARGETS['unbounded_cd']:.0f} % and L/D within {100 * TARGETS['unbounded_wake_length']:.0f} % of the range "
         f"(error to its nearer end, 0 inside), St within {100 * TARGETS['unbounded_st']:.0f} % of the Williamson fit, "
         f"C_L amplitude within {100 * TARGETS['unbounded_cl_amplitude']:.0f} % of 0.33.", ""]
    if not acc["unbounded"]:
        return L + ["No accurate-scheme wide-domain cases in this set.", ""]
    L += ["| Re | D/dp | C_D | unbounded C_D | err | C_D target | St | Williamson | err | St target | C_L amplitude | ref | err vs 0.33 | C_L target | L/D | ref L/D | err | L/D target | status | wall s |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in acc["unbounded"]:
        t, wl, cl = r["targets"], r.get("wake_length_ref"), r.get("cl_amplitude_ref")
        L.append(f"| {r['re']} | {r['d_over_dp']:g} | {_num(r.get('cd'))} | {r['cd_range'][0]}–{r['cd_range'][1]} | "
                 f"{_pct(r['err_cd_range'])} | {_pass(t.get('cd'))} | {_num(r.get('st'), '{:.4f}')} | "
                 f"{_num(r['st_williamson'], '{:.4f}')} | {_pct(r['err_st'])} | {_pass(t.get('st'))} | {_num(r.get('cl_amplitude'))} | "
                 f"{'–' if not cl else f'{cl[0]}–{cl[1]}'} | {_pct(r.get('err_cl_amplitude'))} | {_pass(t.get('cl_amplitude'))} | "
                 f"{_num(r.get('wake_length'), '{:.2f}')} | {'–' if not wl else f'{wl[0]}–{wl[1]}'} | {_pct(r.get('err_wake_range'))} | "
                 f"{_pass(t.get('wake_length'))} | {r['status']} | {_wall(r)} |")
    return L + [""]


def _render_confinement(acc: dict) -> list[str]:
    conf = acc["confinement"]
    if conf is None:
        return []
    L = ["### 6.4 Confinement", "",
         f"Re {', '.join(str(x) for x in conf['re'])} in the wide domain with its free-slip side walls moved; "
         "everything else as in 6.3.", "",
         "| side walls apart | blockage D/W | C_D | (pressure + viscous) | change vs 40 D | unbounded C_D | err | L/D | status | wall s |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for r in conf["rows"]:
        L.append(f"| {r['width_d']:g} D | {100 * r['blockage']:.2f} % | {_num(r.get('cd'), '{:.4f}')} | "
                 f"({_num(r.get('cd_pressure'))} + {_num(r.get('cd_viscous'))}) | {_pct(r['change_cd_vs_40d'], 2)} | "
                 f"{r['cd_range'][0]}–{r['cd_range'][1]} | {_pct(r['err_cd_range'])} | {_num(r.get('wake_length'), '{:.2f}')} | "
                 f"{r['status']} | {_wall(r)} |")
    t = conf["target"]
    L += ["", f"From 40 D to {conf['widest_d']:g} D apart C_D changes by "
          + (f"{_pct(t['error'], 2)}: {_pass(t)} (target: confinement moves C_D by less than "
             f"{100 * t['tolerance']:.0f} %)." if t["error"] is not None else "– (a case is not finished; see 6.8)."), ""]
    return L


def _render_ablation(acc: dict) -> list[str]:
    ab = acc["ablation"]
    if ab is None:
        return []
    base = ab["baseline"] or {}
    L = ["### 6.5 Ablation: each ingredient off in turn", "",
         f"Re {ab['re']} in the free-slip channel at D/dp = {ab['d_over_dp']:g}; the baseline is the ladder case "
         f"`{base.get('case', '–')}` (all ingredients on). Errors against {ref.CHANNEL_FREESLIP_SOURCE}; changes are relative "
         "to the baseline.", "",
         "| ingredient off | what the switch does | C_D | err | change | St | err | change | C_L amplitude | err | change | wall s | change | status |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    L.append(f"| (baseline) | all on | {_num(base.get('cd'), '{:.4f}')} | {_pct(base.get('err_cd'))} | – | "
             f"{_num(base.get('st'), '{:.4f}')} | {_pct(base.get('err_st'))} | – | {_num(base.get('cl_amplitude'))} | "
             f"{_pct(base.get('err_cl_amplitude'))} | – | {_wall(base)} | – | {base.get('status', 'missing')} |")
    for r in ab["rows"]:
        L.append(f"| {r['off']} | {r['switch']} | {_num(r.get('cd'), '{:.4f}')} | {_pct(r['err_cd'])} | {_pct(r['change_cd'])} | "
                 f"{_num(r.get('st'), '{:.4f}')} | {_pct(r['err_st'])} | {_pct(r['change_st'])} | {_num(r.get('cl_amplitude'))} | "
                 f"{_pct(r['err_cl_amplitude'])} | {_pct(r['change_cl_amplitude'])} | {_wall(r)} | {_pct(r['change_wall_time_s'], 0)} | "
                 f"{r['status']} |")
    L += ["", f"Whether each ingredient helps (|error| with it against without it; closer than "
          f"{100 * ABLATION_TIE:.1f} % points counts as no clear difference):", ""]
    L += [f"- {r['verdict']['sentence']}" for r in ab["rows"]]
    return L + [""]


def _paper_l2(block: dict, n: int) -> str:
    """The paper scheme's L2 errors at L/dp = n, by viscosity-pair variant."""
    vals = [f"{_pct(r.get('l2_error'), 2)} ({pairs})" for pairs, b in block.items() for r in b["levels"] if r["n"] == n]
    return ", ".join(vals) or "–"


def _render_accurate_analytic(data: dict) -> list[str]:
    acc = data["accurate"]
    L = []
    for group, title in (("poiseuille", "Plane Poiseuille flow from rest"), ("taylor_green", "Taylor–Green vortex")):
        block = acc[group]
        if not block["levels"]:
            continue
        L += [f"#### {title}, accurate scheme (same scenes and measures as section 3)", ""]
        terms = next((r["active_terms"] for r in block["levels"] if r.get("active_terms")), None)
        if terms:
            L += [f"Terms compiled for this scene: {', '.join(terms)}.", ""]
        if group == "poiseuille":
            L += ["| L/dp | particles | steps | wall s | u_centre | exact | L2 error | paper scheme L2 error |", "|---|---|---|---|---|---|---|---|"]
            L += [f"| {r['n']} | {_num(r['particles'], '{:d}')} | {_num(r['steps'], '{:d}')} | {_num(r['wall_time_s'], '{:.1f}')} | "
                  f"{_num(r.get('u_centre'), '{:.4f}')} | {_num(r.get('u_centre_exact'), '{:.4f}')} | {_pct(r.get('l2_error'), 2)} | "
                  f"{_paper_l2(data['poiseuille'], r['n'])} |" for r in block["levels"]]
        else:
            L += ["| L/dp | particles | steps | wall s | amplitude | exact | nu_eff / nu | L2 error | paper scheme L2 error |",
                  "|---|---|---|---|---|---|---|---|---|"]
            for r in block["levels"]:
                ratio = None if r.get("nu_effective") is None else r["nu_effective"] / r["nu"]
                L.append(f"| {r['n']} | {_num(r['particles'], '{:d}')} | {_num(r['steps'], '{:d}')} | {_num(r['wall_time_s'], '{:.1f}')} | "
                         f"{_num(r.get('amplitude'), '{:.4f}')} | {_num(r.get('amplitude_exact'), '{:.4f}')} | {_num(ratio, '{:.2f}')} | "
                         f"{_pct(r.get('l2_error'), 2)} | {_paper_l2(data['taylor_green'], r['n'])} |")
        paper = ", ".join(f"{pairs} pairs {_num(b['order'], '{:.2f}')}" for pairs, b in data[group].items())
        L += ["", f"Observed order of the L2 error against dp: accurate scheme {_num(block['order'], '{:.2f}')}"
              + (f"; paper scheme {paper}" if paper else "") + ".", ""]
    return (["### 6.6 Analytic scenes", ""] + L) if L else []


def _render_schafer_turek(acc: dict) -> list[str]:
    rows = acc["schafer_turek"]
    if not rows:
        return []
    st = ref.SCHAFER_TUREK_2D1
    L = ["### 6.7 Schäfer–Turek benchmark 2D-1", "",
         f"Reference: {ref.SCHAFER_TUREK_SOURCE}; value (range): C_D {st['cd'][0]} ({st['cd'][1]}–{st['cd'][2]}), "
         f"C_L {st['cl'][0]} ({st['cl'][1]}–{st['cl'][2]}), L_a {st['recirculation_length_m'][0]} m "
         f"({st['recirculation_length_m'][1]}–{st['recirculation_length_m'][2]}). C_L is the mean lift; L_a is the "
         "recirculation length behind the cylinder's rear surface, L/D of the steady wake (as in the tables above) times D.", "",
         "| scheme | D/dp | C_D | err | in range | C_L | err | in range | L_a [m] | err | in range | status | wall s |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    yes = {None: "–", True: "yes", False: "no"}
    for r in rows:
        L.append(f"| {r['scheme']} | {r['d_over_dp']:g} | {_num(r.get('cd'), '{:.4f}')} | {_pct(r['err_cd'])} | {yes[r['in_range_cd']]} | "
                 f"{_num(r.get('cl'), '{:.4f}')} | {_pct(r['err_cl'])} | {yes[r['in_range_cl']]} | "
                 f"{_num(r.get('recirculation_length_m'), '{:.4f}')} | {_pct(r['err_recirculation_length_m'])} | "
                 f"{yes[r['in_range_recirculation_length_m']]} | {r['status']} | {_wall(r)} |")
    return L + [""]


def _unfinished_lines(rows: list[dict]) -> list[str]:
    return [f"- `{r['case']}`: {r['status']}" + (f" ({r['reason']})" if r.get("reason") else "")
            for r in rows if r.get("status") != "ok"]


def render_accurate(data: dict, plots: list[str]) -> list[str]:
    """Section 6 of the report: the accurate scheme against the same references and the issue's targets."""
    acc = data["accurate"]
    L = ["## 6. The accurate scheme (`scheme = \"accurate\"`)", "",
         "Morris laminar viscosity, Adami dummy walls and body, delta-SPH density diffusion, Lind particle shifting, "
         "a non-reflecting outlet and a background pressure; each is switched off in turn in 6.5. Targets are the "
         "issue's; 'miss' marks a missed target, '–' one that cannot be checked yet.", ""]
    L += _render_accurate_ladder(acc) + _render_equal_time(acc, plots) + _render_accurate_unbounded(acc)
    L += _render_confinement(acc) + _render_ablation(acc) + _render_accurate_analytic(data) + _render_schafer_turek(acc)
    unfinished = _unfinished_lines(_accurate_rows(acc))
    if unfinished:
        L += ["### 6.8 Accurate-scheme cases that did not finish", ""] + unfinished + [""]
    return L


def _accurate_rows(acc: dict) -> list[dict]:
    """Every accurate-scheme case row once (the confinement table repeats the 40 D wide-domain row)."""
    rows = [r for b in acc["ladder"].values() for r in b["levels"]] + list(acc["unbounded"])
    if acc["confinement"]:
        rows += acc["confinement"]["rows"]
    if acc["ablation"]:
        rows += acc["ablation"]["rows"]
    rows += acc["poiseuille"]["levels"] + acc["taylor_green"]["levels"] + acc["schafer_turek"]
    seen, out = set(), []
    for r in rows:
        if r["case"] not in seen:
            seen.add(r["case"])
            out.append(r)
    return out


def _ladder_checks(acc: dict) -> list[tuple]:
    """(scheme, label, passed, text) of the finest-rung-against-Richardson targets."""
    checks = []
    for re_, block in acc["ladder"].items():
        fv = block["finest_vs_richardson"]
        for key, name in (("cd", "C_D"), ("st", "St")):
            if key in fv:
                checks.append(("Accurate scheme", f"ladder Re {re_} finest {name} vs Richardson", fv[key]["pass"],
                               f"D/dp {fv['d_over_dp']:g} is {_pct(fv[key]['error'], 2)} from the Richardson value (target ±3 %)"))
    for r in acc["equal_time"]["rows"]:
        checks.append(("Accurate scheme", f"equal-time ratio {r['quantity']} Re {r['re']} D/dp {r['d_over_dp']:g}", r["pass"],
                       f"|error| {_abs_pct(r['accurate_error'])} in {r['wall_time_s']:.0f} s is {_num(r['ratio'], '{:.2f}')} "
                       f"times the paper scheme's {_abs_pct(r['paper_error_at_equal_time'])} at the same wall time "
                       "(target at most 1/3)"))
    if not acc["equal_time"]["rows"]:
        checks.append(("Accurate scheme", "equal-time ratio", None, ""))
    return checks


def _wide_domain_checks(acc: dict) -> list[tuple]:
    """(scheme, label, passed, text) of the wide-domain and confinement targets."""
    names = {"cd": "C_D", "st": "St", "cl_amplitude": "C_L amplitude", "wake_length": "L/D"}
    errs = {"cd": "err_cd_range", "st": "err_st", "cl_amplitude": "err_cl_amplitude", "wake_length": "err_wake_range"}
    checks = []
    for r in acc["unbounded"]:
        for key, t in r["targets"].items():
            text = t["why"] or (f"{names[key]} is {_pct(r.get(errs[key]))} from the unbounded reference "
                                f"(target ±{100 * t['tolerance']:.0f} %)")
            checks.append(("Accurate scheme", f"wide domain Re {r['re']} {names[key]}", t["pass"], text))
    if acc["confinement"]:
        t = acc["confinement"]["target"]
        checks.append(("Accurate scheme", "confinement", t["pass"],
                       f"C_D moves {_pct(t['error'], 2)} from 40 D to {acc['confinement']['widest_d']:g} D apart (target < 1 %)"))
    return checks


def _schafer_turek_checks(acc: dict) -> list[tuple]:
    """(scheme, label, passed, text): each Schafer-Turek value inside the benchmark's range or not."""
    checks = []
    for r in acc["schafer_turek"]:
        for key, label in (("cd", "C_D"), ("cl", "C_L"), ("recirculation_length_m", "L_a")):
            value, lo, hi = r[f"{key}_ref"]
            checks.append((f"{r['scheme'].capitalize()} scheme", f"Schafer-Turek 2D-1 D/dp {r['d_over_dp']:g} {label}",
                           r[f"in_range_{key}"], f"{label} {_num(r.get(key), '{:.4g}')} is {_pct(r[f'err_{key}'])} "
                                                 f"from {value}, outside {lo}–{hi}"))
    return checks


def misses_accurate(acc: dict) -> list[str]:
    """The accurate scheme's missed targets, and those that cannot be checked yet, from the numbers."""
    out = _ladder_finest_lines(acc["ladder"], "Accurate scheme, free-slip channel")
    checks = _ladder_checks(acc) + _wide_domain_checks(acc) + _schafer_turek_checks(acc)
    out += [f"{scheme}, {label}: {text}." for scheme, label, passed, text in checks if passed is False]
    out += [f"Accurate scheme, ablation: {r['verdict']['sentence']}"
            for r in (acc["ablation"] or {}).get("rows", []) if r["verdict"]["does not help"]]
    unchecked = [label + ("" if scheme == "Accurate scheme" else f" ({scheme.lower()})")
                 for scheme, label, passed, _ in checks if passed is None]
    if unchecked:
        out.append(f"Section 6 targets that cannot be checked yet (a case not finished or not run, or no Richardson "
                   f"value; the tables say which): {'; '.join(unchecked)}.")
    return out


def render_report(data: dict, machine: str, revision: str, quick: bool, plots: list[str]) -> str:
    L = []
    add = L.append
    add(f"# taichi_sph validation report{' (quick set)' if quick else ''}")
    add("")
    add(f"Written by `taichi-sph validate{' --quick' if quick else ''}` from the runs it made; nothing is copied in by hand.")
    add(f"Machine: {machine}. Code revision: {revision}. Scheme: `paper` (Kia et al. 2012 as published).")
    if "accurate" in data:
        add("Sections 1–5 are the scheme `paper`; section 6 is the scheme `accurate`, against the same references "
            "and the targets of its issue (its missed targets are listed in section 5 too).")
    c = data["cost"]
    add(f"Cases: {c['finished']} of {c['cases']} finished; their wall-clock times add up to {c['sum_wall_time_s'] / 60:.1f} min "
        f"(the runner runs cases side by side, so each case's wall time is measured while sharing the machine).")
    add("")
    dp = data.get("paper_table_dp") or 0.02
    add(f"## 1. The paper's table (its channel: walls 10 D apart, no-slip, uniform inflow, dp = {dp:g} m, D/dp = {0.25 / dp:g})")
    add("")
    add("The paper compares with unbounded-cylinder experiments (Tritton 1959, Roshko 1954), which do not match its "
        "confinement: walls 10 D apart raise C_D by 12–15 % and St by about 7 % even when they are free-slip "
        f"(reference: {ref.CHANNEL_FREESLIP_SOURCE}). No published or mesh-converged solution exists for the paper's "
        "no-slip walls with a uniform inflow (boundary layers grow from the inlet, which raises C_D further), so the "
        "free-slip channel value is given beside it as the closest blockage-matched reference; the ladder in section 2 "
        "is run with free-slip walls so that it has an exact reference.")
    add("")
    add("| Re | C_D | (pressure + viscous) | paper SPH | err | experiment (paper) | err | free-slip channel ref | St | paper SPH | err | experiment (paper) | err | free-slip ref | status | wall s |")
    add("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in data["paper_table"]:
        add(f"| {r['re']} | {_num(r.get('cd'))} | ({_num(r.get('cd_pressure'))} + {_num(r.get('cd_viscous'))}) | "
            f"{_num(r['paper_cd'], '{:.2f}')} | {_pct(r['err_cd_paper'])} | {_num(r['experiment_cd'], '{:.2f}')} | "
            f"{_pct(r['err_cd_experiment'])} | {_num(r['freeslip_cd'])} | {_num(r.get('st'), '{:.4f}')} | "
            f"{_num(r['paper_st'])} | {_pct(r['err_st_paper'])} | {_num(r['experiment_st'])} | {_pct(r['err_st_experiment'])} | "
            f"{_num(r['freeslip_st'], '{:.4f}')} | {r['status']} | {_num(r['wall_time_s'], '{:.0f}')} |")
    add("")
    add("St is '–' where the lift shows no shedding peak (steady wake).")
    add("")
    add("## 2. Error against run time: resolution ladder in the free-slip channel")
    add("")
    add(f"Same channel with free-slip side walls, reference {ref.CHANNEL_FREESLIP_SOURCE}. Every level has the same "
        "physical start (1.5 s damping, 6 s inflow ramp). Richardson extrapolation uses the three levels (ratio 2).")
    add("")
    for re_, block in data["ladder"].items():
        add(f"### Re {re_} (reference C_D {block['reference']['cd']}" + (f", St {block['reference']['st']}" if block['reference'].get('st') else "")
            + (f", L/D {block['reference']['wake_length']}" if block['reference'].get('wake_length') else "") + ")")
        add("")
        add("| D/dp | particles | steps | wall s | C_D | err vs ref | err vs Richardson | St | err vs ref | L/D | status |")
        add("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in block["levels"]:
            add(f"| {r['d_over_dp']:g} | {_num(r['particles'], '{:d}')} | {_num(r['steps'], '{:d}')} | {_num(r['wall_time_s'], '{:.0f}')} | "
                f"{_num(r.get('cd'), '{:.4f}')} | {_pct(r['err_cd'])} | {_pct(r['err_cd_vs_extrapolated'])} | "
                f"{_num(r.get('st'), '{:.4f}')} | {_pct(r['err_st'])} | {_num(r.get('wake_length'), '{:.2f}')} | {r['status']} |")
        add("")
        L.extend(_richardson_lines(block))
        add("")
    if "error_vs_runtime.png" in plots:
        add("![error against run time](error_vs_runtime.png)")
        add("")
    add(f"### Statistical error against the averaging window (paper table runs, dp = {dp:g} m)")
    add("")
    for re_, stats in data["window_statistics"].items():
        if not stats["windows"]:
            continue
        add(f"Re {re_}: record of {stats['record_s']:.1f} s from t = {stats['start_s']:.1f} s, cut into windows of length T.")
        add("")
        add("| T [s] | windows | rel. spread of mean C_D | rel. spread of St |")
        add("|---|---|---|---|")
        for w in stats["windows"]:
            add(f"| {w['window_s']:g} | {w['count']} | {_pct(w['cd_rel_error'], 2)} | {_pct(w.get('st_rel_error'), 2)} |")
        add("")
        note = " (extrapolated as T^-k from the two longest windows)"
        add(f"Window for ±1 % on mean C_D: {_num(stats['window_for_1pct_cd_s'], '{:.2f}')} s"
            + (note if stats.get("cd_extrapolated") else "")
            + (f"; on St: {_num(stats['window_for_1pct_st_s'], '{:.1f}')} s" + (note if stats.get("st_extrapolated") else "")
               if re_ >= 60 else "") + ".")
        add("")
    if "averaging_window.png" in plots:
        add("![averaging window](averaging_window.png)")
        add("")
    add("## 3. Analytic scenes")
    add("")
    for group, title, note in (
            ("poiseuille", "Plane Poiseuille flow from rest (periodic in x, no-slip plates, body force)",
             "exact: the Fourier series of Morris, Fox & Zhu (1997); error = RMS of u_x - u_exact over the fluid / exact centre speed, at t_end"),
            ("taylor_green", "Taylor–Green vortex (fully periodic, no walls)",
             "exact: velocity decays as exp(-8 pi^2 nu t / L^2); error = relative L2 of the velocity at t_end")):
        block = data.get(group, {})
        if not block:
            continue
        add(f"### {title}")
        add("")
        add(f"{note}.")
        terms = next((r["active_terms"] for b in block.values() for r in b["levels"] if r.get("active_terms")), None)
        if terms:
            add(f"Terms compiled for this scene: {', '.join(terms)} (everything else is absent from the kernels).")
        add("")
        if group == "poiseuille":
            add("| viscosity pairs | L/dp | particles | steps | wall s | u_centre | exact | L2 error |")
            add("|---|---|---|---|---|---|---|---|")
            for pairs, b in block.items():
                for r in b["levels"]:
                    add(f"| {pairs} | {r['n']} | {_num(r['particles'], '{:d}')} | {_num(r['steps'], '{:d}')} | {_num(r['wall_time_s'], '{:.1f}')} | "
                        f"{_num(r.get('u_centre'), '{:.4f}')} | {_num(r.get('u_centre_exact'), '{:.4f}')} | {_pct(r.get('l2_error'), 2)} |")
        else:
            add("| viscosity pairs | L/dp | particles | steps | wall s | amplitude | exact | nu_eff / nu | L2 error |")
            add("|---|---|---|---|---|---|---|---|---|")
            for pairs, b in block.items():
                for r in b["levels"]:
                    ratio = None if r.get("nu_effective") is None else r["nu_effective"] / r["nu"]
                    add(f"| {pairs} | {r['n']} | {_num(r['particles'], '{:d}')} | {_num(r['steps'], '{:d}')} | {_num(r['wall_time_s'], '{:.1f}')} | "
                        f"{_num(r.get('amplitude'), '{:.4f}')} | {_num(r.get('amplitude_exact'), '{:.4f}')} | {_num(ratio, '{:.2f}')} | {_pct(r.get('l2_error'), 2)} |")
        add("")
        add("Observed order of the L2 error against dp: " + ", ".join(
            f"{pairs} pairs {_num(b['order'], '{:.2f}')}" for pairs, b in block.items()) + ".")
        add("")
    add("## 4. Wide domain against unbounded references")
    add("")
    add(f"Free-slip side walls 40 D apart (blockage 2.5 %), inlet 10 D upstream; references: {ref.UNBOUNDED_SOURCE}.")
    add("")
    add("| Re | D/dp | C_D | unbounded C_D | err | St | Williamson | err | C_L amplitude | L/D | ref L/D | err | status | wall s |")
    add("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in data["unbounded"]:
        wl = r.get("wake_length_ref")
        add(f"| {r['re']} | {r['d_over_dp']:g} | {_num(r.get('cd'))} | {r['cd_range'][0]}–{r['cd_range'][1]} | {_pct(r['err_cd_range'])} | "
            f"{_num(r.get('st'), '{:.4f}')} | {_num(r['st_williamson'], '{:.4f}')} | {_pct(r['err_st'])} | {_num(r.get('cl_amplitude'))} | "
            f"{_num(r.get('wake_length'), '{:.2f}')} | {'–' if not wl else f'{wl[0]}–{wl[1]}'} | {_pct(r.get('err_wake'))} | {r['status']} | {_num(r['wall_time_s'], '{:.0f}')} |")
    add("")
    unfinished = _unfinished_lines(_all_rows(data))
    if unfinished:
        add("## Cases that did not finish")
        add("")
        L.extend(unfinished)
        add("")
    add("## 5. Where the method misses")
    add("")
    for line in misses(data) + (misses_accurate(data["accurate"]) if "accurate" in data else []):
        add(f"- {line}")
    add("")
    if "accurate" in data:
        L.extend(render_accurate(data, plots))
    return "\n".join(L)


def _all_rows(data: dict) -> list[dict]:
    rows = list(data["paper_table"]) + list(data["unbounded"])
    for block in data["ladder"].values():
        rows += block["levels"]
    for group in ("poiseuille", "taylor_green"):
        for b in data.get(group, {}).values():
            rows += b["levels"]
    return rows


def _ladder_finest_lines(ladder: dict, prefix: str) -> list[str]:
    """The error of each ladder's finest finished level against the OpenFOAM reference."""
    out = []
    for re_, block in ladder.items():
        finished = [r for r in block["levels"] if r.get("err_cd") is not None]
        finest = finished[-1] if finished else None
        if finest and finest.get("err_cd") is not None:
            out.append(f"{prefix}, Re {re_}: at D/dp = {finest['d_over_dp']:g} C_D is {_pct(finest['err_cd'])} "
                       f"from the OpenFOAM reference" + (f", St {_pct(finest['err_st'])}" if finest.get("err_st") is not None else "") + ".")
    return out


def misses(data: dict) -> list[str]:
    """Plain statements of the largest errors, generated from the numbers."""
    out = []
    for r in data["paper_table"]:
        if r.get("err_cd_paper") is not None and abs(r["err_cd_paper"]) > 0.10:
            out.append(f"Re {r['re']}: C_D {r['cd']:.3f} is {_pct(r['err_cd_paper'])} from the paper's SPH value "
                       f"{r['paper_cd']} and {_pct(r['err_cd_experiment'])} from the unbounded experiment it quotes.")
        if r["re"] < 60 and r.get("st") is not None:
            out.append(f"Re {r['re']}: the wake sheds (St {r['st']:.3f}) where the flow should be steady.")
        if r["re"] >= 60 and r.get("status") == "ok" and r.get("st") is None:
            out.append(f"Re {r['re']}: no shedding detected where the wake should shed.")
    out += _ladder_finest_lines(data["ladder"], "Free-slip channel")
    for group in ("poiseuille", "taylor_green"):
        for pairs, b in data.get(group, {}).items():
            fin = b["levels"][-1] if b["levels"] else None
            if fin and fin.get("l2_error") is not None:
                extra = ""
                if group == "taylor_green" and fin.get("nu_effective"):
                    extra = f"; the decay implies nu_eff = {fin['nu_effective'] / fin['nu']:.2f} nu"
                out.append(f"{group} ({pairs} pairs), finest level: L2 error {_pct(fin['l2_error'], 1)}{extra}.")
    return out


def write_report(cases, results: dict, out: Path, quick: bool) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    machine = machine_description()
    revision = git_revision()
    data = evaluate(cases, results, out)
    data["machine"] = machine
    data["revision"] = revision
    data["quick"] = quick
    plots = make_plots(data, out, machine)
    write_json(out / "validation.json", data)
    write_atomic(out / "report.md", render_report(data, machine, revision, quick, plots))
    return out / "report.md"
