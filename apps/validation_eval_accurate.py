"""The accurate scheme's numbers in the validation report (scheme = "accurate", issue 6): its ladder
with the C_D split, the error at equal wall time against the paper scheme, the wide domain and the
confinement against the issue's targets, the ablation verdicts, the analytic scenes and Schafer-Turek 2D-1.
"""
from __future__ import annotations

import math

import numpy as np

from . import references as ref
from .analytic import poiseuille_error, taylor_green_error
from .validation_eval import (analytic_levels, channel_row, ladder, ladder_block, ladder_timing, rel,
                              unbounded_row)
from .validation_format import num, pct
from .validation_bodies import body_row, body_rows
from .validation_io import CaseOutputs

ACCURATE_GROUPS = ("accurate_ladder", "accurate_unbounded", "accurate_confinement", "ablation",
                   "poiseuille_accurate", "taylor_green_accurate", "schafer_turek", "bodies")
# the issue's targets, as relative tolerances (equal_time_ratio: accurate error / paper error at
# equal wall time)
TARGETS = {"finest_vs_richardson": 0.03, "finest_vs_reference": 0.01, "extrapolated_vs_reference": 0.01,
           "observed_order": (1.0, 3.0), "unbounded_cd": 0.03, "unbounded_st": 0.02,
           "unbounded_cl_amplitude": 0.10, "unbounded_wake_length": 0.05, "confinement_cd": 0.01,
           "equal_time_ratio": 1.0 / 3.0}
CL_AMPLITUDE_RE = 100   # the Re of the unbounded C_L amplitude reference (UNBOUNDED_CL_AMPLITUDE_RE100)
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
    "for each finished accurate-scheme run, the paper ladder's |error| of the same quantity at the same Re "
    "is interpolated at the accurate run's wall time, linearly in log |error| against log wall time (a "
    "straight line on the log-log plot) between the two paper runs whose wall times bracket it; the ratio is "
    "accurate |error| / interpolated paper |error|. A run outside the paper ladder's range of wall times is "
    "not compared (no extrapolation)")
ABLATION_PHRASES = {"helps": "it helps {}",
                    "does not help": "it does not help {} (the error is smaller without it)",
                    "no clear difference": "it makes no clear difference to {}"}
ABLATION_QUANTITIES = (("cd", "C_D", "err_cd"), ("st", "St", "err_st"),
                       ("cl_amplitude", "C_L amplitude", "err_cl_amplitude"))


def set_cl_amplitude_error(row: dict, reference, like: dict | None = None) -> None:
    """row["err_cl_amplitude"] against ``reference`` (a clean shedding lift's amplitude), from the
    run's C_L amplitude in the shedding band where the row has it (references.compared_quantity,
    as a run's printed comparison does), else from the raw half peak-to-peak, which carries the
    particle noise above the band; the measure used goes into row["cl_amplitude_compared_as"].
    With ``like`` (another row compared with this one) both use the band only if both have it."""
    quantity = ref.compared_quantity(row, "cl_amplitude")
    if like is not None and ref.compared_quantity(like, "cl_amplitude") != quantity:
        quantity = "cl_amplitude"
    row["cl_amplitude_compared_as"] = quantity
    row["err_cl_amplitude"] = rel(row.get(quantity), reference)


def cl_amplitude_reference() -> float:
    """The unbounded C_L amplitude the target is measured against: the middle of its range."""
    lo, hi = ref.UNBOUNDED_CL_AMPLITUDE_RE100
    return 0.5 * (lo + hi)


def _target(error, tolerance, why=None) -> dict:
    """A pass/fail entry: pass is None where the error is not known (why says so where it matters)."""
    passed = None if error is None else abs(error) <= tolerance
    if why is not None:
        passed = False
    return {"error": error, "tolerance": tolerance, "pass": passed, "why": why}


