"""``taichi-sph sweep [SCENE] --grid KEY=V1,V2,... [--grid ...] --out DIR [--set KEY=VALUE ...]``:
the cartesian product of the grids, each case a ``taichi-sph run`` of SCENE with the case's
overrides into DIR/cases/NAME/, on Dask distributed (:mod:`.dask_runner`: a LocalCluster of
``--jobs`` workers, or the cluster at ``--scheduler``). Finished cases are reused, so an
interrupted sweep continues where it stopped.

Writes DIR/sweep.json (the scene, its contents' SHA-256, the grids and the --set overrides; a
later sweep into DIR must have the same), DIR/sweep.csv (one row per case: the swept values,
status, C_D and its pressure/viscous split, mean C_L, St, wall time) and DIR/sweep.png (C_D and
St against the first swept key, one line per combination of the others).
"""
from __future__ import annotations

import csv
import difflib
import hashlib
import io
import itertools
import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from taichi_sph.devices import ARCHES
from taichi_sph.scene import SceneError, known_keys, load_command_scene, parse_overrides

FORMAT = "taichi_sph-sweep"
FINISHED = ("ok", "diverged")   # a divergence is that case's outcome: reused, not rerun
COLUMNS = ("status", "cd", "cd_pressure", "cd_viscous", "cl_mean", "st", "wall_time_s", "reason")


def add_sweep_parser(sub) -> None:
    p = sub.add_parser("sweep", help="run the cartesian product of parameter grids on Dask and tabulate drag")
    p.add_argument("scene", nargs="?", help="scene TOML (default: the one `taichi-sph run` uses)")
    p.add_argument("--grid", dest="grids", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a scene key and its values; several --grid give their product (the first is the "
                        "plot's x axis), e.g. --grid re=20,40,100 --grid dp=0.04,0.02")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="a scene key that every case shares")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="folder for sweep.json, sweep.csv, sweep.png and cases/")
    p.add_argument("--jobs", type=int, default=None,
                   help="cases run side by side: the local Dask cluster's workers (default: min(2, cores))")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on the Dask cluster at ADDRESS (tcp://HOST:8786, or a dask-jobqueue cluster's) "
                        "instead of a local one; DIR must be on a file system the workers share")
    p.add_argument("--arch", default="cpu", choices=ARCHES)
    p.add_argument("--checkpoint-every", default=None, metavar="SECONDS|STEPS",
                   help="each case checkpoints so often (a case whose node died resumes from it)")


@dataclass(frozen=True)
class SweepCase:
    name: str
    params: dict      # swept key -> value, as given
    overrides: dict   # --set and params, as strings
    scene: object     # the resolved Scene


def parse_grids(items: list[str]) -> list[tuple[str, list[str]]]:
    """``["re=20,40", "dp=0.04"]`` -> [("re", ["20", "40"]), ("dp", ["0.04"])]; SceneError on a
    malformed, empty, repeated or unknown one."""
    if not items:
        raise SceneError("--grid: give at least one KEY=V1,V2,... (taichi-sph keys lists the keys)")
    keys = set(known_keys())
    grids: list[tuple[str, list[str]]] = []
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep:
            raise SceneError(f"--grid {item!r}: expected KEY=V1,V2,...")
        if not key:
            raise SceneError(f"--grid {item!r}: no key before '='")
        if key not in keys:
            close = difflib.get_close_matches(key, sorted(keys), n=1)
            hint = f" (did you mean {close[0]}?)" if close else " (taichi-sph keys lists them)"
            raise SceneError(f"--grid {item!r}: {key!r} is not a scene key{hint}")
        values = [v.strip() for v in text.split(",")]
        if not text.strip() or any(not v for v in values):
            raise SceneError(f"--grid {item!r}: an empty value (expected KEY=V1,V2,...)")
        if len(set(values)) != len(values):
            raise SceneError(f"--grid {item!r}: a value given twice")
        if key in dict(grids):
            raise SceneError(f"--grid {key}: given twice; list its values in one --grid")
        grids.append((key, values))
    return grids


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._+-]", "-", text)


def case_name(params: dict) -> str:
    """A folder name from the parameters, e.g. ``re=20_dp=0.04`` (characters other than letters,
    digits and ``._+-`` become ``-``; a long one is shortened and made unique by a hash)."""
    name = "_".join(f"{_safe(k)}={_safe(v)}" for k, v in params.items())
    if len(name) > 100:
        name = name[:90] + "-" + hashlib.sha1(json.dumps(params).encode()).hexdigest()[:8]
    return name


