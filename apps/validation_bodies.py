"""The validation report's bodies section (issue 14): each body scene against its published or
exact reference, with the issue's targets (C_D and mean C_L within 5 %, St within 3 %)."""
from __future__ import annotations

from taichi_sph.diagnostics import half_bin_strouhal, wake_shedding

from . import references as ref
from .validation_eval import rel
from .validation_format import DASH, abs_pct, dec, pct, table_head, table_row, wall
from .validation_io import CaseOutputs

TARGETS = {"cd": 0.05, "cl_mean": 0.05, "st": 0.03}
SET_UP = {"rotating": "spin α = {spin:g}, free-slip walls 16 D apart",
          "oscillating": "heave A = 0.25 D, f = 0.9 f0, free-slip walls 16 D apart",
          "tandem": "two cylinders 3 D apart, free-slip walls 16 D apart",
          "square": "square in a no-slip channel, blockage 1/8, parabolic inflow, Re 66.7 on U"}


def _reference(case, summary: dict) -> tuple[dict, str | None]:
    """(reference values, source) of a body case: the OpenFOAM grid solution of its own channel
    for the spinning cylinder (Stojkovic's unbounded table at a spin without one) and the tandem
    pair (the upstream cylinder's C_D, the pair's St), the forcing's f D / U for the heaving
    one, and for the square in a channel the midpoint of its grid solution's two mesh families."""
    kind = case.meta["kind"]
    if kind == "rotating":
        grid = ref.ROTATING_CHANNEL_RE100.get(case.meta["spin"])
        if grid is not None:
            return dict(grid), ref.CYLINDERS_CHANNEL_SOURCE
        return ref.ROTATING_RE100[case.meta["spin"]], ref.ROTATING_SOURCE
    if kind == "oscillating":
        return {"st": summary.get("heave_st")}, ref.LOCK_IN_SOURCE
    if kind == "square":
        return {k: ref.SQUARE_CHANNEL_RE100[k] for k in ("cd", "st")}, ref.SQUARE_CHANNEL_SOURCE
    if kind == "tandem":
        return {k: ref.TANDEM_CHANNEL_RE100[k] for k in ("cd", "st")}, ref.CYLINDERS_CHANNEL_SOURCE
    return {}, None


def body_row(case, io: CaseOutputs) -> dict:
    """A body case's coefficients (each body's where there are several), reference and errors."""
    row = io.base(case)
    summary = io.summary(case) if io.ok(case) else {}
    row.update({k: summary.get(k)
                for k in ("cd", "cl_mean", "st", "st_uncertainty", "st_source", "heave_st")})
    scene = case.resolved()
    row["d_over_dp"] = scene.body.diameter / scene.dp
    row["bodies"] = [{k: b.get(k) for k in ("name", "cd", "cl_mean", "st", "st_uncertainty")}
                     for b in summary.get("bodies", [])]
    if row["st"] is None:   # several bodies in a run from before the summary's St was the wake's
        wake = wake_shedding(summary.get("bodies", []))
        row.update({k: wake[k] for k in ("st", "st_uncertainty", "st_source") if k in wake})
    values, source = _reference(case, summary)
    row["reference"], row["source"] = values, source
    # the St error that the run's averaging window resolves: its St uncertainty (at least half the
    # spectral bin, 1 / (2 T) in frequency) over the reference; for a run from before the summary
    # had one, that half bin from its window (marked: a floor)
    row["st_half_bin_only"] = row.get("st_uncertainty") is None and row.get("st") is not None
    if row["st_half_bin_only"] and summary.get("average_to_s") is not None:
        row["st_uncertainty"] = half_bin_strouhal(summary["average_to_s"] - summary["average_from_s"],
                                                  scene.body.diameter, scene.u_ref)
    row["st_resolved"] = rel_uncertainty(row.get("st_uncertainty"), values.get("st"))
    for key, tolerance in TARGETS.items():
        err = rel(row.get(key), values.get(key))
        row[f"err_{key}"] = err
        row[f"pass_{key}"] = None if err is None else abs(err) <= tolerance
    if case.meta["kind"] == "rotating" and source != ref.ROTATING_SOURCE:   # the published, unbounded values
        published = ref.ROTATING_RE100[case.meta["spin"]]
        row["published"] = {key: rel(row.get(key), published[key]) for key in TARGETS}
    return row


