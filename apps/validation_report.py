"""Evaluate the validation cases against their references and write report.md, validation.json and plots.

Every number in the report is read from the case outputs (summary.json, forces.csv,
final_state.npz) written by the runs of :mod:`taichi_sph_apps.validation_cases`; the references
come from :mod:`taichi_sph_apps.references`, each with its source and confinement.
"""
from __future__ import annotations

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


def evaluate(cases, results: dict, out: Path) -> dict:
    """All numbers of the report, from the case outputs."""
    from taichi_sph_apps.validation_cases import SHEDDING_RE
    by_group: dict[str, list] = {}
    for case in cases:
        by_group.setdefault(case.group, []).append(case)

    def base(case):
        s = results.get(case.name, {})
        status = s.get("status", "missing")
        reason = s.get("reason")
        if case.meta.get("skip"):
            status, reason = "not run", case.meta["skip"]
            try:   # an earlier attempt left in the case folder, e.g. at a larger time step
                import json
                earlier = json.loads((out / "cases" / case.name / "summary.json").read_text())
                reason += (f"; an earlier attempt at dt = {earlier.get('dt_s', 0):.3g} s ended "
                           f"{earlier.get('status')}: {earlier.get('reason')}")
            except (OSError, ValueError):
                pass
        return {"case": case.name, "status": status, "reason": reason,
                "wall_time_s": s.get("wall_time_s"), "particles": s.get("particles"), "steps": s.get("steps"),
                "arch": s.get("arch"), "particle_steps_per_second": s.get("particle_steps_per_second"),
                "active_terms": s.get("active_terms"), **case.meta}

    def ok(case):
        return results.get(case.name, {}).get("status") == "ok"

    def add_steady_wake_length(row, case, summary):
        """row["wake_length"]: L/D from the final state, for a case below the shedding Re whose
        wake stayed steady (a snapshot says nothing of a shedding wake); other rows get no key."""
        if case.meta["re"] >= SHEDDING_RE or summary.get("st") is not None:
            return
        state = _load_state(out / "cases" / case.name)
        row["wake_length"] = wake_length(state, case.resolved()) if state else None

    data: dict = {}
    # paper table
    rows = []
    for case in by_group.get("paper_table", []):
        s = results.get(case.name, {})
        re_ = case.meta["re"]
        row = base(case)
        if ok(case):
            row.update({k: s.get(k) for k in ("cd", "cd_pressure", "cd_viscous", "st", "cl_amplitude", "cl_rms")})
        row.update({"paper_cd": ref.PAPER_SPH_CD.get(re_), "experiment_cd": ref.PAPER_QUOTED_EXPERIMENT_CD.get(re_),
                    "paper_st": ref.PAPER_SPH_ST.get(re_), "experiment_st": ref.PAPER_QUOTED_EXPERIMENT_ST.get(re_),
                    "freeslip_cd": ref.CHANNEL_FREESLIP[re_]["cd"], "freeslip_st": ref.CHANNEL_FREESLIP[re_].get("st")})
        row["err_cd_paper"] = _rel(row.get("cd"), row["paper_cd"])
        row["err_cd_experiment"] = _rel(row.get("cd"), row["experiment_cd"])
        row["err_st_paper"] = _rel(row.get("st"), row["paper_st"])
        row["err_st_experiment"] = _rel(row.get("st"), row["experiment_st"])
        rows.append(row)
    data["paper_table"] = rows
    table_cases = by_group.get("paper_table", [])
    data["paper_table_dp"] = table_cases[0].resolved().dp if table_cases else None

    # resolution ladder (free-slip channel) with Richardson extrapolation
    ladder = {}
    for case in by_group.get("ladder", []):
        ladder.setdefault(case.meta["re"], []).append(case)
    data["ladder"] = {}
    for re_, group in sorted(ladder.items()):
        group.sort(key=lambda c: -c.meta["dp"])
        reference = ref.CHANNEL_FREESLIP[re_]
        levels = []
        for case in group:
            s = results.get(case.name, {})
            row = base(case)
            if ok(case):
                row.update({k: s.get(k) for k in ("cd", "cd_pressure", "cd_viscous", "st", "cl_amplitude")})
                add_steady_wake_length(row, case, s)
            row["err_cd"] = _rel(row.get("cd"), reference["cd"])
            row["err_st"] = _rel(row.get("st"), reference.get("st"))
            levels.append(row)
        rich_cd = richardson([r.get("cd") for r in levels])
        rich_st = richardson([r.get("st") for r in levels]) if re_ >= SHEDDING_RE else None
        for r in levels:
            r["err_cd_vs_extrapolated"] = _rel(r.get("cd"), rich_cd["extrapolated"])
        data["ladder"][re_] = {"levels": levels, "reference": reference, "richardson_cd": rich_cd,
                               "richardson_st": rich_st,
                               "err_extrapolated_cd": _rel(rich_cd["extrapolated"], reference["cd"]),
                               "err_extrapolated_st": _rel(rich_st["extrapolated"], reference.get("st")) if rich_st else None}

    # averaging-window statistics from the longest runs of the paper table
    data["window_statistics"] = {}
    for case in by_group.get("paper_table", []):
        if case.meta["re"] not in (20, 100) or not ok(case):
            continue
        scene = case.resolved()
        forces = _load_forces(out / "cases" / case.name)
        ramp_end = (scene.start.damping_steps + scene.start.ramp_steps) * scene.time_step
        start = ramp_end + 0.25 * (scene.t_end - ramp_end)
        if forces is not None:
            data["window_statistics"][case.meta["re"]] = window_statistics(
                forces, start, scene.l_ref, scene.u_ref, case.meta["re"] >= SHEDDING_RE)

    # unbounded
    rows = []
    for case in by_group.get("unbounded", []):
        s = results.get(case.name, {})
        re_ = case.meta["re"]
        row = base(case)
        if ok(case):
            row.update({k: s.get(k) for k in ("cd", "cd_pressure", "cd_viscous", "st", "cl_amplitude")})
            add_steady_wake_length(row, case, s)
        lo, hi = ref.UNBOUNDED_CD_RANGE[re_]
        row["cd_range"] = [lo, hi]
        cd = row.get("cd")
        row["err_cd_range"] = None if cd is None else (0.0 if lo <= cd <= hi else _rel(cd, lo if cd < lo else hi))
        row["st_williamson"] = ref.williamson_st(re_) if re_ >= SHEDDING_RE else None
        row["err_st"] = _rel(row.get("st"), row["st_williamson"])
        if re_ in ref.UNBOUNDED_WAKE_LENGTH:
            row["wake_length_ref"] = list(ref.UNBOUNDED_WAKE_LENGTH[re_])
            row["err_wake"] = _rel(row.get("wake_length"), sum(ref.UNBOUNDED_WAKE_LENGTH[re_]) / 2)
        rows.append(row)
    data["unbounded"] = rows

    # analytic scenes
    for group, measure in (("poiseuille", poiseuille_error), ("taylor_green", taylor_green_error)):
        variants = {}
        for case in by_group.get(group, []):
            row = base(case)
            if ok(case):
                state = _load_state(out / "cases" / case.name)
                if state is not None:
                    row.update(measure(state, case.resolved()))
            variants.setdefault(case.meta["pairs"], []).append(row)
        block = {}
        for pairs, levels in variants.items():
            levels.sort(key=lambda r: -r["dp"])
            block[pairs] = {"levels": levels,
                            "order": observed_order([r["dp"] for r in levels], [r.get("l2_error") for r in levels])}
        data[group] = block
    total = sum((results.get(c.name, {}).get("wall_time_s") or 0.0) for c in cases)
    data["cost"] = {"cases": len(cases), "finished": sum(1 for c in cases if ok(c)), "sum_wall_time_s": total}
    return data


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
    return written


