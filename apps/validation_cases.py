"""The validation's case list, and its runner on Dask distributed (:mod:`.dask_runner`).

Each case is one ``taichi-sph run`` of a scene with overrides, in its own process (its own Taichi
runtime), writing ``OUT/cases/NAME/{summary.json,forces.csv,final_state.npz,log.txt}``. A case
whose summary already exists with the same resolved scene and status "ok" (or its declared
outcome) is reused, so an interrupted validation continues where it stopped; any change of the
scene reruns the case.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from taichi_sph.scene import load_scene

from .dask_runner import RunSpec, canonical, estimate_cost, finished_summary, run_specs

SCENES = Path(__import__("taichi_sph_scenes").__file__).resolve().parent   # assets/scenes, installed
PAPER_RES = (20, 30, 40, 60, 80, 100)
LADDER_RES = (20, 40, 100)
SHEDDING_RE = 60   # from this Re on, runs are longer so that St has enough periods


@dataclass(frozen=True)
class Case:
    """One validation run. ``meta["expect"]``: its declared outcome when that is not "ok" (a known
    divergence is a finding, declared with ``meta["expect_why"]``); a ``meta["skip"]`` case is
    declared "not run" unless a finished run of it is in its folder."""
    name: str
    group: str                     # paper_table, ladder, unbounded, poiseuille, taylor_green
    scene: str | None              # scene file (None: the paper's case)
    overrides: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def outcome(self, results: dict) -> str:
        """What happened to this case: the status of its run, "not run" or "missing"."""
        status = results.get(self.name, {}).get("status")
        return status or ("not run" if self.meta.get("skip") else "missing")

    def as_declared(self, results: dict) -> bool:
        outcome = self.outcome(results)
        if self.meta.get("skip"):
            return outcome in ("not run", "ok")
        return outcome == self.meta.get("expect", "ok")

    def resolved(self):
        return load_scene(self.scene, {k: str(v) for k, v in self.overrides.items()})

    def cost(self) -> float:
        """Particle-steps estimate, to start the longest cases first (the accurate scheme walks
        the neighbours twice per step: counted double)."""
        return estimate_cost(self.resolved())


def with_start(scene: str | None, overrides: dict, damping_s: float, ramp_s: float) -> dict:
    """Overrides with the damping and ramp given in seconds (the same physical start at every
    resolution of a ladder; the paper's own schedule is in steps: 2500 + 15000 at dp = 0.02)."""
    dt = load_scene(scene, {k: str(v) for k, v in overrides.items()}).time_step
    return {**overrides, "start.damping_steps": int(round(damping_s / dt)),
            "start.ramp_steps": int(round(ramp_s / dt))}


DAMPING_S = 1.5
RAMP_S = 6.0
QUICK_RAMP_S = 8.0   # measured: at dp >= 0.05 a 4 s ramp let fluid through the wall at the inlet corner
WIDE_RAMP_S = 14.0   # the wide domain is 8 m long: the same inlet pressure as 8.75 s in the 5 m channel


def _cylinder_timing(re: int, quick: bool) -> dict:
    """End time and averaging window of a cylinder case with the physical start (1.5 s damping,
    then a 6 s ramp, 8 s in the quick set); steady cases average 10 s, shedding cases 12 s
    (quick: 4 s and 6 s)."""
    if quick:
        return {"t_end": 14.0 if re < SHEDDING_RE else 18.0,
                "output.average_window": 4.0 if re < SHEDDING_RE else 6.0}
    return {"t_end": 22.0 if re < SHEDDING_RE else 30.0,
            "output.average_window": 10.0 if re < SHEDDING_RE else 12.0}


def _analytic_sets(quick: bool) -> tuple:
    """(group, scene file, spacings) of the analytic scenes."""
    return (("poiseuille", "poiseuille.toml", (0.05, 0.025) if quick else (0.05, 0.025, 0.0125)),
            ("taylor_green", "taylor_green.toml", (0.05, 0.025) if quick else (0.04, 0.02, 0.01)))


def build_cases(quick: bool = False) -> list[Case]:
    cases: list[Case] = []
    # 1. the paper's table: its channel, resolution and start-up, Re 20..100
    for re in PAPER_RES:
        if quick:
            ov = with_start(None, {"re": re, "dp": 0.05}, DAMPING_S, QUICK_RAMP_S)
            ov.update(_cylinder_timing(re, quick))
        else:
            ov = {"re": re}
            if re >= SHEDDING_RE:
                ov.update({"t_end": 50.0, "output.average_window": 20.0})
        cases.append(Case(f"paper_re{re}", "paper_table", None, ov, {"re": re}))
    # 2. resolution ladder in the paper's channel with free-slip walls (the reference's confinement)
    ladder_dp = (0.0625, 0.05, 0.04) if quick else (0.04, 0.02, 0.01)
    for re in LADDER_RES:
        for dp in ladder_dp:
            ov = with_start(None, {"re": re, "dp": dp, "domain.side_walls": "free_slip"}, DAMPING_S,
                             QUICK_RAMP_S if quick else RAMP_S)
            ov.update(_cylinder_timing(re, quick))
            # Re 20 at D/dp = 25: the boundary-viscous cap halves dt (about 50 min on 2 idle cores)
            meta = {"re": re, "dp": dp, "d_over_dp": 0.25 / dp}
            cases.append(Case(f"ladder_re{re}_D{0.25 / dp:g}", "ladder", None, ov, meta))
    # 3. the wide domain, for the unbounded references
    wide = str(SCENES / "unbounded_cylinder.toml")
    for re in ((20, 100) if quick else LADDER_RES):
        dp = 0.0625 if quick else 0.04
        # the 8 m column needs a slower ramp than the 5 m channel (Scene.start_up_warnings)
        ov = with_start(wide, {"re": re, "dp": dp}, DAMPING_S, WIDE_RAMP_S)
        timing = _cylinder_timing(re, quick)
        timing["t_end"] += WIDE_RAMP_S - (QUICK_RAMP_S if quick else RAMP_S)
        ov.update(timing)
        meta = {"re": re, "dp": dp, "d_over_dp": 0.25 / dp}
        if quick and re == 100:   # measured at 419fed6: density 1420 kg/m^3 near the inlet at t = 7.0 s
            meta.update(expect="diverged",
                        expect_why="the paper scheme at D/dp = 4 in the 8 m column diverges near the inlet "
                                   "during the start-up")
        cases.append(Case(f"unbounded_re{re}", "unbounded", wide, ov, meta))
    # 4. analytic scenes, the paper's viscosity (approaching pairs) and the all-pairs form
    for group, scene, dps in _analytic_sets(quick):
        for pairs in ("approaching", "all"):
            for dp in dps:
                ov = {"dp": dp, "sph.viscosity_pairs": pairs}
                cases.append(Case(f"{group}_{pairs}_n{round(1.0 / dp)}", group, str(SCENES / scene), ov,
                                  {"dp": dp, "pairs": pairs, "n": round(1.0 / dp)}))
    cases += accurate_cases(quick)
    return cases


# the accurate scheme (issue 6): ladder, wide domain, confinement, ablation, analytic, Schafer-Turek
ABLATION = (("viscosity", {"accurate.viscosity": "artificial"}),
            ("walls", {"accurate.walls": "monaghan_kajtar"}),
            ("delta", {"accurate.delta": 0.0}), ("shifting", {"accurate.shifting": 0.0}),
            ("outlet", {"accurate.outlet": "pressure"}),
            ("background_pressure", {"fluid.background_pressure": 0.0}))
ABLATION_RE = 100
CONFINEMENT_WIDTHS = (5.0, 20.0)   # 20 D and 80 D, beside the 40 D wide domain (10 m)
SCHAFER_TUREK = "schafer_turek_2d1.toml"
# particle-steps (two loops each) above which a full-set case is listed, not run, on 2 CPU cores
LONG_CASE = 6e9   # particle-steps (counted double for the accurate scheme's two loops): over an hour here


# The accurate ladder: D/dp 6.25, 12.5, 17.7 and 25, and 35 at Re 40 and 100. Richardson uses the finest
# three (ratios 1.416 and 1.412, or 1.412 and 1.4; 17.7 is the spacing nearest 12.5 sqrt 2 that divides
# the channel, 2.5 m / 177). The 6.25 rung stays as the coarse end of the error-against-run-time
# comparison.
ACCURATE_LADDER_DP = (0.04, 0.02, 2.5 / 177, 0.01)
# D/dp 35 (250 000 particles; 5.6 h at Re 100, 4.6 h at Re 40, here over legs): at Re 100 the 12.5-25 rungs
# were not yet in the asymptotic range (their differences change sign; docs/validation.md). A rung
# joins a ladder here once its run exists (an unrun finest rung leaves that Re without a Richardson
# value): Re 20's ladder converges at 12.5-25 (order 1.0) and has none yet.
ACCURATE_LADDER_FINER_DP = {40: (0.25 / 35,), 100: (0.25 / 35,)}
# The steady ladders (Re 20, 40) step at 0.25 h/c0 (sph.courant 0.5 of the scheme's 0.5 h/c0): the step
# at which their D/dp 25 rungs ran (2026-12-16/17, 2-2.3 h each here) and so every rung of one
# Richardson set. At 0.5 h/c0 the mean C_D moves by 0.08 % +- 0.33 % and St by 0.37 % +- 0.14 % at
# D/dp 12.5, Re 100 (assets/bench/cfl_long).
ACCURATE_LADDER_COURANT = 0.5
# The shedding ladder (Re 100) runs to 45 s and averages over 30-45 s, inside the saturated shedding:
# at D/dp 17.7 the drag still rose by 2.35 % across the older 18-30 s window, and the finer rungs'
# shedding grows out of a quieter wake and saturates later (docs/validation.md). It steps at the
# scheme's own 0.5 h/c0, which halves the cost of its D/dp 25 rung (7.8e9 particle-steps).
ACCURATE_SHEDDING_TIMING = {"t_end": 45.0, "output.average_window": 15.0}
UNBOUNDED_FINE_DP = 0.02   # the wide domain's second resolution, D/dp 12.5


def _accurate_timing(re: int, quick: bool) -> tuple[dict, dict]:
    """(step, timing) overrides of an accurate-scheme case in the free-slip channel: the ladder's and the
    ablation's (whose baseline is the ladder's D/dp 6.25 rung, so both must match)."""
    if quick:
        return {}, _cylinder_timing(re, quick)
    if re >= SHEDDING_RE:
        return {}, dict(ACCURATE_SHEDDING_TIMING)
    return {"sph.courant": ACCURATE_LADDER_COURANT}, _cylinder_timing(re, quick)


def accurate_cases(quick: bool = False) -> list[Case]:
    acc = {"scheme": "accurate"}
    cases: list[Case] = []
    ladder_dp = (0.0625, 0.05) if quick else ACCURATE_LADDER_DP
    for re in ((20, 100) if quick else LADDER_RES):
        step, timing = _accurate_timing(re, quick)
        for dp in ladder_dp + (() if quick else ACCURATE_LADDER_FINER_DP.get(re, ())):
            ov = with_start(None, {**acc, **step, "re": re, "dp": dp, "domain.side_walls": "free_slip"},
                             DAMPING_S, QUICK_RAMP_S if quick else RAMP_S)
            ov.update(timing)
            meta = {"re": re, "dp": dp, "d_over_dp": 0.25 / dp, "scheme": "accurate"}
            case = Case(f"accurate_ladder_re{re}_D{0.25 / dp:g}", "accurate_ladder", None, ov, meta)
            # the accurate D/dp 25 and 35 rungs (7-10e9 and 2-4e10) run on their own and are added with
            # --add-run; the paper scheme's ladder, one loop per step, keeps its D/dp 25 rungs
            if not quick and case.cost() > LONG_CASE:
                meta["skip"] = (f"not run: {case.cost():.2g} particle-steps, about "
                                f"{case.cost() / 1.5e6 / 3600:.1f} h on a 2-core CPU; run it with a GPU")
            cases.append(case)
    wide = str(SCENES / "unbounded_cylinder.toml")
    dp = 0.0625 if quick else 0.04
    for re in ((20,) if quick else LADDER_RES):
        ov = with_start(wide, {**acc, "re": re, "dp": dp}, DAMPING_S, WIDE_RAMP_S)
        timing = _cylinder_timing(re, quick)
        timing["t_end"] += WIDE_RAMP_S - (QUICK_RAMP_S if quick else RAMP_S)
        ov.update(timing)
        cases.append(Case(f"accurate_unbounded_re{re}", "accurate_unbounded", wide, ov,
                          {"re": re, "dp": dp, "d_over_dp": 0.25 / dp, "width_d": 40.0}))
        if not quick:   # the same at D/dp 12.5 (issue 13 item 4; 200 000 particles): run on its own
            fine = {**with_start(wide, {**acc, "re": re, "dp": UNBOUNDED_FINE_DP}, DAMPING_S, WIDE_RAMP_S),
                    **timing}
            meta = {"re": re, "dp": UNBOUNDED_FINE_DP, "d_over_dp": 0.25 / UNBOUNDED_FINE_DP, "width_d": 40.0}
            case = Case(f"accurate_unbounded_re{re}_D{0.25 / UNBOUNDED_FINE_DP:g}", "accurate_unbounded",
                        wide, fine, meta)
            cases.append(_run_on_its_own_if_long(case))
        if re == 20 and not quick:   # confinement: the same case with the side walls 20 D and 80 D apart
            for width in CONFINEMENT_WIDTHS:
                ovw = {**ov, "domain.width": width, "body.center_y": width / 2}
                meta = {"re": re, "dp": dp, "d_over_dp": 0.25 / dp, "width_d": width / 0.25}
                name = f"accurate_unbounded_re{re}_W{width / 0.25:g}"
                cases.append(Case(name, "accurate_confinement", wide, ovw, meta))
    if not quick:   # ablation: each ingredient off in turn, Re 100 in the free-slip channel at D/dp = 6.25
        step, timing = _accurate_timing(ABLATION_RE, quick)
        for name, change in ABLATION:
            ov = with_start(None, {**acc, **step, "re": ABLATION_RE, "dp": 0.04,
                                    "domain.side_walls": "free_slip", **change}, DAMPING_S, RAMP_S)
            ov.update(timing)
            cases.append(Case(f"ablation_no_{name}", "ablation", None, ov,
                              {"re": ABLATION_RE, "off": name, "dp": 0.04}))
    for group, scene, dps in _analytic_sets(quick):
        for dp in dps:
            cases.append(Case(f"{group}_accurate_n{round(1.0 / dp)}", f"{group}_accurate",
                              str(SCENES / scene), {**acc, "dp": dp},
                              {"dp": dp, "n": round(1.0 / dp), "scheme": "accurate"}))
    if not quick:   # bodies (issue 14): each validation scene as it is shipped
        cases += body_cases()
    st = str(SCENES / SCHAFER_TUREK)
    for scheme, dps in (("accurate", (0.01,) if quick else (0.01, 0.005)),
                        ("paper", () if quick else (0.01,))):
        for dp in dps:
            ov = {"scheme": scheme, "dp": dp}
            ov = with_start(st, ov, 0.5, 4.0)
            cases.append(Case(f"schafer_turek_{scheme}_D{0.1 / dp:g}", "schafer_turek", st, ov,
                              {"scheme": scheme, "dp": dp, "d_over_dp": 0.1 / dp}))
    return cases


def _run_on_its_own_if_long(case: Case) -> Case:
    """``case``, marked skip in the full set when it costs more than :data:`LONG_CASE` (over an hour
    here): such a case is run on its own and added with ``validation_report --add-run``."""
    if case.cost() > LONG_CASE:
        case.meta["skip"] = (f"not run: {case.cost():.2g} particle-steps; run it on its own and add it "
                             "with validation_report --add-run")
    return case


def body_cases() -> list[Case]:
    """The bodies' validation scenes (docs/bodies.md), at their shipped resolution: the rotating
    cylinder at three spin ratios, the heaving cylinder near lock-in, the tandem pair and the
    square in a channel; and the two that miss the C_D target there one rung finer (alpha = 0.5
    two rungs finer)."""
    rotating = str(SCENES / "rotating_cylinder_re100.toml")
    # at alpha = 0.5 the shedding still grows at t = 25 s (docs/bodies.md, the 2.5 s block table),
    # so that case runs to 60 s and averages over the last 30 s, after its shedding has saturated
    # (its channel's grid solution averages over 22.5-37.5 s); at alpha = 1 and 1.5 it is
    # saturated from t = 15 s, and they average over 15-45 s: a 10 s window resolves St only to
    # 7 % (half its frequency bin), a 30 s one to 2.4 %, below the 3 % target
    longer = {0.5: {"t_end": 60.0, "output.average_window": 30.0},
              1.0: {"t_end": 45.0, "output.average_window": 30.0},
              1.5: {"t_end": 45.0, "output.average_window": 30.0}}
    cases = [Case(f"body_rotating_a{spin:g}", "bodies", rotating, {"body.spin": spin, **longer.get(spin, {})},
                  {"kind": "rotating", "spin": spin, "re": 100}) for spin in (0.5, 1.0, 1.5)]
    # the tandem pair's SPH wake sheds irregularly at D/dp 10 (St of 8 s blocks 0.11-0.15; the
    # halves of an 18-60 s window 0.138 and 0.121; docs/bodies.md), so one 12 s window of the
    # shipped 30 s run can land anywhere in that range: its case runs to 60 s and averages over 42 s
    overrides = {"tandem": {"t_end": 60.0, "output.average_window": 42.0}}
    for kind, scene in (("oscillating", "oscillating_cylinder_re100.toml"),
                        ("tandem", "tandem_cylinders_re100.toml"),
                        ("square", "square_cylinder_channel.toml")):
        cases.append(Case(f"body_{kind}", "bodies", str(SCENES / scene), overrides.get(kind, {}),
                          {"kind": kind}))
    # one rung finer, D/dp 15, for the two cases whose C_D misses at D/dp 10 (over an hour each: run
    # on their own and added with --add-run); the square's wake turned asymmetric from t = 22 s at
    # D/dp 15 and its drag still rose at 40 s (docs/bodies.md), so it runs to 60 s over the last 30
    fine = {"dp": 0.25 / 15}
    finer = [Case("body_rotating_a0.5_D15", "bodies", rotating, {"body.spin": 0.5, **longer[0.5], **fine},
                  {"kind": "rotating", "spin": 0.5, "re": 100}),
             Case("body_square_D15", "bodies", str(SCENES / "square_cylinder_channel.toml"),
                  {**fine, "t_end": 60.0, "output.average_window": 30.0}, {"kind": "square"}),
             # alpha = 0.5's mean lift missed at D/dp 15 (-8.8 %, from -1.3 % at 10): one rung more
             Case("body_rotating_a0.5_D20", "bodies", rotating,
                  {"body.spin": 0.5, **longer[0.5], "dp": 0.25 / 20},
                  {"kind": "rotating", "spin": 0.5, "re": 100})]
    finer = [_run_on_its_own_if_long(case) for case in finer]
    # each finer case right after its shipped one, coarse to fine, so that the report's rows pair them
    return [c for base in cases for c in [base] + [f for f in finer if f.name.startswith(f"{base.name}_D")]]


def _canonical(obj) -> str:
    return canonical(obj)


def finished_statuses(case: Case) -> tuple:
    """The statuses that make a case finished: "ok", or its declared outcome (a known divergence)."""
    expect = case.meta.get("expect")
    return ("ok", expect) if expect and expect != "ok" else ("ok",)


def cached_summary(case: Case, out: Path) -> dict | None:
    """The stored summary of a finished case (status "ok" or the declared outcome, of the same
    resolved scene and time step, with its final state), or None when it must (re)run."""
    scene = case.resolved()
    return finished_summary(out / "cases" / case.name, scene.to_dict(), scene.time_step,
                            finished_statuses(case))


def case_spec(case: Case, out: Path, arch: str) -> RunSpec:
    """What a worker needs to run ``case`` into OUT/cases/NAME. A case without a scene file is the
    paper's case (``Case.resolved``), but ``taichi-sph run`` without one uses the accurate scheme:
    its scheme is passed explicitly."""
    scene = case.resolved()
    overrides = {k: str(v) for k, v in case.overrides.items()}
    if case.scene is None and "scheme" not in overrides:
        overrides["scheme"] = scene.scheme
    return RunSpec(name=case.name, folder=str((out / "cases" / case.name).resolve()),
                   scene=str(Path(case.scene).resolve()) if case.scene else None,
                   overrides=tuple(overrides.items()), expected=scene.to_dict(), dt=scene.time_step,
                   arch=arch, finished=finished_statuses(case), cost=case.cost())


def _running_elsewhere(folder: Path) -> int | None:
    """PID of a ``taichi-sph run`` already writing into ``folder`` (another runner's case), or None."""
    target = str(folder.resolve())
    for entry in Path("/proc").glob("[0-9]*"):
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        args = [a.decode(errors="replace") for a in argv]
        if "taichi_sph_apps.cli" in args and "--out" in args:
            k = args.index("--out")
            if (k + 1 < len(args) and str(Path(args[k + 1]).resolve()) == target
                    and int(entry.name) != os.getpid()):
                return int(entry.name)
    return None


def run_cases(cases: list[Case], out: Path, jobs: int, arch: str, stream=None,
              scheduler: str | None = None, label: str = "validate", client=None) -> dict[str, dict]:
    """Run every case not already done (not the ``meta["skip"]`` ones) on Dask distributed
    (:mod:`taichi_sph_apps.dask_runner`): a LocalCluster of ``jobs`` workers, the cluster at
    ``scheduler``, or ``client``'s; longest first. Returns the summaries by case name (a failed
    case maps to a summary with its status and reason). RunnerError if the cluster cannot be
    started or reached."""
    specs = [case_spec(case, out, arch) for case in cases if not case.meta.get("skip")]
    return run_specs(specs, scheduler=scheduler, jobs=jobs, label=label, stream=stream, client=client)
