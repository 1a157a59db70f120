"""The validation report's Markdown for the accurate scheme: section 6 (ladder, equal wall time, wide domain,
confinement, ablation, analytic scenes, Schafer-Turek 2D-1, unfinished cases) and its missed targets for
section 5, written from the report's data only (the targets' tolerances and the wide domain's width
included).
"""
from __future__ import annotations

from taichi_sph.diagnostics import ST_BAND

from . import references as ref
from .validation_eval_accurate import ABLATION_TIE, CL_AMPLITUDE_RE, TARGETS, cl_amplitude_reference
from .validation_format import (DASH, abs_pct, count, dec, fraction, num, pass_mark, pct, table_head,
                                table_row, wall)
from .validation_markdown import (analytic_cells, analytic_head, ladder_finest_lines, richardson_line,
                                  richardson_lines, unfinished_lines)

_YES = {None: DASH, True: "yes", False: "no"}


CL_AMPLITUDE_NOTE = (
    "C_L amplitude: where a reference has one, the run's amplitude in the shedding band (sqrt 2 "
    f"times the rms of C_L at St {ST_BAND[0]}-{ST_BAND[1]}, what a run's own printed comparison "
    "uses), '(raw)' where the run's summary has no band amplitude (it predates it): the half "
    "peak-to-peak of C_L smoothed over D/(4U), which also carries the particle noise above the "
    "band; without a reference, that raw value (a steady wake's lift noise).")


def cl_amplitude_cell(row: dict) -> str:
    """The C_L amplitude a row's error was computed from (CL_AMPLITUDE_NOTE)."""
    measure = row.get("cl_amplitude_compared_as", "cl_amplitude")
    if row.get("err_cl_amplitude") is None:
        return dec(row.get("cl_amplitude"))
    return dec(row.get(measure)) + ("" if measure == "cl_amplitude_band" else " (raw)")


def _ladder_timing_line(timing: dict, re_) -> list[str]:
    """What the case set asked of this Re's rungs (the report context's ``accurate_ladder_timing``,
    keyed by Re), as a line and a blank; nothing for a report stored without it."""
    t = timing.get(re_)
    if not t:
        return []
    t_end, window = t["t_end_s"], t["average_window_s"]
    return [f"The cases run to t = {t_end:g} s and average over t = {t_end - window:g}-{t_end:g} s at a "
            f"step of {t['step_h_over_c0']:.2g} h/c0; 'window s' is each run's own, from its summary ('–': "
            "a row stored before the rows kept it).", ""]


def window_cell(row: dict) -> str:
    """The averaging window of a row's means, t = from-to s ('–' for a row stored before rows kept it)."""
    a, b = row.get("average_from_s"), row.get("average_to_s")
    return "–" if a is None or b is None else f"{a:.0f}-{b:.0f}"


def _wide_d(data_or_context: dict) -> str:
    """The side-wall spacing of the wide domain, '40 D', from the accurate wide domain's scene."""
    ctx = data_or_context.get("context", data_or_context)
    g = ctx.get("accurate_unbounded") or ctx.get("unbounded")
    return f"{g['width_d']:g} D" if g else "the wide domain"


