"""The paper scheme's numbers in the validation report, computed from the case outputs: errors against
the references, Richardson extrapolation of the ladders, averaging-window statistics and the analytic
scenes' observed orders; plus the context the prose quotes (each case group's geometry and start-up,
from its scene; how the channel's walls move the coefficients, from the reference tables).

The references come from :mod:`taichi_sph_apps.references`, each with its source and confinement.
"""
from __future__ import annotations

import math

import numpy as np

from taichi_sph.diagnostics import strouhal

from . import references as ref
from .analytic import observed_order, poiseuille_error, richardson, taylor_green_error
from .validation_cases import SHEDDING_RE
from .validation_io import CaseOutputs, group_cases

WINDOW_STATISTICS_RES = (20, 100)   # the paper-table runs whose averaging window is studied
WINDOW_START_FRACTION = 0.25        # the record starts this far into the time after the start-up
WINDOW_LENGTHS_S = (0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)
CONTEXT_GROUPS = ("paper_table", "ladder", "unbounded", "accurate_unbounded")


def rel(value, reference):
    """(value - reference) / reference, or None where either is unknown."""
    if value is None or reference is None:
        return None
    return (value - reference) / reference


def refinement_ratio(spacings) -> float | None:
    """dp_k / dp_k+1 of a ladder sorted coarse to fine when it is the same between all levels, else None."""
    ratios = [a / b for a, b in zip(spacings, spacings[1:])]
    if not ratios or any(abs(r - ratios[0]) > 1e-9 * ratios[0] for r in ratios):
        return None
    return ratios[0]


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
    for length in WINDOW_LENGTHS_S:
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


def _paper_table(cases, io: CaseOutputs) -> list[dict]:
    rows = []
    for case in cases:
        re_ = case.meta["re"]
        row = io.coefficients(case, ("cd", "cd_pressure", "cd_viscous", "st", "cl_amplitude", "cl_rms"))
        row.update({"paper_cd": ref.PAPER_SPH_CD.get(re_),
                    "experiment_cd": ref.PAPER_QUOTED_EXPERIMENT_CD.get(re_),
                    "paper_st": ref.PAPER_SPH_ST.get(re_),
                    "experiment_st": ref.PAPER_QUOTED_EXPERIMENT_ST.get(re_),
                    "freeslip_cd": ref.CHANNEL_FREESLIP[re_]["cd"],
                    "freeslip_st": ref.CHANNEL_FREESLIP[re_].get("st")})
        row["err_cd_paper"] = rel(row.get("cd"), row["paper_cd"])
        row["err_cd_experiment"] = rel(row.get("cd"), row["experiment_cd"])
        row["err_st_paper"] = rel(row.get("st"), row["paper_st"])
        row["err_st_experiment"] = rel(row.get("st"), row["experiment_st"])
        rows.append(row)
    return rows


def channel_row(case, io: CaseOutputs) -> dict:
    """One free-slip-channel run (a ladder level, an ablation case) against the OpenFOAM reference."""
    reference = ref.CHANNEL_FREESLIP[case.meta["re"]]
    row = io.coefficients(case)
    io.add_steady_wake_length(row, case)
    row["err_cd"] = rel(row.get("cd"), reference["cd"])
    row["err_st"] = rel(row.get("st"), reference.get("st"))
    return row


def richardson_levels(levels: list[dict]) -> list[dict]:
    """The levels a ladder's Richardson extrapolation uses: its finest three (a ladder may have a
    fourth, coarser rung outside the asymptotic range)."""
    return levels[-3:]


def richardson_ratios(levels: list[dict]) -> tuple[float, float] | None:
    """(dp1/dp2, dp2/dp3) of the Richardson levels, coarse to fine; None with fewer than three."""
    dps = [r["dp"] for r in richardson_levels(levels)]
    return (dps[0] / dps[1], dps[1] / dps[2]) if len(dps) == 3 else None


def ladder_richardson(levels: list[dict], key: str, uncertainty_key: str | None = None) -> dict:
    """Richardson extrapolation of ``key`` over the finest three levels at their own refinement
    ratios (equal or not). With ``uncertainty_key`` (each level's own uncertainty of the value, e.g.
    St's half frequency bin), a ladder whose two differences are both smaller than the largest of
    the uncertainties its rows have gives no order: the runs do not resolve the change between
    their rungs."""
    ratios = richardson_ratios(levels)
    if ratios is None:
        return {"order": None, "extrapolated": None, "note": "needs three finished levels"}
    used = richardson_levels(levels)
    values = [r.get(key) for r in used]
    spreads = [r[uncertainty_key] for r in used if uncertainty_key and r.get(uncertainty_key) is not None]
    if spreads and None not in values:   # a row stored without its uncertainty does not hide the others'
        resolution = max(spreads)
        steps = (abs(values[0] - values[1]), abs(values[1] - values[2]))
        if max(steps) < resolution:
            return {"order": None, "extrapolated": None,
                    "note": f"differences ({steps[0]:.2g}, {steps[1]:.2g}) below the runs' own "
                            f"resolution (± {resolution:.2g}): the rungs do not resolve the change"}
    return richardson(values, ratios)