def rel_uncertainty(uncertainty, reference) -> float | None:
    """An uncertainty relative to the reference value, None where either is missing or zero."""
    if uncertainty is None or not reference:
        return None
    return abs(uncertainty / reference)


def body_rows(cases, io: CaseOutputs) -> list[dict]:
    return [body_row(c, io) for c in cases]


def render_bodies(rows: list[dict]) -> list[str]:
    """Section 7: one row per body case; the errors against the references with pass or miss."""
    def cell(row, key):
        err, ok = row.get(f"err_{key}"), row.get(f"pass_{key}")
        return DASH if err is None else f"{pct(err)} {'pass' if ok else 'miss'}"

    L = ["## 7. Bodies (accurate scheme)", "",
         "The body scenes of `assets/scenes/` as shipped (D/dp 10 in the free stream), and the two "
         "whose C_D misses its target there again at D/dp 15 (cases `_D15`, run on their own; "
         "docs/bodies.md has the set-ups and the analysis). Targets: C_D and mean C_L within "
         f"{100 * TARGETS['cd']:.0f} %, St within {100 * TARGETS['st']:.0f} % of the reference; "
         "'–' where no reference value was found in a text we could read. 'St resolved to': "
         "the run's St uncertainty (half the frequency bin of its averaging window, 1 / (2 T)) over "
         "the reference; an St error below it is not resolved by the run (*: a run from before "
         "the summary gave St an uncertainty, so the half bin of its window alone).", ""]
    L += table_head(["case", "set-up", "D/dp", "wall s", "C_D", "ref.", "err", "mean C_L", "ref.", "err",
                     "St", "ref.", "err", "St resolved to", "status"])
    for r in rows:
        rf = r["reference"]
        L.append(table_row([r["case"], SET_UP[r["kind"]].format(**r), f"{r['d_over_dp']:g}", wall(r),
                            dec(r.get("cd"), 3), dec(rf.get("cd"), 3), cell(r, "cd"),
                            dec(r.get("cl_mean"), 3), dec(rf.get("cl_mean"), 3), cell(r, "cl_mean"),
                            dec(r.get("st"), 4), dec(rf.get("st"), 4), cell(r, "st"),
                            DASH if r.get("st_resolved") is None else
                            f"± {abs_pct(r['st_resolved'])}" + ("*" if r["st_half_bin_only"] else ""),
                            r["status"]]))
    L.append("")
    for r in rows:
        if len(r["bodies"]) > 1:
            L.append(f"{r['case']}, each body: " + "; ".join(
                f"{b['name']} C_D {dec(b['cd'], 3)}, mean C_L {dec(b['cl_mean'], 3)}, St {dec(b['st'], 4)}"
                for b in r["bodies"]) + ".")
        if r.get("st_source") and r["st_source"] != "lift":
            L.append(f"{r['case']}: St from the {r['st_source']}.")
        if r.get("published"):
            e = r["published"]
            L.append(f"{r['case']} against {ref.ROTATING_SOURCE}: C_D {pct(e['cd'])}, mean C_L "
                     f"{pct(e['cl_mean'])}, St {pct(e['st'])} (the difference includes the channel's "
                     "confinement).")
    sources = sorted({r["source"] for r in rows if r["source"]})
    L += [f"References: {'; '.join(sources)}." if sources else "", ""]
    unfinished = [r for r in rows if r["status"] != "ok"]
    if unfinished:
        L += [f"- `{r['case']}`: {r['status']}" + (f" ({r['reason']})" if r.get("reason") else "")
              for r in unfinished] + [""]
    return L