def _finest_vs_richardson(block: dict) -> dict:
    """Whether the finest rung of a ladder is within TARGETS["finest_vs_richardson"] of its Richardson
    value."""
    levels = block["levels"]
    finest = levels[-1]
    out = {"d_over_dp": finest["d_over_dp"], "status": finest["status"], "reason": finest.get("reason")}
    for key, rich in (("cd", block["richardson_cd"]), ("st", block["richardson_st"])):
        if rich is None:
            continue
        tol = TARGETS["finest_vs_richardson"]
        unknown = {"error": None, "pass": None, "tolerance": tol}
        if len(levels) < 3:
            why = f"this set has {len(levels)} levels; Richardson extrapolation needs three"
            out[key] = {**unknown, "why": why}
        elif finest["status"] != "ok":
            out[key] = {**unknown, "why": f"D/dp {finest['d_over_dp']:g} {finest['status']}"}
        elif rich["extrapolated"] is None:
            out[key] = {**unknown, "why": rich["note"]}
        else:
            out[key] = _target(rel(finest.get(key), rich["extrapolated"]), tol)
    return out


def _accurate_ladder(cases, io: CaseOutputs) -> dict:
    """The paper ladder's evaluation, plus the errors of the C_D split and of the C_L amplitude and
    the finest-rung-against-Richardson check."""
    blocks = ladder(cases, io)
    for block in blocks.values():
        _finish_accurate_block(block)
    return blocks


def _finish_accurate_block(block: dict) -> None:
    """Errors of the C_D split and of the C_L amplitude, the viscous share of C_D, the Richardson
    values of the two parts of C_D (one part may converge where the total does not), and the
    finest-rung check."""
    from .validation_eval import ladder_richardson
    reference = block["reference"]
    for r in block["levels"]:
        for key in ("cd_pressure", "cd_viscous"):
            r[f"err_{key}"] = rel(r.get(key), reference.get(key))
        set_cl_amplitude_error(r, reference.get("cl_amplitude"))
        known = r.get("cd") and r.get("cd_viscous") is not None
        r["viscous_share"] = r["cd_viscous"] / r["cd"] if known else None
    for key in ("cd_pressure", "cd_viscous"):
        rich = ladder_richardson(block["levels"], key)
        block[f"richardson_{key}"] = {**rich, "error": rel(rich["extrapolated"], reference.get(key))}
    block["finest_vs_richardson"] = _finest_vs_richardson(block)
    block["convergence"] = _convergence(block)


def _convergence(block: dict) -> dict:
    """The issue's convergence targets for C_D (and St where the wake sheds): the finest finished rung
    and the Richardson value within 1 % of the reference, the observed order between 1 and 3."""
    lo, hi = TARGETS["observed_order"]
    finished = [r for r in block["levels"] if r.get("status") == "ok"]
    finest = finished[-1] if finished else {}
    out = {}
    for key, rich in (("cd", block["richardson_cd"]), ("st", block["richardson_st"])):
        if rich is None or block["reference"].get(key) is None:
            continue
        order = rich["order"]
        out[key] = {
            "finest": {**_target(finest.get(f"err_{key}"), TARGETS["finest_vs_reference"]),
                       "d_over_dp": finest.get("d_over_dp")},
            "extrapolated": _target(rel(rich["extrapolated"], block["reference"][key]),
                                    TARGETS["extrapolated_vs_reference"],
                                    None if rich["extrapolated"] is not None else rich["note"]),
            "order": {"order": order, "range": [lo, hi],
                      "pass": None if order is None else lo <= order <= hi,
                      "why": rich["note"] if order is None else None}}
    return out


class RunFolderError(ValueError):
    """A run folder that is not a finished run of an accurate-ladder, accurate wide-domain or body case."""


ADDABLE_GROUPS = ("accurate_ladder", "accurate_unbounded", "bodies", "ablation")


