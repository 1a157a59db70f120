"""The validation report's Markdown for the paper scheme: the header and sections 1-5 (the paper's
table, the free-slip ladder with the averaging-window statistics, the analytic scenes, the wide
domain, where the method misses), written from the report's data only.

Every number in the prose comes from the data: the results of the runs, the scenes' set-up in
data["context"] (:func:`taichi_sph_apps.validation_eval.report_context`) and the references' sources.
"""
from __future__ import annotations

from . import references as ref
from .validation_cases import SHEDDING_RE
from .validation_format import (DASH, and_list, count, count_word, dec, num, pct, table_head, table_row,
                                walls_name)

PAPER_MISS = 0.10   # a paper-table C_D further than this from the paper's SPH value is listed in section 5
ANALYTIC = (
    ("poiseuille", "Plane Poiseuille flow from rest (periodic in x, no-slip plates, body force)",
     "exact: the Fourier series of Morris, Fox & Zhu (1997); error = RMS of u_x - u_exact over the fluid / "
     "exact centre speed, at t_end"),
    ("taylor_green", "Taylor–Green vortex (fully periodic, no walls)",
     "exact: velocity decays as exp(-8 pi^2 nu t / L^2); error = relative L2 of the velocity at t_end"))


def richardson_line(label: str, rich: dict, err) -> str:
    """One Richardson extrapolation: its order, value, error against the reference and note."""
    return (f"Richardson {label}: order {dec(rich['order'], 2)}, extrapolated "
            f"{dec(rich['extrapolated'], 4)} ({pct(err)} from the reference)"
            + (f"; {rich['note']}" if rich["note"] else "") + ".")


def richardson_lines(block: dict) -> list[str]:
    """The Richardson extrapolation of a ladder block (C_D, and St where the wake sheds)."""
    return [richardson_line(label, rich, err)
            for label, rich, err in (("C_D", block["richardson_cd"], block["err_extrapolated_cd"]),
                                     ("St", block["richardson_st"], block["err_extrapolated_st"])) if rich]


def unfinished_lines(rows: list[dict]) -> list[str]:
    return [f"- `{r['case']}`: {r['status']}" + (f" ({r['reason']})" if r.get("reason") else "")
            for r in rows if r.get("status") != "ok"]


def ladder_finest_lines(ladder: dict, prefix: str) -> list[str]:
    """The error of each ladder's finest finished level against the OpenFOAM reference."""
    out = []
    for re_, block in ladder.items():
        finished = [r for r in block["levels"] if r.get("err_cd") is not None]
        finest = finished[-1] if finished else None
        if finest and finest.get("err_cd") is not None:
            st = f", St {pct(finest['err_st'])}" if finest.get("err_st") is not None else ""
            out.append(f"{prefix}, Re {re_}: at D/dp = {finest['d_over_dp']:g} C_D is "
                       f"{pct(finest['err_cd'])} from the OpenFOAM reference{st}.")
    return out


def _rises(rows: list[dict]) -> str:
    """'15, 14 and 9 % at Re 20, 40 and 100' from rows of {re, rise}."""
    if not rows:
        return "–"
    values = and_list(f"{100 * r['rise']:.0f}" for r in rows)
    return f"{values} % at Re {and_list(r['re'] for r in rows)}"


def _header(data: dict, machine: str, revision: str, quick: bool) -> list[str]:
    flag = " --quick" if quick else ""
    L = [f"# taichi_sph validation report{' (quick set)' if quick else ''}", "",
         f"Written by `taichi-sph validate{flag}` from the runs it made; nothing is copied in by hand.",
         f"Machine: {machine}. Code revision: {revision}. Scheme: `paper` (Kia et al. 2012 as published)."]
    if "accurate" in data:
        L.append("Sections 1–5 are the scheme `paper`; section 6 is the scheme `accurate`, against the same "
                 "references and the targets of its issue (its missed targets are listed in section 5 too).")
    added = data.get("added_runs")
    if added:
        L.append("Runs made on their own (long rungs, resumed from checkpoints) and added with "
                 "`python -m taichi_sph_apps.validation_report DIR --add-run RUN_DIR`, each of exactly its "
                 "case's scene: " + ", ".join(f"{a['case']} (`{a['folder']}`)" for a in added) + ".")
    c = data["cost"]
    since = (f"; the {len(added)} run{'s' if len(added) != 1 else ''} added on their own (above) filled or "
             "replaced their cases' rows afterwards and are not in this count or sum" if added else "")
    L += [f"Cases: {c['finished']} of the {c['cases']} that the `validate` run writing this report held "
          f"finished there; their wall-clock times add up to {c['sum_wall_time_s'] / 60:.1f} min (the "
          f"runner runs cases side by side, so each case's wall time is measured while sharing the "
          f"machine){since}.", ""]
    return L