def ladder(cases, io: CaseOutputs) -> dict:
    """Resolution ladder(s) in the free-slip channel, by Re, coarse to fine, with Richardson extrapolation
    at the ladder's refinement ratio."""
    by_re: dict[int, list] = {}
    for case in cases:
        by_re.setdefault(case.meta["re"], []).append(case)
    blocks = {}
    for re_, group in sorted(by_re.items()):
        group.sort(key=lambda c: -c.meta["dp"])
        blocks[re_] = ladder_block(re_, [channel_row(case, io) for case in group])
    return blocks


def ladder_block(re_: int, levels: list[dict]) -> dict:
    """One Re of a ladder from its level rows (coarse to fine, each with its ``dp``): the
    Richardson extrapolation of C_D (and of St where the wake sheds) over the finest three levels
    at their refinement ratios, and each level's error against the extrapolated C_D."""
    reference = ref.CHANNEL_FREESLIP[re_]
    rich_cd = ladder_richardson(levels, "cd")
    rich_st = ladder_richardson(levels, "st", "st_uncertainty") if re_ >= SHEDDING_RE else None
    for r in levels:
        r["err_cd_vs_extrapolated"] = rel(r.get("cd"), rich_cd["extrapolated"])
    err_st = rel(rich_st["extrapolated"], reference.get("st")) if rich_st else None
    used = richardson_levels(levels)
    return {"levels": levels, "reference": reference, "refinement_ratios": richardson_ratios(levels),
            "richardson_d_over_dp": [r["d_over_dp"] for r in used] if len(used) == 3 else None,
            "richardson_cd": rich_cd, "richardson_st": rich_st,
            "err_extrapolated_cd": rel(rich_cd["extrapolated"], reference["cd"]),
            "err_extrapolated_st": err_st}


def _window_statistics(cases, io: CaseOutputs) -> dict:
    """Averaging-window statistics from the longest runs of the paper table (WINDOW_STATISTICS_RES)."""
    stats = {}
    for case in cases:
        if case.meta["re"] not in WINDOW_STATISTICS_RES or not io.ok(case):
            continue
        scene = case.resolved()
        forces = io.forces(case)
        ramp_end = (scene.start.damping_steps + scene.start.ramp_steps) * scene.time_step
        start = ramp_end + WINDOW_START_FRACTION * (scene.t_end - ramp_end)
        if forces is not None:
            stats[case.meta["re"]] = window_statistics(forces, start, scene.l_ref, scene.u_ref,
                                                       case.meta["re"] >= SHEDDING_RE)
    return stats


def unbounded_row(case, io: CaseOutputs) -> dict:
    """One wide-domain run against the unbounded-cylinder references (C_D range, Williamson St, L/D)."""
    re_ = case.meta["re"]
    row = io.coefficients(case)
    io.add_steady_wake_length(row, case)
    lo, hi = ref.UNBOUNDED_CD_RANGE[re_]
    row["cd_range"] = [lo, hi]
    row["err_cd_range"] = ref.range_error(row.get("cd"), lo, hi)
    row["st_williamson"] = ref.williamson_st(re_) if re_ >= SHEDDING_RE else None
    row["err_st"] = rel(row.get("st"), row["st_williamson"])
    if re_ in ref.UNBOUNDED_WAKE_LENGTH:
        row["wake_length_ref"] = list(ref.UNBOUNDED_WAKE_LENGTH[re_])
        row["err_wake"] = rel(row.get("wake_length"), sum(ref.UNBOUNDED_WAKE_LENGTH[re_]) / 2)
    return row


def analytic_levels(cases, measure, io: CaseOutputs) -> dict:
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
    return {"levels": levels,
            "order": observed_order([r["dp"] for r in levels], [r.get("l2_error") for r in levels])}