def add_runs_to_data(data: dict, folders, cases) -> list[str]:
    """Put finished runs made outside ``validate`` into a stored validation.json (``data``): a
    level of the accurate ladder, a wide-domain, ablation or body case. Then recompute what depends
    on them: each touched Re's Richardson values, errors and finest-rung check, the ablation
    against its baseline, the equal-time comparison of the two schemes, the bodies' rows.

    Each folder is a ``taichi-sph run --out`` folder (or a sweep's case folder) whose scene is
    exactly the resolved scene of one ``accurate_ladder``, ``accurate_unbounded``, ``ablation`` or
    ``bodies`` case (a long rung run on
    its own, resumed from checkpoints; a body sweep); its row is built by the same code as a case
    run by ``validate``. Returns the case names it filled in."""
    import json
    from pathlib import Path

    from taichi_sph.scene import SceneError, scene_from_dict

    from .validation_cases import canonical
    addable = [c for c in cases if c.group in ADDABLE_GROUPS]
    filled, ablation_rows = [], {}
    for folder in map(Path, folders):
        try:
            summary = json.loads((folder / "summary.json").read_text())
            scene = canonical(scene_from_dict(summary.get("scene") or {}).to_dict())
        except (OSError, ValueError, SceneError) as exc:
            raise RunFolderError(f"{folder}: no readable summary.json with a scene ({exc})") from None
        case = next((c for c in addable if canonical(c.resolved().to_dict()) == scene), None)
        if case is None:
            raise RunFolderError(f"{folder}: its scene is not the scene of any accurate-ladder, wide-domain, "
                                 "ablation or body case")
        # an ablation run that stops is a finding (the ingredient is needed for the run to finish)
        if summary.get("status") != "ok" and case.group != "ablation":
            raise RunFolderError(f"{folder}: the run ended {summary.get('status')}, not ok")
        one = CaseOutputs({case.name: summary}, folder, folders={case.name: folder})
        if case.group == "accurate_unbounded":
            rows = [r for r in data["accurate"]["unbounded"] if r["case"] != case.name]
            rows.append(_accurate_unbounded_row(case, one))
            data["accurate"]["unbounded"] = sorted(rows, key=lambda r: (r["re"], -r["dp"]))
            filled.append(case.name)
            continue
        if case.group == "bodies":
            if "bodies" not in data["accurate"]:   # a report written before the bodies were cases
                data["accurate"]["bodies"] = body_rows([c for c in cases if c.group == "bodies"],
                                                       CaseOutputs({}, folder / "no-cases"))
            # the run replaces its case's row, or is a new row (a case added since), in the cases' order
            rows = {r["case"]: r for r in data["accurate"]["bodies"]}
            rows[case.name] = body_row(case, one)
            order = [c.name for c in cases if c.group == "bodies"]
            data["accurate"]["bodies"] = ([rows[n] for n in order if n in rows]
                                          + [r for n, r in rows.items() if n not in order])
            filled.append(case.name)
            continue
        if case.group == "ablation":   # its block is rebuilt below, after the ladder (its baseline)
            ablation_rows[case.name] = channel_row(case, one)
            filled.append(case.name)
            continue
        block = data["accurate"]["ladder"][case.meta["re"]]
        # the report says what the case set (the run matched) asks of this Re's rungs
        data.setdefault("context", {}).setdefault("accurate_ladder_timing", {}).update(ladder_timing([case]))
        # the run replaces its level's row, or is a new level (a rung added to the ladder since)
        levels = [r for r in block["levels"] if r["case"] != case.name] + [channel_row(case, one)]
        levels.sort(key=lambda r: -r["dp"])
        data["accurate"]["ladder"][case.meta["re"]] = ladder_block(case.meta["re"], levels)
        filled.append(case.name)
    for re_, block in data["accurate"]["ladder"].items():   # all of them, as validate writes them now
        if "refinement_ratios" not in block:
            block = data["accurate"]["ladder"][re_] = ladder_block(re_, block["levels"])
        _finish_accurate_block(block)
    old = data["accurate"].get("ablation")
    if old:   # rebuilt: a re-added row, or its baseline re-added with the ladder
        rows = [ablation_rows.pop(r["case"], r) for r in old["rows"]]
        data["accurate"]["ablation"] = ablation_block(old["re"], old["dp"], old["d_over_dp"], rows,
                                                      data["accurate"]["ladder"])
    if ablation_rows:
        raise RunFolderError(f"{', '.join(ablation_rows)}: the report has no ablation block to put "
                             "it in (taichi-sph validate writes one)")
    data["accurate"]["equal_time"] = equal_time_comparison(data["ladder"], data["accurate"]["ladder"])
    return filled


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
    target = TARGETS["equal_time_ratio"]
    for re_, block in accurate_ladder.items():
        paper = paper_ladder.get(re_)
        if paper is None:
            continue
        for key, label in (("err_cd", "C_D"), ("err_st", "St")):
            if key == "err_st" and block["richardson_st"] is None:
                continue
            points = sorted((r["wall_time_s"], abs(r[key])) for r in paper["levels"]
                            if r.get(key) and r.get("wall_time_s"))
            for r in block["levels"]:
                if r.get(key) is None or not r.get("wall_time_s"):
                    continue
                paper_err, how = _loglog_interpolate(points, r["wall_time_s"])
                ratio = abs(r[key]) / paper_err if paper_err else None
                rows.append({"re": re_, "quantity": label, "d_over_dp": r["d_over_dp"],
                             "wall_time_s": r["wall_time_s"],
                             "wall_time_partial": r.get("wall_time_partial", False),
                             "accurate_error": abs(r[key]),
                             "paper_error_at_equal_time": paper_err, "how": how,
                             "ratio": ratio, "pass": None if ratio is None else ratio <= target})
    ratios = sorted(r["ratio"] for r in rows if r["ratio"] is not None)
    return {"rows": rows, "method": EQUAL_TIME_METHOD, "target": target, "compared": len(ratios),
            "within_target": sum(1 for x in ratios if x <= target),
            "min_ratio": ratios[0] if ratios else None, "max_ratio": ratios[-1] if ratios else None,
            "median_ratio": float(np.median(ratios)) if ratios else None}


