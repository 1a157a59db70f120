"""``taichi-sph converge RUN_DIR RUN_DIR RUN_DIR ...``: a grid-convergence study of finished runs.

The runs must be one scene at different particle spacings (the start-up may be given in steps: it is
compared in seconds). Each coefficient of their summaries gets, over the finest three runs, the
observed order and the Richardson extrapolation at the runs' own refinement ratios (Richardson 1911;
unequal ratios solved as in Celik et al. 2008, J. Fluids Eng. 130:078001), and the fine-grid
convergence index GCI = 1.25 |f2 - f3| / |f3| / (r^p - 1) (Roache 1998, the factor of safety of
three grids). A coefficient whose two differences are both below the runs' own uncertainty of it
(the window mean's for C_D, half a frequency bin for St) gets no order: the runs do not resolve
the change. Where the runs were compared with a reference, the finest run's and the extrapolated
value's errors against it are given too; each run's cost (wall seconds over all its legs) is in the
table, for error against run time.
"""
from __future__ import annotations

import hashlib
import json
import math
import sys
import textwrap
from pathlib import Path

from taichi_sph.scene import SceneError, dotted_keys, scene_from_dict

from .outputs import write_json
from .validation_eval import ladder_richardson, richardson_levels, richardson_ratios
from .validation_format import table_head, table_row

GCI_SAFETY_FACTOR = 1.25   # Roache (1998) for a study of three or more grids
# (summary key, label, the key of its own uncertainty in a summary)
QUANTITIES = (("cd", "C_D", "cd_uncertainty"), ("cd_pressure", "C_D pressure", None),
              ("cd_viscous", "C_D viscous", None), ("cl_mean", "mean C_L", None),
              ("st", "St", "st_uncertainty"), ("cl_amplitude_band", "C_L amplitude (shedding band)", None),
              ("wake_length", "L/D", None))
STEP_KEYS = ("start.damping_steps", "start.ramp_steps")   # a count of steps: compared in seconds
# compared through the start in seconds and the time-step rule, or of no weight
STEP_RULE_KEYS = ("sph.courant", "dt")
IGNORED_KEYS = {"dp", *STEP_KEYS, *STEP_RULE_KEYS, "start.damping_time", "start.ramp_time", "name",
                "output.progress_every_s"}
MIN_REFINEMENT_RATIO = 1.3   # Celik et al. (2008): below it the order is sensitive to the runs' scatter
LIFT_BY_SYMMETRY = "cl_mean"   # zero by symmetry for a fixed body symmetric about its centreline
SHEDDING_ONLY = "cl_amplitude_band"   # a steady wake's is particle noise, not a converging quantity


class ConvergeError(ValueError):
    """Input that does not make a convergence study (said in one line)."""


def add_converge_parser(sub) -> None:
    p = sub.add_parser("converge", help="observed order, Richardson extrapolation and GCI of runs of one "
                                        "scene at three or more spacings")
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR",
                   help="folders (or summary.json files) of finished runs of one scene at different dp, "
                        "or one `taichi-sph sweep` folder whose grids include dp (a study per ladder)")
    p.add_argument("--json", type=Path, default=None, metavar="FILE", help="also write the study as JSON")
    p.add_argument("--png", type=Path, default=None, metavar="FILE",
                   help="also plot each coefficient against dp/D, with its extrapolation and reference")


def _number(value, what: str, file) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ConvergeError(f"{file}: {what} is {value!r}, not a number") from None
    if not math.isfinite(out):
        raise ConvergeError(f"{file}: {what} is {value!r}, not a finite number")
    return out