def build_sweep(scene_path: str | None, grids, overrides: dict) -> list[SweepCase]:
    """Every case of the product, each scene resolved and its layout built (SceneError, naming
    the case, if one is refused), before anything runs."""
    from taichi_sph.geometry import build_layout
    both = sorted(set(overrides) & {k for k, _ in grids})
    if both:
        raise SceneError(f"{', '.join(both)}: given to both --grid and --set")
    cases, names = [], set()
    for combo in itertools.product(*(values for _, values in grids)):
        params = dict(zip((k for k, _ in grids), combo))
        name = case_name(params)
        if name in names:
            raise SceneError(f"--grid: two cases would share the folder {name!r}")
        names.add(name)
        merged = {**overrides, **params}
        try:
            scene = load_command_scene(scene_path, merged)
            build_layout(scene)
        except SceneError as exc:
            raise SceneError(f"case {name}: {exc}") from None
        cases.append(SweepCase(name, params, merged, scene))
    return cases


def start_note(cases: list[SweepCase]) -> str | None:
    """A note where the cases step at different time steps (a grid over dp, c0, courant, ...) while
    their start-up is given in steps: its damping and ramp (the ramp only where an inflow ramps)
    then last a different time in each case, so the cases are not one problem at different
    resolutions (``taichi-sph converge`` refuses such a ladder). None where every start-up is in
    seconds or the step is shared."""
    steps = sorted({c.scene.time_step for c in cases})
    if len(steps) < 2:
        return None

    def in_steps(case, part: str) -> bool:
        if part not in case.scene.acting_start_parts:
            return False
        start = case.scene.start
        return getattr(start, f"{part}_time") <= 0 < getattr(start, f"{part}_steps")

    parts = [part for part in ("damping", "ramp") if any(in_steps(c, part) for c in cases)]
    if not parts:
        return None

    def span(values) -> str:
        low, high = f"{min(values):.3g}", f"{max(values):.3g}"
        return f"{low} s" if low == high else f"{low} to {high} s"

    def length(part: str) -> str:
        return span([getattr(c.scene.start, f"{part}_steps") * c.scene.time_step for c in cases])

    lengths = "; ".join(f"the {part} {length(part)}" for part in parts)
    keys = " ".join(f"--set start.{part}_time=SECONDS" for part in parts)
    return (f"note: the cases step at {span(steps)} and their start-up is given in steps, so it lasts "
            f"{lengths}; give {keys} so that every case starts up for the same time, or scale the "
            "steps with the time step (taichi-sph converge refuses a ladder whose start-ups differ)")


def _body_files(cases) -> dict[str, str]:
    """SHA-256 of every polygon file a case's bodies read (a changed outline is another sweep)."""
    files = sorted({b.file for c in cases for b in c.scene.bodies if b.shape == "polygon" and b.file})
    return {f: hashlib.sha256(Path(f).read_bytes()).hexdigest() for f in files}


def sweep_settings(scene_path: str | None, grids, overrides: dict, cases=()) -> dict:
    """What makes a sweep itself: the scene file's digest, the grids, the --set overrides and the
    digests of the polygon files its bodies read (``cases``: :func:`build_sweep`'s)."""
    digest = None
    if scene_path is not None:
        try:
            digest = hashlib.sha256(Path(scene_path).read_bytes()).hexdigest()
        except OSError as exc:
            raise SceneError(f"cannot read scene {scene_path!r}: {exc.strerror}") from None
    return {"format": FORMAT, "version": 1,
            "scene": str(Path(scene_path).resolve()) if scene_path else None, "scene_sha256": digest,
            "grids": [[k, list(v)] for k, v in grids], "set": dict(sorted(overrides.items())),
            "body_files_sha256": _body_files(cases)}


def claim_folder(out: Path, settings: dict) -> None:
    """Write OUT/sweep.json, or check that the one there is this sweep's (SceneError if not)."""
    from .outputs import write_json
    path = out / "sweep.json"
    if path.exists():
        try:
            stored = json.loads(path.read_text())
        except (OSError, ValueError):
            raise SceneError(f"--out: {path} is unreadable; remove it, or give another --out") from None
        # a sweep.json written before the polygon digests were kept had none (and no polygons read)
        differ = [what for what, key in (("scene file", "scene_sha256"), ("grids", "grids"), ("--set", "set"),
                                         ("polygon files", "body_files_sha256"))
                  if stored.get(key, {} if key == "body_files_sha256" else None) != settings[key]]
        if differ:
            raise SceneError(f"--out: {out} holds another sweep (its {', '.join(differ)} differ; see "
                             f"{path}); give another --out, or remove the folder")
        return
    cases = out / "cases"
    if cases.is_dir() and any(cases.iterdir()):
        raise SceneError(f"--out: {out} holds case folders but no sweep.json (not a sweep's folder); "
                         f"give another --out")
    write_json(path, settings)


def _number(value):
    return f"{value:.6g}" if isinstance(value, float) else ("" if value is None else str(value))


def sweep_table(cases: list[SweepCase], results: dict, grids) -> str:
    keys = [k for k, _ in grids]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["case", *keys, *COLUMNS])
    from .validation_io import run_wall_time
    for case in cases:
        s = results.get(case.name, {"status": "missing"})
        # a resumed case: its whole run's wall time where the checkpoints recorded it
        s = {**s, "wall_time_s": run_wall_time(s)[0]}
        writer.writerow([case.name, *(case.params[k] for k in keys), *(_number(s.get(c)) for c in COLUMNS)])
    return buffer.getvalue()