def _paper_table(data: dict) -> list[str]:
    ctx = data.get("context", {})
    g = ctx.get("paper_table")
    rises = ctx.get("channel_vs_unbounded", {"cd": [], "st": []})
    if g:
        title = (f"## 1. The paper's table (its channel: walls {g['width_d']:g} D apart, "
                 f"{walls_name(g['side_walls'])}, {g['inflow']} inflow, dp = {g['dp']:g} m, "
                 f"D/dp = {g['d_over_dp']:g})")
    else:
        title = "## 1. The paper's table"
    width = f"walls {g['width_d']:g} D apart" if g else "its walls"
    L = [title, "",
         "The paper compares with unbounded-cylinder experiments (Tritton 1959, Roshko 1954), which do not "
         f"match its confinement: {width} raise C_D by {_rises(rises['cd'])} and St by "
         f"{_rises(rises['st'])} even when they are free-slip (reference: {ref.CHANNEL_FREESLIP_SOURCE}; "
         "unbounded: the middle of the C_D range and the Williamson St of section 4). No published or "
         "mesh-converged solution exists for the paper's no-slip walls with a uniform inflow (boundary "
         "layers grow from the inlet, which raises C_D further), so the free-slip channel value is given "
         "beside it as the closest blockage-matched reference; the ladder in section 2 is run with free-slip "
         "walls so that it has an exact reference.", ""]
    L += table_head(["Re", "C_D", "(pressure + viscous)", "paper SPH", "err", "experiment (paper)", "err",
                     "free-slip channel ref", "St", "paper SPH", "err", "experiment (paper)", "err",
                     "free-slip ref", "status", "wall s"])
    for r in data["paper_table"]:
        L.append(table_row([
            r["re"], dec(r.get("cd")), f"({dec(r.get('cd_pressure'))} + {dec(r.get('cd_viscous'))})",
            dec(r["paper_cd"], 2), pct(r["err_cd_paper"]), dec(r["experiment_cd"], 2),
            pct(r["err_cd_experiment"]), dec(r["freeslip_cd"]), dec(r.get("st"), 4), dec(r["paper_st"]),
            pct(r["err_st_paper"]), dec(r["experiment_st"]), pct(r["err_st_experiment"]),
            dec(r["freeslip_st"], 4), r["status"], dec(r["wall_time_s"], 0)]))
    return L + ["", "St is '–' where the lift shows no shedding peak (steady wake).", ""]


def _start_text(starts: list[dict]) -> str:
    """The ladder levels' start-up, in seconds (damping steps and ramp steps times the time step)."""
    texts = [f"{s['damping_s']:.3g} s damping, {s['ramp_s']:.3g} s inflow ramp" for s in starts]
    if not texts:
        return ""
    if len(set(texts)) == 1:
        return f"Every level has the same physical start ({texts[0]})."
    by_level = dict.fromkeys(f"D/dp {s['d_over_dp']:g}: {t}" for s, t in zip(starts, texts))
    return "Start by level: " + "; ".join(by_level) + "."


def _richardson_text(g: dict) -> str:
    if g.get("levels") != 3:
        return f"Richardson extrapolation needs three levels; this ladder has {g.get('levels')}."
    if g.get("ratio") is None:
        return "The levels' refinement ratio is not constant: no Richardson extrapolation."
    return f"Richardson extrapolation uses the {count_word(g['levels'])} levels (ratio {g['ratio']:g})."