def _render_ladder(acc: dict, timing: dict) -> list[str]:
    cl_res = [str(re_) for re_, b in acc["ladder"].items() if b["reference"].get("cl_amplitude")]
    cl_at = f"at Re {', '.join(cl_res)}" if cl_res else "where it has one"
    L = ["### 6.1 Resolution ladder in the free-slip channel", "",
         f"The paper ladder's channel, start and reference ({ref.CHANNEL_FREESLIP_SOURCE}); C_D split into "
         "its pressure and viscous parts, each against the reference's split; C_L amplitude against the "
         f"reference {cl_at}. Target: the finest rung within "
         f"{100 * TARGETS['finest_vs_richardson']:.0f} % of the Richardson value. {CL_AMPLITUDE_NOTE}", ""]
    if not acc["ladder"]:
        return L + ["No accurate-scheme ladder cases in this set.", ""]
    for re_, block in acc["ladder"].items():
        rf = block["reference"]
        L += [f"#### Re {re_} (reference C_D {rf['cd']} = {rf['cd_pressure']} + {rf['cd_viscous']}"
              + (f", St {rf['st']}, C_L amplitude {rf['cl_amplitude']}" if rf.get("st") else "") + ")", ""]
        L += _ladder_timing_line(timing, re_)
        L += table_head(["D/dp", "particles", "steps", "wall s", "window s", "C_D", "err", "C_D pressure",
                         "err", "C_D viscous", "err", "err vs Richardson", "St", "err", "C_L amplitude",
                         "err", "L/D", "status"])
        L += [table_row([f"{r['d_over_dp']:g}", count(r["particles"]), count(r["steps"]), wall(r),
                         window_cell(r), dec(r.get("cd"), 4), pct(r["err_cd"]), dec(r.get("cd_pressure")),
                         pct(r["err_cd_pressure"]), dec(r.get("cd_viscous")), pct(r["err_cd_viscous"]),
                         pct(r["err_cd_vs_extrapolated"]), _st_cell(r), pct(r["err_st"]),
                         cl_amplitude_cell(r), pct(r["err_cl_amplitude"]), dec(r.get("wake_length"), 2),
                         r["status"]]) for r in block["levels"]]
        L += [""]
        if block.get("richardson_d_over_dp"):
            used = ", ".join(f"{d:g}" for d in block["richardson_d_over_dp"])
            ratios = ", ".join(f"{r:.3f}" for r in block["refinement_ratios"])
            L.append(f"Richardson extrapolation over D/dp {used} (refinement ratios {ratios}; unequal "
                     "ratios solved for the order as in Celik et al. 2008, J. Fluids Eng. 130:078001).")
        L += richardson_lines(block)
        for key, label in (("cd_pressure", "C_D pressure"), ("cd_viscous", "C_D viscous")):
            rich = block.get(f"richardson_{key}")
            if rich:
                L.append(richardson_line(label, rich, rich["error"]))
        shares = [f"{100 * r['viscous_share']:.1f} % at D/dp {r['d_over_dp']:g}" for r in block["levels"]
                  if r.get("viscous_share") is not None]
        if shares:
            L.append(f"Viscous share of C_D: {', '.join(shares)}; the reference's "
                     f"{100 * rf['cd_viscous'] / rf['cd']:.1f} %.")
        unfinished = [f"D/dp {r['d_over_dp']:g} {r['status']}" for r in block["levels"]
                      if r["status"] != "ok"]
        if unfinished:
            L.append(f"Unfinished levels: {', '.join(unfinished)} (reasons in 6.8).")
        fv = block["finest_vs_richardson"]
        for key, label in (("cd", "C_D"), ("st", "St")):
            if key in fv:
                t = fv[key]
                L.append(f"Finest rung (D/dp {fv['d_over_dp']:g}) {label} against the Richardson value: "
                         + (f"{pct(t['error'], 2)}, {pass_mark(t)} (target ±{100 * t['tolerance']:.0f} %)."
                            if t["error"] is not None else f"not checked: {t['why']}."))
        L += _convergence_lines(block.get("convergence", {}))
        L.append("")
    return L


def _convergence_lines(convergence: dict) -> list[str]:
    """One line per quantity: the finest rung and the extrapolated value against the reference, and
    the observed order, each against the issue's target."""
    lines = []
    for key, label in (("cd", "C_D"), ("st", "St")):
        c = convergence.get(key)
        if not c:
            continue
        f, e, o = c["finest"], c["extrapolated"], c["order"]
        finest = (f"finest rung (D/dp {f['d_over_dp']:g}) {pct(f['error'], 2)} from the reference, "
                  f"{pass_mark(f)}" if f["error"] is not None else "finest rung: not finished")
        extrapolated = (f"extrapolated {pct(e['error'], 2)}, {pass_mark(e)}" if e["error"] is not None
                        else f"extrapolated: none ({e['why']})")
        order = (f"observed order {o['order']:.2f}, {'pass' if o['pass'] else 'miss'}"
                 if o["order"] is not None else "observed order: none")
        parts = [finest, extrapolated, order]
        lines.append(f"Convergence targets, {label} (reference ±{100 * f['tolerance']:.0f} %, order "
                     f"{o['range'][0]:g}-{o['range'][1]:g}): " + "; ".join(parts) + ".")
    return lines