def _as_float(values: list[str]) -> list[float] | None:
    try:
        return [float(v) for v in values]
    except ValueError:
        return None


def plot_sweep(path: Path, cases: list[SweepCase], results: dict, grids, title: str) -> None:
    """C_D and St against the first swept key, one line per combination of the others (only
    the cases with status ok), as PNG, atomically; matplotlib's Agg canvas, no pyplot state."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .outputs import replace_atomic
    (xkey, xvalues), others = grids[0], grids[1:]
    numeric = _as_float(xvalues)
    xs = numeric if numeric is not None else list(range(len(xvalues)))
    fig = Figure(figsize=(10, 4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2, sharex=True)
    by_params = {tuple(sorted(c.params.items())): c for c in cases}
    for combo in itertools.product(*(values for _, values in others)):
        rest = dict(zip((k for k, _ in others), combo))
        label = ", ".join(f"{k} = {v}" for k, v in rest.items()) or None
        for ax, column in zip(axes, ("cd", "st")):
            ys = []
            for xv in xvalues:
                s = results.get(by_params[tuple(sorted({**rest, xkey: xv}.items()))].name, {})
                value = s.get(column) if s.get("status") == "ok" else None
                ys.append(math.nan if value is None else value)
            order = sorted(range(len(xs)), key=lambda k: xs[k])   # a line along x, whatever the grid's order
            ax.plot([xs[k] for k in order], [ys[k] for k in order], marker="o", label=label)
    for ax, ylabel in zip(axes, ("C_D (mean)", "St")):
        ax.set_xlabel(xkey)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if numeric is None:
            ax.set_xticks(xs, xvalues)
    if others:
        axes[0].legend(fontsize=8)
    if not any(results.get(c.name, {}).get("st") is not None for c in cases):
        axes[1].text(0.5, 0.5, "no shedding peak (St n/a)", transform=axes[1].transAxes, ha="center")
    fig.suptitle(title)
    replace_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110), suffix=".png")


def specs_of(cases: list[SweepCase], scene_path: str | None, out: Path, arch: str, checkpoint_every):
    from .dask_runner import RunSpec, estimate_cost
    scene_arg = str(Path(scene_path).resolve()) if scene_path else None
    return [RunSpec(name=c.name, folder=str((out / "cases" / c.name).resolve()), scene=scene_arg,
                    overrides=tuple(c.overrides.items()), expected=c.scene.to_dict(), dt=c.scene.time_step,
                    arch=arch, finished=FINISHED, cost=estimate_cost(c.scene),
                    checkpoint_every=checkpoint_every)
            for c in cases]


def main_sweep(args) -> int:
    from .cli import _check_writable
    from .dask_runner import run_for_command, run_specs
    from .headless import parse_checkpoint_every
    from .outputs import OutputError, write_atomic
    from .validate_cli import default_jobs, jobs_problem
    try:
        problem = jobs_problem(args.jobs, args.scheduler)
        if problem:
            raise SceneError(problem)
        parse_checkpoint_every(args.checkpoint_every)
        grids = parse_grids(args.grids)
        overrides = parse_overrides(args.overrides)
        cases = build_sweep(args.scene, grids, overrides)
        _check_writable(args.out)
        claim_folder(args.out, sweep_settings(args.scene, grids, overrides, cases))
    except (SceneError, ValueError, OutputError) as exc:
        print(f"taichi-sph: error: {exc}", file=sys.stderr)
        return 2
    note = start_note(cases)
    if note:
        print(f"taichi-sph sweep: {note}", file=sys.stderr)
    jobs = args.jobs or default_jobs()
    specs = specs_of(cases, args.scene, args.out, args.arch, args.checkpoint_every)
    shape = " x ".join(str(len(v)) for _, v in grids)
    results = run_for_command("sweep", args.scheduler, jobs,
                              lambda client: run_specs(specs, jobs=jobs, label="sweep", client=client),
                              f"{len(cases)} cases ({shape}), {{where}}, into {args.out}")
    if isinstance(results, int):
        return results
    try:
        write_atomic(args.out / "sweep.csv", sweep_table(cases, results, grids))
        first = cases[0].scene
        title = f"sweep of {first.name}" + ("" if "scheme" in dict(grids) else f" ({first.scheme} scheme)")
        plot_sweep(args.out / "sweep.png", cases, results, grids, title)
    except OutputError as exc:
        print(f"taichi-sph: error: {exc}", file=sys.stderr)
        return 3
    print(f"wrote {args.out / 'sweep.csv'} and {args.out / 'sweep.png'}")
    bad = [f"{c.name} ({results.get(c.name, {}).get('status', 'missing')})" for c in cases
           if results.get(c.name, {}).get("status") != "ok"]
    if bad:
        print(f"not ok: {', '.join(bad)}")
    return 0 if not bad else 3