def _ladder(data: dict, plots: list[str]) -> list[str]:
    g = data.get("context", {}).get("ladder", {})
    walls = walls_name(g.get("side_walls", "free_slip"))
    prose = " ".join(t for t in (_start_text(g.get("start", [])), _richardson_text(g)) if t)
    L = ["## 2. Error against run time: resolution ladder in the free-slip channel", "",
         f"Same channel with {walls} side walls, reference {ref.CHANNEL_FREESLIP_SOURCE}. {prose}", ""]
    for re_, block in data["ladder"].items():
        rf = block["reference"]
        L += [f"### Re {re_} (reference C_D {rf['cd']}" + (f", St {rf['st']}" if rf.get("st") else "")
              + (f", L/D {rf['wake_length']}" if rf.get("wake_length") else "") + ")", ""]
        L += table_head(["D/dp", "particles", "steps", "wall s", "C_D", "err vs ref", "err vs Richardson",
                         "St", "err vs ref", "L/D", "status"])
        L += [table_row([f"{r['d_over_dp']:g}", count(r["particles"]), count(r["steps"]),
                         dec(r["wall_time_s"], 0), dec(r.get("cd"), 4), pct(r["err_cd"]),
                         pct(r["err_cd_vs_extrapolated"]), dec(r.get("st"), 4), pct(r["err_st"]),
                         dec(r.get("wake_length"), 2), r["status"]])
              for r in block["levels"]]
        L += [""] + richardson_lines(block) + [""]
    if "error_vs_runtime.png" in plots:
        L += ["![error against run time](error_vs_runtime.png)", ""]
    return L


def _windows(data: dict, plots: list[str]) -> list[str]:
    L = [f"### Statistical error against the averaging window (paper table runs, dp = "
         f"{num(data.get('paper_table_dp'), '{:g}')} m)", ""]
    note = " (extrapolated as T^-k from the two longest windows)"
    for re_, stats in data["window_statistics"].items():
        if not stats["windows"]:
            continue
        L += [f"Re {re_}: record of {stats['record_s']:.1f} s from t = {stats['start_s']:.1f} s, cut into "
              "windows of length T.", ""]
        L += table_head(["T [s]", "windows", "rel. spread of mean C_D", "rel. spread of St"])
        L += [table_row([f"{w['window_s']:g}", w["count"], pct(w["cd_rel_error"], 2),
                         pct(w.get("st_rel_error"), 2)]) for w in stats["windows"]]
        st = ""
        if re_ >= SHEDDING_RE:
            st = (f"; on St: {dec(stats['window_for_1pct_st_s'], 1)} s"
                  + (note if stats.get("st_extrapolated") else ""))
        L += ["", f"Window for ±1 % on mean C_D: {dec(stats['window_for_1pct_cd_s'], 2)} s"
              + (note if stats.get("cd_extrapolated") else "") + st + ".", ""]
    if "averaging_window.png" in plots:
        L += ["![averaging window](averaging_window.png)", ""]
    return L


def analytic_cells(group: str, r: dict) -> list[str]:
    """The table cells of one analytic level after 'L/dp': cost, the measured and exact values, L2 error."""
    cells = [count(r["particles"]), count(r["steps"]), dec(r["wall_time_s"], 1)]
    if group == "poiseuille":
        cells += [dec(r.get("u_centre"), 4), dec(r.get("u_centre_exact"), 4)]
    else:
        ratio = None if r.get("nu_effective") is None else r["nu_effective"] / r["nu"]
        cells += [dec(r.get("amplitude"), 4), dec(r.get("amplitude_exact"), 4), dec(ratio, 2)]
    return cells + [pct(r.get("l2_error"), 2)]


def analytic_head(group: str) -> list[str]:
    """The column names of :func:`analytic_cells`."""
    measured = ["u_centre", "exact"] if group == "poiseuille" else ["amplitude", "exact", "nu_eff / nu"]
    return ["particles", "steps", "wall s"] + measured + ["L2 error"]