def _render_equal_time(acc: dict, plots: list[str]) -> list[str]:
    et = acc["equal_time"]
    target = fraction(et["target"])
    L = ["### 6.2 Error against run time, both schemes", ""]
    if "error_vs_runtime_schemes.png" in plots:
        L += ["![error against run time, both schemes](error_vs_runtime_schemes.png)", ""]
    L += ["Wall times are those of the validation runs on the machine named above (cases run side by "
          "side).", ""]
    L += table_head(["Re", "quantity", "accurate D/dp", "wall s", "accurate abs(error)",
                     "paper abs(error) at that wall time", "ratio", f"target ≤ {target}"])
    for r in et["rows"]:
        paper = r["paper_error_at_equal_time"]
        paper = r["how"] if paper is None else abs_pct(paper)
        L.append(table_row([r["re"], r["quantity"], f"{r['d_over_dp']:g}", wall(r),
                            abs_pct(r["accurate_error"]), paper, dec(r["ratio"], 2),
                            pass_mark({"pass": r["pass"]})]))
    L.append("")
    if et["compared"]:
        L.append(f"At equal wall time the accurate scheme's error is {et['min_ratio']:.2f} to "
                 f"{et['max_ratio']:.2f} times the paper scheme's (median {et['median_ratio']:.2f}) over "
                 f"{et['compared']} comparison(s); {et['within_target']} of {et['compared']} meet the target "
                 f"of at most {target}.")
    else:
        L.append("No comparison at equal wall time yet: no finished accurate-scheme ladder run lies within "
                 "the paper ladder's range of wall times.")
    return L + ["", f"How: {et['method']}.", ""]


def _st_cell(row: dict) -> str:
    """St with its uncertainty (half the frequency bin of the window, or the halves' spread) where
    the run's summary gives one: an error below it is not resolved by the run."""
    unc = row.get("st_uncertainty")
    return dec(row.get("st"), 4) + (f" ± {unc:.4f}" if unc is not None and row.get("st") is not None else "")


def _render_unbounded(acc: dict, wide_d: str) -> list[str]:
    lo, hi = ref.UNBOUNDED_CL_AMPLITUDE_RE100
    cl_ref = f"{cl_amplitude_reference():g}"
    L = ["### 6.3 Wide domain against unbounded references", "",
         f"The wide domain of section 4 (side walls {wide_d} apart); references: {ref.UNBOUNDED_SOURCE}; "
         f"C_L amplitude at Re {CL_AMPLITUDE_RE} {lo}-{hi} (Park et al. 1998). Targets: C_D within "
         f"{100 * TARGETS['unbounded_cd']:.0f} % and L/D within "
         f"{100 * TARGETS['unbounded_wake_length']:.0f} % of the range (error to its nearer end, 0 inside), "
         f"St (± its uncertainty, where the run gives one) within {100 * TARGETS['unbounded_st']:.0f} % "
         "of the Williamson fit, C_L amplitude within "
         f"{100 * TARGETS['unbounded_cl_amplitude']:.0f} % of {cl_ref}. {CL_AMPLITUDE_NOTE}", ""]
    if not acc["unbounded"]:
        return L + ["No accurate-scheme wide-domain cases in this set.", ""]
    L += table_head(["Re", "D/dp", "C_D", "unbounded C_D", "err", "C_D target", "St", "Williamson", "err",
                     "St target", "C_L amplitude", "ref", f"err vs {cl_ref}", "C_L target", "L/D", "ref L/D",
                     "err", "L/D target", "status", "wall s"])
    for r in acc["unbounded"]:
        t, wl, cl = r["targets"], r.get("wake_length_ref"), r.get("cl_amplitude_ref")
        L.append(table_row([
            r["re"], f"{r['d_over_dp']:g}", dec(r.get("cd")), f"{r['cd_range'][0]}–{r['cd_range'][1]}",
            pct(r["err_cd_range"]), pass_mark(t.get("cd")), _st_cell(r), dec(r["st_williamson"], 4),
            pct(r["err_st"]), pass_mark(t.get("st")), cl_amplitude_cell(r),
            DASH if not cl else f"{cl[0]}–{cl[1]}", pct(r.get("err_cl_amplitude")),
            pass_mark(t.get("cl_amplitude")), dec(r.get("wake_length"), 2),
            DASH if not wl else f"{wl[0]}–{wl[1]}", pct(r.get("err_wake_range")),
            pass_mark(t.get("wake_length")), r["status"], wall(r)]))
    return L + [""]