def load_run(path: Path) -> dict:
    """A finished run's summary with its scene completed to today's keys (:func:`scene_from_dict`),
    its own step counts of the start-up as stored and its step in units of today's CFL limit."""
    file = path / "summary.json" if path.is_dir() else path
    try:
        summary = json.loads(file.read_text())
    except OSError as exc:
        raise ConvergeError(f"{file}: cannot read ({exc.strerror})") from None
    except ValueError:
        raise ConvergeError(f"{file}: not a JSON summary") from None
    if not isinstance(summary, dict) or not isinstance(summary.get("scene"), dict):
        raise ConvergeError(f"{file}: not a run's summary (no scene)")
    if summary.get("status") != "ok":
        raise ConvergeError(f"{file}: the run did not finish (status {summary.get('status')!r})")
    try:
        scene = scene_from_dict(summary["scene"])
    except SceneError as exc:
        raise ConvergeError(f"{file}: {exc}") from None
    if summary.get("dt_s") is None:
        raise ConvergeError(f"{file}: the summary has no time step (dt_s)")
    dt = _number(summary["dt_s"], "dt_s", file)
    keys = dotted_keys(scene.to_dict())
    stored_start = summary["scene"].get("start") if isinstance(summary["scene"].get("start"), dict) else {}
    start_steps = {key: _number(stored_start.get(key.split(".")[1], keys[key]), key, file)
                   for key in STEP_KEYS}
    bodies = summary.get("bodies") or []
    if not isinstance(bodies, list) or not all(isinstance(b, dict) and "name" in b for b in bodies):
        raise ConvergeError(f"{file}: its bodies are not a list of named coefficient tables")
    for table in [summary, *bodies]:
        for key, _, spread in QUANTITIES:
            for k in (key, spread):
                value = table.get(k) if k else None
                if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
                    raise ConvergeError(f"{file}: {k} is {value!r}, not a number")
    return {"path": str(path), "summary": summary, "scene": keys, "dt": dt,
            "start_steps": start_steps, "start_parts": scene.acting_start_parts,
            "step_in_cfl": dt / scene.dt_cfl,
            "today_dt": scene.time_step,
            "dp": float(scene.dp), "d_over_dp": scene.l_ref / scene.dp,
            "wall_s": summary.get("wall_time_all_legs_s") or summary.get("wall_time_s"),
            "particles": summary.get("particles"), "body_scene": scene, "device": _device_name(summary)}


def _device_name(summary: dict) -> str | None:
    device = summary.get("device")
    if not isinstance(device, dict) or not device.get("name"):
        return None
    return f"{device['name']} ({device.get('arch', '?')})"


def _same_file(a, b) -> bool:
    """Two polygon files of one body: the same contents (the paths may be two checkouts')."""
    try:
        return hashlib.sha256(Path(a).read_bytes()).digest() == hashlib.sha256(Path(b).read_bytes()).digest()
    except OSError:
        return a == b


def _check_time_step_rule(runs: list[dict]) -> None:
    """One rule of the time step: the same step in units of the CFL limit, or (a limit such as the
    viscous one binding on some rungs) today's rule of the same keys, which gave every run its step.
    (A stored key may have meant another step when it ran: sph.courant = 1 was 0.25 h/c0 of the
    accurate scheme before 2026-12-18; the stored dt_s says which.)"""
    steps = [r["step_in_cfl"] for r in runs]
    if max(steps) - min(steps) <= 1e-6 * max(steps):
        return
    todays = all(abs(r["dt"] - r["today_dt"]) <= 1e-6 * r["dt"] for r in runs)
    same_keys = all(r["scene"][k] == runs[0]["scene"][k] for r in runs for k in STEP_RULE_KEYS)
    if not (todays and same_keys):
        listed = ", ".join(f"{s:.4g}" for s in steps)
        raise ConvergeError(f"the runs step at {listed} times the CFL limit: not one time-step rule")


def check_one_scene(runs: list[dict]) -> None:
    """Refuse runs that differ in more than the spacing: the start-up is compared in seconds (in
    steps or in time, to within a rounded step), the time step by its rule, polygon files by their
    contents; the scene's name and the progress interval do not count."""
    first = runs[0]
    _check_time_step_rule(runs)
    for run in runs[1:]:
        for key in STEP_KEYS:
            if key.split(".")[1].removesuffix("_steps") not in first.get("start_parts", ("damping", "ramp")):
                continue   # a ramp without an inflow: its length changes nothing
            sa, sb = first["start_steps"][key] * first["dt"], run["start_steps"][key] * run["dt"]
            if abs(sa - sb) > 0.5 * (first["dt"] + run["dt"]) * (1.0 + 1e-9):   # a rounded step each
                raise ConvergeError(f"{run['path']}: {key} is {sb:.4g} s, {first['path']} has "
                                    f"{sa:.4g} s: not one scene (scale the steps with dp, or give "
                                    "the start in seconds)")
        for key in sorted(set(first["scene"]) | set(run["scene"])):
            a, b = first["scene"].get(key), run["scene"].get(key)
            if key in IGNORED_KEYS or a == b:
                continue
            if key.endswith(".file") and a and b and _same_file(a, b):
                continue
            raise ConvergeError(f"{run['path']}: {key} is {b!r}, {first['path']} has {a!r}: "
                                "the runs must differ only in dp")
    dps = [r["dp"] for r in runs]
    if len(set(dps)) != len(dps):
        spacings = ", ".join(f"{d:g}" for d in dps)
        raise ConvergeError(f"two runs have the same spacing dp (spacings {spacings})")