def _accurate_unbounded_row(case, io: CaseOutputs) -> dict:
    """The wide-domain row of :func:`unbounded_row`, plus the C_L amplitude at CL_AMPLITUDE_RE and the
    issue's targets. Ranges count with their nearer end (0 inside); the C_L amplitude against the
    middle of its range (:func:`cl_amplitude_reference`), as the issue states its target."""
    row = unbounded_row(case, io)
    targets = {"cd": _target(row["err_cd_range"], TARGETS["unbounded_cd"])}
    if row["st_williamson"] is not None:
        targets["st"] = _target(row["err_st"], TARGETS["unbounded_st"])
    if row["re"] == CL_AMPLITUDE_RE:
        row["cl_amplitude_ref"] = list(ref.UNBOUNDED_CL_AMPLITUDE_RE100)
        set_cl_amplitude_error(row, cl_amplitude_reference())
        targets["cl_amplitude"] = _target(row["err_cl_amplitude"], TARGETS["unbounded_cl_amplitude"])
    if "wake_length_ref" in row:
        row["err_wake_range"] = ref.range_error(row.get("wake_length"), *row["wake_length_ref"])
        sheds = row.get("st") is not None
        why = f"the wake sheds (St {row['st']:.3f}) where it should be steady" if sheds else None
        targets["wake_length"] = _target(row["err_wake_range"], TARGETS["unbounded_wake_length"], why)
    row["targets"] = targets
    return row


def _confinement(cases, wide_rows: list[dict], io: CaseOutputs) -> dict | None:
    """C_D at each side-wall spacing (the confinement cases and the wide domain of the same Re) and
    its change against the wide domain."""
    if not cases:
        return None
    res = {c.meta["re"] for c in cases}
    dps = {c.meta["dp"] for c in cases}   # the wide domain at the confinement cases' resolution
    wide_rows = [dict(r) for r in wide_rows if r["re"] in res and r["dp"] in dps]
    rows = [unbounded_row(c, io) for c in cases] + wide_rows
    rows.sort(key=lambda r: r["width_d"])
    wide = wide_rows[0] if wide_rows else None
    for r in rows:
        r["blockage"] = 1.0 / r["width_d"]
        r["change_cd_vs_40d"] = rel(r.get("cd"), wide.get("cd")) if wide else None
    widest = rows[-1]
    change = widest["change_cd_vs_40d"] if widest is not wide else None
    return {"re": sorted(res), "rows": rows, "widest_d": widest["width_d"], "change_cd_40d_to_widest": change,
            "target": _target(change, TARGETS["confinement_cd"])}