def _render_confinement(acc: dict, wide_d: str) -> list[str]:
    conf = acc["confinement"]
    if conf is None:
        return []
    L = ["### 6.4 Confinement", "",
         f"Re {', '.join(str(x) for x in conf['re'])} in the wide domain with its free-slip side walls "
         "moved; everything else as in 6.3.", ""]
    L += table_head(["side walls apart", "blockage D/W", "C_D", "(pressure + viscous)", f"change vs {wide_d}",
                     "unbounded C_D", "err", "L/D", "status", "wall s"])
    for r in conf["rows"]:
        L.append(table_row([
            f"{r['width_d']:g} D", f"{100 * r['blockage']:.2f} %", dec(r.get("cd"), 4),
            f"({dec(r.get('cd_pressure'))} + {dec(r.get('cd_viscous'))})", pct(r["change_cd_vs_40d"], 2),
            f"{r['cd_range'][0]}–{r['cd_range'][1]}", pct(r["err_cd_range"]), dec(r.get("wake_length"), 2),
            r["status"], wall(r)]))
    t = conf["target"]
    change = "– (a case is not finished; see 6.8)."
    if t["error"] is not None:
        change = (f"{pct(t['error'], 2)}: {pass_mark(t)} (target: confinement moves C_D by less than "
                  f"{100 * t['tolerance']:.0f} %).")
    return L + ["", f"From {wide_d} to {conf['widest_d']:g} D apart C_D changes by {change}", ""]


def _render_ablation(acc: dict) -> list[str]:
    ab = acc["ablation"]
    if ab is None:
        return []
    base = ab["baseline"] or {}
    L = ["### 6.5 Ablation: each ingredient off in turn", "",
         f"Re {ab['re']} in the free-slip channel at D/dp = {ab['d_over_dp']:g}; the baseline is the ladder "
         f"case `{base.get('case', '–')}` (all ingredients on). Errors against "
         f"{ref.CHANNEL_FREESLIP_SOURCE}; changes are relative to the baseline. {CL_AMPLITUDE_NOTE}", ""]
    L += table_head(["ingredient off", "what the switch does", "C_D", "err", "change", "St", "err", "change",
                     "C_L amplitude", "err", "change", "wall s", "change", "status"])
    L.append(table_row(["(baseline)", "all on", dec(base.get("cd"), 4), pct(base.get("err_cd")), DASH,
                        _st_cell(base), pct(base.get("err_st")), DASH, cl_amplitude_cell(base),
                        pct(base.get("err_cl_amplitude")), DASH, wall(base), DASH,
                        base.get("status", "missing")]))
    L += [table_row([r["off"], r["switch"], dec(r.get("cd"), 4), pct(r["err_cd"]), pct(r["change_cd"]),
                     _st_cell(r), pct(r["err_st"]), pct(r["change_st"]), cl_amplitude_cell(r),
                     pct(r["err_cl_amplitude"]), pct(r["change_cl_amplitude"]), wall(r),
                     pct(r["change_wall_time_s"], 0), r["status"]]) for r in ab["rows"]]
    L += ["", f"Whether each ingredient helps (|error| with it against without it; closer than "
          f"{100 * ABLATION_TIE:.1f} % points counts as no clear difference):", ""]
    return L + [f"- {r['verdict']['sentence']}" for r in ab["rows"]] + [""]


def _paper_l2(block: dict, n: int) -> str:
    """The paper scheme's L2 errors at L/dp = n, by viscosity-pair variant."""
    vals = [f"{pct(r.get('l2_error'), 2)} ({pairs})" for pairs, b in block.items() for r in b["levels"]
            if r["n"] == n]
    return ", ".join(vals) or DASH