def _bodies(runs: list[dict]) -> list[tuple[str, list[dict]]]:
    """(name, each run's coefficients of that body): the summary itself for one body, else each of its
    ``bodies`` entries."""
    several = [r["summary"].get("bodies") or [] for r in runs]
    if len({max(len(b), 1) for b in several}) != 1:   # older summaries of one body have no list
        raise ConvergeError("the runs have different numbers of bodies")
    if len(several[0]) > 1:
        return [(body["name"], [b[k] for b in several]) for k, body in enumerate(several[0])]
    return [("", [r["summary"] for r in runs])]


def _mean_lift_by_symmetry(scene) -> bool:
    """Whether the mean lift is zero by symmetry: one fixed body, symmetric about its centreline,
    on the channel's centreline (walls of one kind on both sides; a symmetric inflow profile)."""
    from .wake_sampler import symmetric_about_centreline
    on_axis = abs(scene.body.center_y - 0.5 * scene.domain.width) <= 1e-9 * scene.domain.width
    return (len(scene.bodies) == 1 and not scene.moving_bodies and on_axis
            and symmetric_about_centreline(scene.bodies[0]))


def study(paths: list[Path]) -> dict:
    """The convergence study of the runs in ``paths``, coarse to fine."""
    if len(paths) < 3:
        raise ConvergeError(f"needs three or more runs, got {len(paths)}")
    runs = [load_run(p) for p in paths]
    check_one_scene(runs)
    runs.sort(key=lambda r: -r["dp"])
    bodies = _bodies(runs)
    # several bodies: the summary's reference mixes them (the tandem's St is the downstream body's)
    compared = (runs[-1]["summary"].get("compared_with") or {}) if len(bodies) == 1 else {}
    symmetric = _mean_lift_by_symmetry(runs[-1]["body_scene"])
    rows, warnings = [], []
    for body, coefficients in bodies:
        for key, label, spread_key in QUANTITIES:
            values = [c.get(key) for c in coefficients]
            if (key == LIFT_BY_SYMMETRY and symmetric) or (
                    key == SHEDDING_ONLY and any(c.get("st") is None for c in coefficients)):
                continue
            if any(v is None for v in values):
                if any(v is not None for v in values):
                    have = ", ".join(f"{r['d_over_dp']:.3g}" for r, v in zip(runs, values) if v is not None)
                    warnings.append(f"{f'{body}: ' if body else ''}{label}: only the runs at D/dp {have} "
                                    "have it (no study)")
                continue
            levels = [{"dp": r["dp"], key: c[key], **({spread_key: c.get(spread_key)} if spread_key else {})}
                      for r, c in zip(runs, coefficients)]
            row = _row(body, key, label, values, ladder_richardson(levels, key, spread_key), levels, compared)
            row["uncertainties"] = [c.get(spread_key) for c in coefficients] if spread_key else None
            rows.append(row)
    used = richardson_levels(runs)
    ratios = richardson_ratios(runs)
    low = [r for r in ratios if r < MIN_REFINEMENT_RATIO]
    if low:
        warnings.append(f"refinement ratio {', '.join(f'{r:.3g}' for r in low)} below the "
                        f"{MIN_REFINEMENT_RATIO} of Celik et al. (2008): the order is sensitive to the "
                        "runs' scatter")
    return {"scene": runs[-1]["summary"]["scene"].get("name"),
            "runs": [{"path": r["path"], "dp": r["dp"], "d_over_dp": r["d_over_dp"],
                      "particles": r["particles"], "wall_s": r["wall_s"], "device": r["device"]}
                     for r in runs],
            "richardson_d_over_dp": [r["d_over_dp"] for r in used],
            "ratios": list(ratios), "warnings": warnings,
            "reference": ({"name": compared.get("name"), "source": compared.get("source")}
                          if compared else None),
            "quantities": rows}


def gci_fine(values: list[float], order: float | None, ratio: float) -> float | None:
    """Roache's fine-grid convergence index, relative to the finest value: 1.25 |f2 - f3| / |f3| /
    (r^p - 1); None without an order in the asymptotic range or where f3 is about 0 (below a
    thousandth of the ladder's largest value: no relative measure)."""
    if order is None or abs(values[-1]) <= 1e-3 * max(abs(v) for v in values):
        return None
    return GCI_SAFETY_FACTOR * abs(values[-2] - values[-1]) / abs(values[-1]) / (ratio**order - 1.0)