def _ablation_effect(label: str, on, off) -> tuple[str, str]:
    """(verdict, text) for one quantity's |error| with the ingredient (on) and without it (off)."""
    diff = abs(off) - abs(on)
    verdict = ("helps" if diff > ABLATION_TIE else "does not help" if diff < -ABLATION_TIE
               else "no clear difference")
    return verdict, f"{label} error {pct(on)} with it, {pct(off)} without ({verdict})"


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
    summary = "; ".join(phrase.format(", ".join(verdict[v]))
                        for v, phrase in ABLATION_PHRASES.items() if verdict[v])
    cost = (f"wall time {num(baseline.get('wall_time_s'), '{:.0f}')} s with it, "
            f"{num(row.get('wall_time_s'), '{:.0f}')} s without")
    short = f". In short: {summary}." if summary else "."
    verdict["sentence"] = f"{name}: " + "; ".join(parts + [cost]) + short
    return verdict


def _ablation(cases, accurate_ladder: dict, io: CaseOutputs) -> dict | None:
    """Each ingredient off in turn against the baseline: the accurate ladder's level of the same Re and dp."""
    if not cases:
        return None
    re_, dp = cases[0].meta["re"], cases[0].meta["dp"]
    rows = [channel_row(case, io) for case in cases]
    return ablation_block(re_, dp, cases[0].resolved().body.diameter / dp, rows, accurate_ladder)


def ablation_block(re_, dp: float, d_over_dp: float, rows: list[dict], accurate_ladder: dict) -> dict:
    """The ablation's block from its rows (each a :func:`channel_row` of a case with one ingredient
    off): each row's changes and verdict against the baseline, the accurate ladder's level of the
    same Re and dp, C_L amplitudes compared like for like. Rebuilds a stored block as well (a row
    re-added with ``--add-run``, a re-added baseline)."""
    levels = accurate_ladder.get(re_, {}).get("levels", [])
    level = next((r for r in levels if abs(r["dp"] - dp) < 1e-12), None)
    cl_reference = ref.CHANNEL_FREESLIP[re_].get("cl_amplitude")
    baseline = None
    for row in rows:
        # like for like: the C_L amplitudes of the row and of (a copy of) the baseline in one measure
        baseline = dict(level) if level else None
        if baseline:
            set_cl_amplitude_error(baseline, cl_reference, like=row)
        set_cl_amplitude_error(row, cl_reference, like=baseline)
        row["switch"] = ABLATION_SWITCHES.get(row["off"], row["off"])
        for key in ("cd", "st", "wall_time_s"):
            row[f"change_{key}"] = rel(row.get(key), baseline.get(key)) if baseline else None
        measure = row["cl_amplitude_compared_as"]
        row["change_cl_amplitude"] = rel(row.get(measure), baseline.get(measure)) if baseline else None
        row["verdict"] = ablation_verdict(row, baseline)
    return {"re": re_, "dp": dp, "d_over_dp": d_over_dp, "baseline": baseline, "rows": rows}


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
        row[f"err_{key}"] = rel(row.get(key), value)
        row[f"in_range_{key}"] = None if row.get(key) is None else bool(lo <= row[key] <= hi)
    return row


def evaluate_accurate(by_group: dict, io: CaseOutputs, paper_ladder: dict) -> dict:
    """The accurate scheme's numbers: whatever groups of ACCURATE_GROUPS the case list holds."""
    acc_ladder = _accurate_ladder(by_group.get("accurate_ladder", []), io)
    unbounded = [_accurate_unbounded_row(c, io) for c in by_group.get("accurate_unbounded", [])]
    return {"targets": TARGETS, "ladder": acc_ladder,
            "equal_time": equal_time_comparison(paper_ladder, acc_ladder),
            "unbounded": unbounded,
            "confinement": _confinement(by_group.get("accurate_confinement", []), unbounded, io),
            "ablation": _ablation(by_group.get("ablation", []), acc_ladder, io),
            "poiseuille": analytic_levels(by_group.get("poiseuille_accurate", []), poiseuille_error, io),
            "taylor_green": analytic_levels(by_group.get("taylor_green_accurate", []), taylor_green_error,
                                            io),
            "schafer_turek": [_schafer_turek_row(c, io) for c in by_group.get("schafer_turek", [])],
            "bodies": body_rows(by_group.get("bodies", []), io)}