def _render_analytic(data: dict) -> list[str]:
    acc = data["accurate"]
    L = []
    for group, title in (("poiseuille", "Plane Poiseuille flow from rest"),
                         ("taylor_green", "Taylor–Green vortex")):
        block = acc[group]
        if not block["levels"]:
            continue
        L += [f"#### {title}, accurate scheme (same scenes and measures as section 3)", ""]
        terms = next((r["active_terms"] for r in block["levels"] if r.get("active_terms")), None)
        if terms:
            L += [f"Terms compiled for this scene: {', '.join(terms)}.", ""]
        L += table_head(["L/dp"] + analytic_head(group) + ["paper scheme L2 error"])
        L += [table_row([r["n"]] + analytic_cells(group, r) + [_paper_l2(data[group], r["n"])])
              for r in block["levels"]]
        paper = ", ".join(f"{pairs} pairs {dec(b['order'], 2)}" for pairs, b in data[group].items())
        L += ["", f"Observed order of the L2 error against dp: accurate scheme {dec(block['order'], 2)}"
              + (f"; paper scheme {paper}" if paper else "") + ".", ""]
    return (["### 6.6 Analytic scenes", ""] + L) if L else []


def _render_schafer_turek(acc: dict) -> list[str]:
    rows = acc["schafer_turek"]
    if not rows:
        return []
    st = ref.SCHAFER_TUREK_2D1
    la = st["recirculation_length_m"]
    L = ["### 6.7 Schäfer–Turek benchmark 2D-1", "",
         f"Reference: {ref.SCHAFER_TUREK_SOURCE}; value (range): C_D {st['cd'][0]} "
         f"({st['cd'][1]}–{st['cd'][2]}), C_L {st['cl'][0]} ({st['cl'][1]}–{st['cl'][2]}), L_a {la[0]} m "
         f"({la[1]}–{la[2]}). C_L is the mean lift; L_a is the recirculation length behind the cylinder's "
         "rear surface, L/D of the steady wake (as in the tables above) times D.", ""]
    L += table_head(["scheme", "D/dp", "C_D", "err", "in range", "C_L", "err", "in range", "L_a [m]", "err",
                     "in range", "status", "wall s"])
    L += [table_row([r["scheme"], f"{r['d_over_dp']:g}", dec(r.get("cd"), 4), pct(r["err_cd"]),
                     _YES[r["in_range_cd"]], dec(r.get("cl"), 4), pct(r["err_cl"]), _YES[r["in_range_cl"]],
                     dec(r.get("recirculation_length_m"), 4), pct(r["err_recirculation_length_m"]),
                     _YES[r["in_range_recirculation_length_m"]], r["status"], wall(r)]) for r in rows]
    return L + [""]


def _accurate_rows(acc: dict) -> list[dict]:
    """Every accurate-scheme case row once (the confinement table repeats the wide-domain row)."""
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


def render_accurate(data: dict, plots: list[str]) -> list[str]:
    """Section 6 of the report: the accurate scheme against the same references and the issue's targets."""
    acc = data["accurate"]
    wide_d = _wide_d(data)
    L = ["## 6. The accurate scheme (`scheme = \"accurate\"`)", "",
         "Morris laminar viscosity, Adami dummy walls and body, delta-SPH density diffusion, Lind particle "
         "shifting, a non-reflecting outlet and a background pressure; each is switched off in turn in 6.5. "
         "Targets are the issue's; 'miss' marks a missed target, '–' one that cannot be checked yet.", ""]
    timing = data.get("context", {}).get("accurate_ladder_timing", {})
    L += _render_ladder(acc, timing) + _render_equal_time(acc, plots) + _render_unbounded(acc, wide_d)
    L += _render_confinement(acc, wide_d) + _render_ablation(acc) + _render_analytic(data)
    L += _render_schafer_turek(acc)
    unfinished = unfinished_lines(_accurate_rows(acc))
    if unfinished:
        L += ["### 6.8 Accurate-scheme cases that did not finish", ""] + unfinished + [""]
    return L