def _row(body: str, key: str, label: str, values: list, rich: dict, levels: list, compared: dict) -> dict:
    extrapolated = rich.get("extrapolated")
    order = rich["order"] if extrapolated is not None else None
    ratios = richardson_ratios(levels)
    row = {"body": body, "key": key, "label": label, "values": values, "order": rich.get("order"),
           "extrapolated": extrapolated, "note": rich.get("note"),
           "gci_fine": gci_fine(values, order, ratios[1]), "reference": None,
           "finest_error": None, "extrapolated_error": None}
    ref_key = next((k for k, own in (compared.get("compared_as") or {}).items() if own == key), None)
    if ref_key is None and key in (compared.get("values") or {}):
        ref_key = key
    if ref_key is not None:
        from .references import range_error
        low, high = compared["values"][ref_key]
        if low != 0:
            row.update(reference=[low, high], finest_error=range_error(values[-1], low, high),
                       extrapolated_error=range_error(extrapolated, low, high))
    return row


def _value(x) -> str:
    return "–" if x is None else f"{x:.4g}"


def _percent(x) -> str:
    return "–" if x is None else f"{100 * x:+.2f} %"


def format_study(s: dict) -> str:
    """The study as Markdown: a line per run, a table of the coefficients, the notes."""
    ds = [f"{r['d_over_dp']:.3g}" for r in s["runs"]]
    lines = [f"Convergence of {len(s['runs'])} runs of {s['scene']}; Richardson over D/dp "
             f"{', '.join(f'{d:.3g}' for d in s['richardson_d_over_dp'])} (ratios "
             f"{s['ratios'][0]:.3f}, {s['ratios'][1]:.3f}; Celik et al. 2008), GCI with a factor of "
             f"safety {GCI_SAFETY_FACTOR} (Roache 1998)", ""]
    for r in s["runs"]:
        wall = "–" if r["wall_s"] is None else f"{r['wall_s']:.0f} s"
        where = f" on {r['device']}" if r.get("device") else ""
        lines.append(f"- D/dp {r['d_over_dp']:.3g}: dp = {r['dp']:.6g} m, {r['particles']} particles, "
                     f"{wall} wall{where}; {r['path']}")
    if s["reference"]:
        lines.append(f"- reference: {s['reference']['name']} ({s['reference']['source']})")
    lines += ["", *table_head(["quantity", *[f"D/dp {d}" for d in ds], "order", "extrapolated", "GCI fine",
                               "reference", "finest vs ref.", "extrapolated vs ref."])]
    notes = []
    for q in s["quantities"]:
        name = f"{q['body']}: {q['label']}" if q["body"] else q["label"]
        order = "–" if q["order"] is None else f"{q['order']:.2f}"
        ref = "–" if q["reference"] is None else "–".join(dict.fromkeys(f"{v:.4g}" for v in q["reference"]))
        lines.append(table_row([name, *[_value(v) for v in q["values"]], order, _value(q["extrapolated"]),
                                _percent(q["gci_fine"]).lstrip("+"), ref, _percent(q["finest_error"]),
                                _percent(q["extrapolated_error"])]))
        if q["note"]:
            notes.append(f"- {name}: {q['note']}.")
    notes += [f"- {w}." for w in s["warnings"]]
    return "\n".join(lines + ([""] + notes if notes else []))


PLOTTED = ("cd", "st", "cl_mean", "wake_length")