def render_report(data: dict, machine: str, revision: str, quick: bool, plots: list[str]) -> str:
    L = []
    add = L.append
    add(f"# taichi_sph validation report{' (quick set)' if quick else ''}")
    add("")
    add(f"Written by `taichi-sph validate{' --quick' if quick else ''}` from the runs it made; nothing is copied in by hand.")
    add(f"Machine: {machine}. Code revision: {revision}. Scheme: `paper` (Kia et al. 2012 as published).")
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
        rc = block["richardson_cd"]
        add("")
        add(f"Richardson C_D: order {_num(rc['order'], '{:.2f}')}, extrapolated {_num(rc['extrapolated'], '{:.4f}')} "
            f"({_pct(block['err_extrapolated_cd'])} from the reference)" + (f"; {rc['note']}" if rc["note"] else "") + ".")
        if block["richardson_st"]:
            rs = block["richardson_st"]
            add(f"Richardson St: order {_num(rs['order'], '{:.2f}')}, extrapolated {_num(rs['extrapolated'], '{:.4f}')} "
                f"({_pct(block['err_extrapolated_st'])} from the reference)" + (f"; {rs['note']}" if rs["note"] else "") + ".")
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
    unfinished = [r for r in _all_rows(data) if r.get("status") != "ok"]
    if unfinished:
        add("## Cases that did not finish")
        add("")
        for r in unfinished:
            add(f"- `{r['case']}`: {r['status']}" + (f" ({r['reason']})" if r.get("reason") else ""))
        add("")
    add("## 5. Where the method misses")
    add("")
    for line in misses(data):
        add(f"- {line}")
    add("")
    return "\n".join(L)


def _all_rows(data: dict) -> list[dict]:
    rows = list(data["paper_table"]) + list(data["unbounded"])
    for block in data["ladder"].values():
        rows += block["levels"]
    for group in ("poiseuille", "taylor_green"):
        for b in data.get(group, {}).values():
            rows += b["levels"]
    return rows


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
    for re_, block in data["ladder"].items():
        finished = [r for r in block["levels"] if r.get("err_cd") is not None]
        finest = finished[-1] if finished else None
        if finest and finest.get("err_cd") is not None:
            out.append(f"Free-slip channel, Re {re_}: at D/dp = {finest['d_over_dp']:g} C_D is {_pct(finest['err_cd'])} "
                       f"from the OpenFOAM reference" + (f", St {_pct(finest['err_st'])}" if finest.get("err_st") is not None else "") + ".")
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