def _ladder_checks(acc: dict) -> list[tuple]:
    """(scheme, label, passed, text) of the finest-rung-against-Richardson and equal-time targets."""
    checks = []
    for re_, block in acc["ladder"].items():
        fv = block["finest_vs_richardson"]
        for key, name in (("cd", "C_D"), ("st", "St")):
            if key in fv:
                t = fv[key]
                checks.append(("Accurate scheme", f"ladder Re {re_} finest {name} vs Richardson", t["pass"],
                               f"D/dp {fv['d_over_dp']:g} is {pct(t['error'], 2)} from the Richardson value "
                               f"(target ±{100 * t['tolerance']:.0f} %)"))
    et = acc["equal_time"]
    for r in et["rows"]:
        label = f"equal-time ratio {r['quantity']} Re {r['re']} D/dp {r['d_over_dp']:g}"
        text = (f"|error| {abs_pct(r['accurate_error'])} in {r['wall_time_s']:.0f} s is "
                f"{dec(r['ratio'], 2)} times the paper scheme's {abs_pct(r['paper_error_at_equal_time'])} "
                f"at the same wall time (target at most {fraction(et['target'])})")
        checks.append(("Accurate scheme", label, r["pass"], text))
    if not et["rows"]:
        checks.append(("Accurate scheme", "equal-time ratio", None, ""))
    return checks


def _wide_domain_checks(acc: dict, wide_d: str) -> list[tuple]:
    """(scheme, label, passed, text) of the wide-domain and confinement targets."""
    names = {"cd": "C_D", "st": "St", "cl_amplitude": "C_L amplitude", "wake_length": "L/D"}
    errs = {"cd": "err_cd_range", "st": "err_st", "cl_amplitude": "err_cl_amplitude",
            "wake_length": "err_wake_range"}
    checks = []
    for r in acc["unbounded"]:
        for key, t in r["targets"].items():
            text = t["why"] or (f"{names[key]} is {pct(r.get(errs[key]))} from the unbounded reference "
                                f"(target ±{100 * t['tolerance']:.0f} %)")
            checks.append(("Accurate scheme", f"wide domain Re {r['re']} {names[key]}", t["pass"], text))
    if acc["confinement"]:
        t = acc["confinement"]["target"]
        checks.append(("Accurate scheme", "confinement", t["pass"],
                       f"C_D moves {pct(t['error'], 2)} from {wide_d} to "
                       f"{acc['confinement']['widest_d']:g} D apart (target < {100 * t['tolerance']:.0f} %)"))
    return checks


def _schafer_turek_checks(acc: dict) -> list[tuple]:
    """(scheme, label, passed, text): each Schafer-Turek value inside the benchmark's range or not."""
    checks = []
    for r in acc["schafer_turek"]:
        for key, label in (("cd", "C_D"), ("cl", "C_L"), ("recirculation_length_m", "L_a")):
            value, lo, hi = r[f"{key}_ref"]
            text = (f"{label} {num(r.get(key), '{:.4g}')} is {pct(r[f'err_{key}'])} from {value}, "
                    f"outside {lo}–{hi}")
            name = f"Schafer-Turek 2D-1 D/dp {r['d_over_dp']:g} {label}"
            checks.append((f"{r['scheme'].capitalize()} scheme", name, r[f"in_range_{key}"], text))
    return checks


def misses_accurate(acc: dict, context: dict | None = None) -> list[str]:
    """The accurate scheme's missed targets, and those that cannot be checked yet, from the numbers
    (``context``: the report's data["context"], for the wide domain's width)."""
    out = ladder_finest_lines(acc["ladder"], "Accurate scheme, free-slip channel")
    checks = (_ladder_checks(acc) + _wide_domain_checks(acc, _wide_d(context or {}))
              + _schafer_turek_checks(acc))
    out += [f"{scheme}, {label}: {text}." for scheme, label, passed, text in checks if passed is False]
    out += [f"Accurate scheme, ablation: {r['verdict']['sentence']}"
            for r in (acc["ablation"] or {}).get("rows", []) if r["verdict"]["does not help"]]
    unchecked = [label + ("" if scheme == "Accurate scheme" else f" ({scheme.lower()})")
                 for scheme, label, passed, _ in checks if passed is None]
    if unchecked:
        out.append("Section 6 targets that cannot be checked yet (a case not finished or not run, or no "
                   f"Richardson value; the tables say which): {'; '.join(unchecked)}.")
    return out