def _analytic(data: dict) -> list[str]:
    L = ["## 3. Analytic scenes", ""]
    for group, title, note in ANALYTIC:
        block = data.get(group, {})
        if not block:
            continue
        L += [f"### {title}", "", f"{note}."]
        rows = [r for b in block.values() for r in b["levels"]]
        terms = next((r["active_terms"] for r in rows if r.get("active_terms")), None)
        if terms:
            L.append(f"Terms compiled for this scene: {', '.join(terms)} (everything else is absent from the "
                     "kernels).")
        L += [""] + table_head(["viscosity pairs", "L/dp"] + analytic_head(group))
        L += [table_row([pairs, r["n"]] + analytic_cells(group, r))
              for pairs, b in block.items() for r in b["levels"]]
        orders = ", ".join(f"{pairs} pairs {dec(b['order'], 2)}" for pairs, b in block.items())
        L += ["", f"Observed order of the L2 error against dp: {orders}.", ""]
    return L


def _unbounded(data: dict) -> list[str]:
    g = data.get("context", {}).get("unbounded")
    where = "The wide domain"
    if g:
        where = (f"{walls_name(g['side_walls']).capitalize()} side walls {g['width_d']:g} D apart (blockage "
                 f"{100 * g['blockage']:.3g} %), inlet {g['upstream_d']:g} D upstream")
    L = ["## 4. Wide domain against unbounded references", "",
         f"{where}; references: {ref.UNBOUNDED_SOURCE}.", ""]
    L += table_head(["Re", "D/dp", "C_D", "unbounded C_D", "err", "St", "Williamson", "err", "C_L amplitude",
                     "L/D", "ref L/D", "err", "status", "wall s"])
    for r in data["unbounded"]:
        wl = r.get("wake_length_ref")
        L.append(table_row([
            r["re"], f"{r['d_over_dp']:g}", dec(r.get("cd")), f"{r['cd_range'][0]}–{r['cd_range'][1]}",
            pct(r["err_cd_range"]), dec(r.get("st"), 4), dec(r["st_williamson"], 4), pct(r["err_st"]),
            dec(r.get("cl_amplitude")), dec(r.get("wake_length"), 2), DASH if not wl else f"{wl[0]}–{wl[1]}",
            pct(r.get("err_wake")), r["status"], dec(r["wall_time_s"], 0)]))
    return L + [""]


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
        if r.get("err_cd_paper") is not None and abs(r["err_cd_paper"]) > PAPER_MISS:
            out.append(f"Re {r['re']}: C_D {r['cd']:.3f} is {pct(r['err_cd_paper'])} from the paper's SPH "
                       f"value {r['paper_cd']} and {pct(r['err_cd_experiment'])} from the unbounded "
                       "experiment it quotes.")
        if r["re"] < SHEDDING_RE and r.get("st") is not None:
            out.append(f"Re {r['re']}: the wake sheds (St {r['st']:.3f}) where the flow should be steady.")
        if r["re"] >= SHEDDING_RE and r.get("status") == "ok" and r.get("st") is None:
            out.append(f"Re {r['re']}: no shedding detected where the wake should shed.")
    out += ladder_finest_lines(data["ladder"], "Free-slip channel")
    for group in ("poiseuille", "taylor_green"):
        for pairs, b in data.get(group, {}).items():
            fin = b["levels"][-1] if b["levels"] else None
            if fin and fin.get("l2_error") is not None:
                extra = ""
                if group == "taylor_green" and fin.get("nu_effective"):
                    extra = f"; the decay implies nu_eff = {fin['nu_effective'] / fin['nu']:.2f} nu"
                out.append(f"{group} ({pairs} pairs), finest level: L2 error {pct(fin['l2_error'], 1)}"
                           f"{extra}.")
    return out


def render_paper(data: dict, machine: str, revision: str, quick: bool, plots: list[str],
                 more_misses: list[str] = ()) -> list[str]:
    """The header and sections 1-5 as lines; ``more_misses`` (the accurate scheme's) join section 5."""
    L = _header(data, machine, revision, quick) + _paper_table(data) + _ladder(data, plots)
    L += _windows(data, plots) + _analytic(data) + _unbounded(data)
    unfinished = unfinished_lines(_all_rows(data))
    if unfinished:
        L += ["## Cases that did not finish", ""] + unfinished + [""]
    L += ["## 5. Where the method misses", ""]
    L += [f"- {line}" for line in misses(data) + list(more_misses)] + [""]
    return L