def plot_study(path: Path, s: dict) -> None:
    """Each plotted coefficient (C_D, St, mean C_L, L/D) against dp/D, the extrapolated value at 0 and
    the reference's range shaded; PNG written atomically (matplotlib's Agg canvas, no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .outputs import replace_atomic
    rows = [q for q in s["quantities"] if q["key"] in PLOTTED]
    if not rows:
        raise ConvergeError("--png: none of C_D, St, mean C_L, L/D is in every run")
    fig = Figure(figsize=(4.2 * len(rows), 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(rows), squeeze=False)[0]
    h = [1.0 / r["d_over_dp"] for r in s["runs"]]
    for ax, q in zip(axes, rows):
        spread = q.get("uncertainties")
        if spread and None not in spread:   # the window mean's, or half a frequency bin
            ax.errorbar(h, q["values"], yerr=spread, fmt="o-", capsize=3, label="runs (± own uncertainty)")
        else:
            ax.plot(h, q["values"], "o-", label="runs")
        for x, v, r in zip(h, q["values"], s["runs"]):
            ax.annotate(f"D/dp {r['d_over_dp']:.3g}", (x, v), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
        if q["extrapolated"] is not None:
            ax.plot([0.0], [q["extrapolated"]], "s", label=f"Richardson, order {q['order']:.2f}")
        if q["reference"] is not None:
            low, high = q["reference"]
            if high > low:
                ax.axhspan(low, high, color="0.5", alpha=0.3, label="reference")
            else:
                ax.axhline(low, color="0.3", ls="--", label="reference")
        ax.set_xlim(left=-0.03 * max(h))   # the extrapolated value at 0 stays in view
        ax.set_xlabel("dp / D")
        ax.set_title(f"{q['body']}: {q['label']}" if q["body"] else q["label"])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    devices = sorted({r["device"] for r in s["runs"] if r.get("device")})
    machine = f", run on {' and '.join(devices)}" if devices else ""
    title = f"{s['scene']}: {len(s['runs'])} runs{machine} (taichi-sph converge)"
    # wrapped to the figure's width (about 11 characters per inch at this size), so a one-panel
    # figure keeps the whole title
    fig.suptitle("\n".join(textwrap.wrap(title, width=max(40, int(11 * 4.2 * len(rows))))), fontsize=9)
    replace_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110), suffix=".png")


def sweep_ladders(folder: Path) -> list[tuple[dict, list[Path]]]:
    """The ladders of a ``taichi-sph sweep`` folder whose grids include dp: for each combination of
    the other grids' values, (those values, the case folders along dp)."""
    import itertools

    from .sweep import case_name
    try:
        grids = json.loads((folder / "sweep.json").read_text())["grids"]
        grids = [(str(key), [str(v) for v in values]) for key, values in grids]
    except (OSError, ValueError, KeyError, TypeError):
        raise ConvergeError(f"{folder}: not a sweep folder (no readable sweep.json)") from None
    keys = [k for k, _ in grids]
    if "dp" not in keys:
        raise ConvergeError(f"{folder}: the sweep's grids ({', '.join(keys)}) do not include dp")
    others = [(k, v) for k, v in grids if k != "dp"]
    ladders = []
    for combo in itertools.product(*(values for _, values in others)):
        fixed = dict(zip((k for k, _ in others), combo))
        runs = [folder / "cases" / case_name({k: (dp if k == "dp" else fixed[k]) for k in keys})
                for dp in dict(grids)["dp"]]
        ladders.append((fixed, runs))
    return ladders


def _write(path: Path | None, write, data: dict) -> str | None:
    """``write(path, data)`` where a path was asked for; the one-line error, or None."""
    if path is None:
        return None
    try:
        write(path, data)
    except ConvergeError as exc:
        return str(exc)
    except OSError as exc:
        return f"{path}: cannot write ({exc.strerror})"
    return None


def _main_sweep(folder: Path, args) -> int:
    """One study per ladder of a sweep folder; a ladder that makes no study says why in place (exit
    status 3), the others are printed and written (FILE_<values>.png for each)."""
    try:
        ladders = sweep_ladders(folder)
    except ConvergeError as exc:
        print(f"taichi-sph converge: error: {exc}", file=sys.stderr)
        return 2
    from .sweep import case_name
    studies, failed = [], 0
    for fixed, runs in ladders:
        title = ", ".join(f"{k} = {v}" for k, v in fixed.items()) or "all cases"
        try:
            result = study(runs)
        except ConvergeError as exc:
            print(f"## {title}\n\nno study: {exc}\n")
            studies.append({"params": fixed, "error": str(exc)})
            failed += 1
            continue
        print(f"## {title}\n\n{format_study(result)}\n")
        studies.append({"params": fixed, "study": result})
        if args.png is not None:
            suffix = f"_{case_name(fixed)}" if fixed else ""
            png = args.png.with_name(f"{args.png.stem}{suffix}{args.png.suffix}")
            error = _write(png, plot_study, result)
            if error:
                print(f"taichi-sph converge: error: {error}", file=sys.stderr)
                return 2
    error = _write(args.json, write_json, {"sweep": str(folder), "studies": studies})
    if error:
        print(f"taichi-sph converge: error: {error}", file=sys.stderr)
        return 2
    return 3 if failed else 0


def main_converge(args) -> int:
    if len(args.runs) == 1 and (args.runs[0] / "sweep.json").exists():
        return _main_sweep(args.runs[0], args)
    try:
        result = study(args.runs)
    except ConvergeError as exc:
        print(f"taichi-sph converge: error: {exc}", file=sys.stderr)
        return 2
    print(format_study(result))
    error = _write(args.json, write_json, result) or _write(args.png, plot_study, result)
    if error:
        print(f"taichi-sph converge: error: {error}", file=sys.stderr)
        return 2
    return 0