def _analytic(cases, measure, io: CaseOutputs) -> dict:
    """The paper scheme's analytic scenes, by viscosity-pair variant."""
    variants: dict[str, list] = {}
    for case in cases:
        variants.setdefault(case.meta["pairs"], []).append(case)
    return {pairs: analytic_levels(group, measure, io) for pairs, group in variants.items()}


def _scene_context(cases) -> dict:
    """A case group's geometry (from its first scene) and each case's start-up in seconds."""
    scene = cases[0].resolved()
    d, b = scene.domain, scene.body
    starts = []
    for case in cases:
        s = case.resolved()
        starts.append({"case": case.name, "d_over_dp": s.body.diameter / s.dp,
                       "damping_s": s.start.damping_steps * s.time_step,
                       "ramp_s": s.start.ramp_steps * s.time_step})
    return {"diameter_m": b.diameter, "dp": scene.dp, "d_over_dp": b.diameter / scene.dp,
            "width_d": d.width / b.diameter, "blockage": b.diameter / d.width,
            "upstream_d": b.center_x / b.diameter, "side_walls": d.side_walls, "inflow": scene.inflow.profile,
            "time_scale_s": scene.l_ref / scene.u_ref, "start": starts}


def channel_vs_unbounded() -> dict:
    """How much the reference channel's free-slip walls raise C_D and St above the unbounded cylinder:
    OpenFOAM channel value over the middle of the unbounded C_D range, and over the Williamson St."""
    cd = [{"re": re_, "rise": rel(ref.CHANNEL_FREESLIP[re_]["cd"], 0.5 * (lo + hi))}
          for re_, (lo, hi) in sorted(ref.UNBOUNDED_CD_RANGE.items()) if re_ in ref.CHANNEL_FREESLIP]
    st = [{"re": re_, "rise": rel(row["st"], ref.williamson_st(re_))}
          for re_, row in sorted(ref.CHANNEL_FREESLIP.items())
          if row.get("st") and re_ in ref.UNBOUNDED_CD_RANGE]
    return {"cd": cd, "st": st}


def ladder_timing(cases) -> dict:
    """{Re: what a ladder's cases ask of its rungs}: end time, averaging window and step in units of
    h/c0, from the first rung's resolved scene (every rung of one Re has the same in seconds). Integer
    keys, as :func:`load_validation` gives them back."""
    timing: dict = {}
    for case in cases:
        re_ = case.meta["re"]
        if re_ not in timing:
            scene = case.resolved()
            timing[re_] = {"t_end_s": scene.t_end, "average_window_s": scene.output.average_window,
                           "step_h_over_c0": scene.time_step * scene.c0 / scene.h}
    return timing


def report_context(cases) -> dict:
    """What the prose quotes that is not a result of a run: the scenes' set-up by group, the ladder's
    refinement ratio and level count, the accurate ladder's timing by Re, and the
    channel-against-unbounded rises of the references."""
    by_group = group_cases(cases)
    context: dict = {g: _scene_context(by_group[g]) for g in CONTEXT_GROUPS if by_group.get(g)}
    if "ladder" in context:
        first = by_group["ladder"][0].meta["re"]
        dps = sorted((c.meta["dp"] for c in by_group["ladder"] if c.meta["re"] == first), reverse=True)
        context["ladder"].update(levels=len(dps), ratio=refinement_ratio(dps))
    if by_group.get("accurate_ladder"):
        context["accurate_ladder_timing"] = ladder_timing(by_group["accurate_ladder"])
    context["channel_vs_unbounded"] = channel_vs_unbounded()
    return context


def evaluate_paper(by_group: dict, cases, results: dict, io: CaseOutputs) -> dict:
    """The paper scheme's numbers (sections 1-4 of the report) and the run cost of the whole set."""
    data: dict = {}
    table_cases = by_group.get("paper_table", [])
    data["paper_table"] = _paper_table(table_cases, io)
    data["paper_table_dp"] = table_cases[0].resolved().dp if table_cases else None
    data["ladder"] = ladder(by_group.get("ladder", []), io)
    data["window_statistics"] = _window_statistics(table_cases, io)
    data["unbounded"] = [unbounded_row(case, io) for case in by_group.get("unbounded", [])]
    data["poiseuille"] = _analytic(by_group.get("poiseuille", []), poiseuille_error, io)
    data["taylor_green"] = _analytic(by_group.get("taylor_green", []), taylor_green_error, io)
    total = sum((results.get(c.name, {}).get("wall_time_s") or 0.0) for c in cases)
    finished = sum(1 for c in cases if io.ok(c))
    data["cost"] = {"cases": len(cases), "finished": finished, "sum_wall_time_s": total}
    return data
