"""The validation report on a fake case tree: the accurate scheme's sections, from made-up outputs.

No simulation runs: each case folder gets a summary.json (and a final_state.npz where the report
reads the flow field), written the way ``taichi-sph run`` writes them.
"""
import json
import math

import numpy as np
import pytest

from taichi_sph.state import FLUID
from taichi_sph_apps import references as ref
from taichi_sph_apps.validation_cases import build_cases
from taichi_sph_apps.validation_report import evaluate, render_report, write_report

CHANNEL_100 = ref.CHANNEL_FREESLIP[100]


def _summary(case, status="ok", **values):
    scene = case.resolved()
    return {"status": status, "reason": values.pop("reason", None), "scene": scene.to_dict(),
            "particles": 1000, "steps": 100, "dt_s": scene.time_step, "arch": "x64",
            "average_from_s": scene.t_end - scene.output.average_window, "average_to_s": scene.t_end,
            "active_terms": ["continuity"], **values}


def _channel(err_cd, err_st, err_cl, wall):
    """Coefficients of a free-slip-channel run at Re 100 with the given relative errors."""
    return {"cd": CHANNEL_100["cd"] * (1 + err_cd), "cd_pressure": CHANNEL_100["cd_pressure"],
            "cd_viscous": CHANNEL_100["cd_viscous"], "st": CHANNEL_100["st"] * (1 + err_st),
            "cl_amplitude": CHANNEL_100["cl_amplitude"] * (1 + err_cl), "wall_time_s": wall}


def _wake_state(scene, length_m):
    """Fluid on the body's axis behind its rear, flowing back over ``length_m``, forward beyond."""
    b = scene.body
    rear = b.center_x + 0.5 * b.diameter
    xs = np.arange(rear + 0.5 * scene.dp, rear + 5 * b.diameter, 0.5 * scene.dp)
    u = np.where(xs < rear + length_m, -0.05, 0.1)
    return {"x": np.stack([xs, np.full_like(xs, b.center_y)], axis=1), "v": np.stack([u, 0 * u], axis=1),
            "kind": np.full(len(xs), FLUID), "time": np.array(15.0)}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    cases = {c.name: c for c in build_cases()}
    runs = {
        "ladder_re100_D6.25": _channel(0.40, 0.30, 0.0, 50.0),
        "ladder_re100_D12.5": _channel(0.20, -0.10, 0.0, 500.0),
        "ladder_re100_D25": _channel(0.02, -0.01, 0.0, 5000.0),
        "accurate_ladder_re100_D6.25": {**_channel(0.05, 0.01, 0.20, math.sqrt(50.0 * 500.0)),
                                        "st_uncertainty": 0.0044},
        "ablation_no_delta": _channel(0.10, 0.0, 0.20, 100.0),
        "accurate_unbounded_re20": {"cd": 2.10, "st": None, "wall_time_s": 400.0},
        "accurate_unbounded_re20_W20": {"cd": 2.20, "st": None, "wall_time_s": 200.0},
        "accurate_unbounded_re20_W80": {"cd": 2.09, "st": None, "wall_time_s": 800.0},
        "schafer_turek_accurate_D10": {"cd": 5.60, "cl_mean": 0.0300, "st": None, "wall_time_s": 300.0},
    }
    results = {}
    for name, values in runs.items():
        case = cases[name]
        folder = out / "cases" / name
        folder.mkdir(parents=True)
        results[name] = _summary(case, **values)
        (folder / "summary.json").write_text(json.dumps(results[name]))
        if name.startswith("accurate_unbounded_re20") or name.startswith("schafer_turek"):
            length = 0.0845 if "schafer" in name else 0.2325
            np.savez(folder / "final_state.npz", **_wake_state(case.resolved(), length))
    # a diverged run is not handed over by --report-only: the report finds it in its folder
    walls = cases["ablation_no_walls"]
    (out / "cases" / walls.name).mkdir(parents=True)
    (out / "cases" / walls.name / "summary.json").write_text(
        json.dumps(_summary(walls, "diverged", reason="density off by 40 % at step 900", wall_time_s=30.0)))
    data = evaluate(list(cases.values()), results, out)
    text = render_report(data, "test machine", "test", False, [])
    return data, text, list(cases.values()), results, out


def test_paper_part_has_no_accurate_numbers(report):
    data, text, *_ = report
    assert data["ladder"][100]["levels"][0]["err_cd"] == pytest.approx(0.40)
    assert "accurate" not in json.dumps(data["ladder"])
    assert text.index("## 5. Where the method misses") < text.index("## 6. The accurate scheme")


def test_accurate_ladder_errors_and_skipped_rung(report):
    data, text, *_ = report
    block = data["accurate"]["ladder"][100]
    base, *_, finest = block["levels"]
    assert base["err_cd"] == pytest.approx(0.05) and base["err_cl_amplitude"] == pytest.approx(0.20)
    assert base["err_cd_pressure"] == pytest.approx(0.0, abs=1e-12)
    assert finest["status"] == "not run" and "GPU" in finest["reason"]
    assert block["finest_vs_richardson"]["cd"]["why"] == "D/dp 35 not run"
    assert "Finest rung (D/dp 35) C_D against the Richardson value: not checked: D/dp 35 not run." in text
    # each rung's own averaging window, and the window the case set asks of the Re 100 rungs
    assert "| 6.25 | 1000 | 100 | 158 | 30-45 | 1.5299 | +5.0 % |" in text
    assert "The cases run to t = 45 s and average over t = 30-45 s at a step of 0.5 h/c0" in text
    # St with the run's uncertainty, in the ladder and as the ablation's baseline
    assert "| – | 0.1779 ± 0.0044 | +1.0 % |" in text
    assert "| (baseline) | all on | 1.5299 | +5.0 % | – | 0.1779 ± 0.0044 |" in text


def test_equal_time_ratio_interpolates_the_paper_ladder(report):
    data, text, *_ = report
    et = data["accurate"]["equal_time"]
    cd = next(r for r in et["rows"] if r["quantity"] == "C_D" and r["re"] == 100)
    # halfway in log time between 50 s (40 %) and 500 s (20 %): sqrt(0.4 * 0.2)
    assert cd["paper_error_at_equal_time"] == pytest.approx(math.sqrt(0.08))
    assert cd["ratio"] == pytest.approx(0.05 / math.sqrt(0.08)) and cd["pass"] is True
    st = next(r for r in et["rows"] if r["quantity"] == "St")
    assert st["ratio"] == pytest.approx(0.01 / math.sqrt(0.30 * 0.10))
    assert et["compared"] == 2 and et["within_target"] == 2
    assert "At equal wall time the accurate scheme's error is 0.06 to 0.18 times the paper scheme's" in text
    assert "| 100 | C_D | 6.25 | 158 | 5.0 % | 28.3 % | 0.18 | pass |" in text


def test_the_lift_amplitude_is_compared_inside_the_shedding_band_where_the_run_has_one(tmp_path):
    """As a run's printed comparison (references.COMPARED_AS): the band amplitude where the summary
    has one, the raw half peak-to-peak (marked "(raw)") where it does not, and an ablation row
    against its baseline in one measure."""
    cases = {c.name: c for c in build_cases()}
    clean = CHANNEL_100["cl_amplitude"]
    runs = {"accurate_ladder_re100_D6.25": _channel(0.05, 0.01, 0.20, 100.0),   # no band amplitude
            "accurate_ladder_re100_D12.5": {**_channel(0.02, 0.0, 0.60, 1000.0),
                                            "cl_amplitude_band": 1.03 * clean},
            "ablation_no_delta": {**_channel(0.10, 0.0, 0.50, 100.0), "cl_amplitude_band": 0.9 * clean}}
    results = {}
    for name, values in runs.items():
        results[name] = _summary(cases[name], **values)
        (tmp_path / "cases" / name).mkdir(parents=True)
        (tmp_path / "cases" / name / "summary.json").write_text(json.dumps(results[name]))
    data = evaluate(list(cases.values()), results, tmp_path)
    text = render_report(data, "test machine", "test", False, [])
    coarse, fine = data["accurate"]["ladder"][100]["levels"][:2]
    assert fine["cl_amplitude_compared_as"] == "cl_amplitude_band"
    assert fine["err_cl_amplitude"] == pytest.approx(0.03)
    assert coarse["cl_amplitude_compared_as"] == "cl_amplitude"
    assert coarse["err_cl_amplitude"] == pytest.approx(0.20)
    assert f"| {1.03 * clean:.3f} | +3.0 % |" in text and f"| {1.2 * clean:.3f} (raw) | +20.0 % |" in text
    delta = next(r for r in data["accurate"]["ablation"]["rows"] if r["off"] == "delta")
    assert delta["cl_amplitude_compared_as"] == "cl_amplitude"   # the baseline has no band
    assert delta["change_cl_amplitude"] == pytest.approx(1.5 / 1.2 - 1.0)


def test_ablation_change_and_verdicts(report):
    data, text, *_ = report
    rows = {r["off"]: r for r in data["accurate"]["ablation"]["rows"]}
    delta = rows["delta"]
    assert delta["change_cd"] == pytest.approx(1.10 / 1.05 - 1.0)
    assert delta["verdict"]["helps"] == ["C_D"] and delta["verdict"]["does not help"] == ["St"]
    assert delta["verdict"]["no clear difference"] == ["C_L amplitude"]
    assert "C_D error +5.0 % with it, +10.0 % without (helps)" in text
    assert "St error +1.0 % with it, +0.0 % without (does not help)" in text
    walls = rows["walls"]
    assert walls["status"] == "diverged" and "density off by 40 %" in walls["verdict"]["sentence"]
    assert rows["shifting"]["status"] == "missing" and "no output yet" in rows["shifting"]["reason"]
    assert any("ablation: `delta` off" in line
               for line in text.splitlines() if line.startswith("- Accurate scheme"))


def test_confinement_wide_domain_and_schafer_turek(report):
    data, text, *_ = report
    acc = data["accurate"]
    conf = acc["confinement"]
    assert [r["width_d"] for r in conf["rows"]] == [20.0, 40.0, 80.0]
    assert (conf["change_cd_40d_to_widest"] == pytest.approx(2.09 / 2.10 - 1.0)
            and conf["target"]["pass"] is True)
    assert "From 40 D to 80 D apart C_D changes by -0.48 %: pass" in text
    wide20 = next(r for r in acc["unbounded"] if r["re"] == 20)
    assert wide20["err_cd_range"] == 0.0 and wide20["targets"]["cd"]["pass"] is True
    assert (wide20["wake_length"] == pytest.approx(0.93, abs=0.03)
            and wide20["targets"]["wake_length"]["pass"] is True)
    st = next(r for r in acc["schafer_turek"] if r["scheme"] == "accurate" and r["d_over_dp"] == 10)
    assert st["recirculation_length_m"] == pytest.approx(0.0845, abs=0.003)
    assert st["err_cl"] == pytest.approx(0.03 / 0.0106 - 1.0) and st["in_range_cl"] is False
    expected = "Accurate scheme, Schafer-Turek 2D-1 D/dp 10 C_L: C_L 0.03 is +183.0 %"
    assert any(expected in line for line in text.splitlines())


def test_pending_cases_render_and_the_report_is_written(report, monkeypatch):
    data, text, cases, results, out = report
    assert "| 25 | – | – | – | – | – |" in text
    assert "`accurate_unbounded_re40`: missing (no output yet" in text
    monkeypatch.setenv("TAICHI_SPH_REVISION", "test")
    path = write_report(cases, results, out, quick=False)
    assert "### 6.5 Ablation" in path.read_text()
    saved = json.loads((out / "validation.json").read_text())
    assert saved["accurate"]["equal_time"]["compared"] == 2
    assert (out / "error_vs_runtime_schemes.png").exists()


def test_quick_set_renders(tmp_path):
    cases = build_cases(quick=True)
    data = evaluate(cases, {}, tmp_path)
    text = render_report(data, "test machine", "test", True, [])
    assert data["accurate"]["ablation"] is None and data["accurate"]["confinement"] is None
    assert "this set has 2 levels; Richardson extrapolation needs three" in text


def test_a_long_case_finished_elsewhere_counts_in_the_report(tmp_path):
    """A case the full set lists as too long for 2 CPU cores (meta skip) is reported with its
    result once its folder holds a finished run of the same scene (e.g. from a GPU machine)."""
    from taichi_sph_apps.validation_cases import accurate_cases
    from taichi_sph_apps.validation_report import CaseOutputs
    case = next(c for c in accurate_cases(False) if c.meta.get("skip"))
    io = CaseOutputs({case.name: {"status": "ok", "cd": 2.37, "wall_time_s": 3600.0}}, tmp_path)
    row = io.coefficients(case)
    assert row["status"] == "ok" and row["cd"] == 2.37
    assert CaseOutputs({}, tmp_path).base(case)["status"] == "not run"


def test_validate_exits_0_only_when_every_case_behaves_as_declared():
    """A declared divergence that diverges is a finding, not a failure; one that runs clean, an
    undeclared divergence or a missing case is not as declared."""
    from taichi_sph_apps.validation_cases import Case, build_cases
    quick = build_cases(quick=True)
    declared = [c for c in quick if c.meta.get("expect") == "diverged"]
    assert [c.name for c in declared] == ["unbounded_re100"] and declared[0].meta["expect_why"]
    plain = Case("a", "ladder", None, {}, {})
    known = Case("b", "unbounded", None, {}, {"expect": "diverged", "expect_why": "measured"})
    long = Case("c", "accurate_ladder", None, {}, {"skip": "too long here"})
    assert plain.as_declared({"a": {"status": "ok"}}) and not plain.as_declared({"a": {"status": "diverged"}})
    assert not plain.as_declared({})                                      # missing
    assert known.as_declared({"b": {"status": "diverged"}}) and not known.as_declared({"b": {"status": "ok"}})
    assert long.as_declared({}) and long.as_declared({"c": {"status": "ok"}})
    assert not long.as_declared({"c": {"status": "diverged"}})


def _stored_report(report, tmp_path):
    """(the report fixture's data, its cases by name, a folder holding it as validation.json)."""
    data, _, cases, _, _ = report
    folder = tmp_path / "validation"
    folder.mkdir()
    (folder / "validation.json").write_text(json.dumps({**data, "machine": "test", "revision": "test",
                                                        "quick": False}))
    return data, {c.name: c for c in cases}, folder


def test_a_long_rung_run_on_its_own_is_added_to_the_stored_report(report, tmp_path):
    """`validation_report DIR --add-run RUN_DIR`: the finished runs of four accurate-ladder cases
    (one resumed, its earlier legs' wall time not recorded) fill their levels; the Re 100 ladder
    then has five rungs, so its Richardson order and extrapolation over the finest three are
    computed; a run of another scene is refused in one line."""
    from taichi_sph_apps.validation_report import main
    data, by_name, folder = _stored_report(report, tmp_path)
    runs = []
    # C_D = ref (1 + 0.008 + 0.003 (dp / dp_35)^2): second order on the unequal ratios 17.7 : 25 : 35
    second_order = {d: 0.008 + 0.003 * (35.0 / d) ** 2 for d in (12.5, 17.7, 25.0, 35.0)}
    for name, err, extra in (("accurate_ladder_re100_D12.5", second_order[12.5], {}),
                             ("accurate_ladder_re100_D17.7", second_order[17.7], {}),
                             ("accurate_ladder_re100_D25", second_order[25.0], {}),
                             ("accurate_ladder_re100_D35", second_order[35.0], {"resumed_from_step": 5000})):
        run = tmp_path / name
        run.mkdir()
        (run / "summary.json").write_text(json.dumps(_summary(by_name[name], **_channel(err, 0.0, 0.1, 900.0),
                                                              **extra)))
        runs.append(run)
    assert main([str(folder), *(a for r in runs for a in ("--add-run", str(r)))]) == 0
    stored = json.loads((folder / "validation.json").read_text())
    block = stored["accurate"]["ladder"]["100"]
    assert [r["status"] for r in block["levels"]] == ["ok"] * 5
    assert [r["d_over_dp"] for r in block["levels"]] == pytest.approx([6.25, 12.5, 17.7, 25.0, 35.0])
    # Richardson over the finest three at their own ratios recovers order 2 and the limit 1.008 ref
    assert block["richardson_d_over_dp"] == pytest.approx([17.7, 25.0, 35.0])
    assert block["refinement_ratios"] == pytest.approx([25.0 / 17.7, 35.0 / 25.0])
    assert block["richardson_cd"]["order"] == pytest.approx(2.0, rel=1e-6)
    assert block["richardson_cd"]["extrapolated"] == pytest.approx(1.008 * CHANNEL_100["cd"], rel=1e-9)
    conv = block["convergence"]["cd"]
    assert conv["order"]["pass"] and conv["extrapolated"]["pass"] and not conv["finest"]["pass"]
    assert block["levels"][4]["wall_time_partial"] and not block["levels"][3]["wall_time_partial"]
    text = (folder / "report.md").read_text()
    assert "Richardson extrapolation over D/dp 17.7, 25, 35 (refinement ratios 1.412, 1.400" in text
    assert ("Convergence targets, C_D (reference ±1 %, order 1-3): finest rung (D/dp 35) +1.10 % from the "
            "reference, miss; extrapolated +0.80 %, pass; observed order 2.00, pass.") in text
    assert "| 35 | 1000 | 100 | ≥ 900 |" in text and "accurate_ladder_re100_D35" in text.split("## 1.")[0]
    # a wide-domain run at D/dp 12.5 (issue 13 item 4) goes beside the D/dp 6.25 row of its Re
    wide = tmp_path / "wide"
    wide.mkdir()
    fine = by_name["accurate_unbounded_re20_D12.5"]
    (wide / "summary.json").write_text(json.dumps(_summary(fine, cd=2.08, st=None, wall_time_s=1000.0)))
    np.savez(wide / "final_state.npz", **_wake_state(fine.resolved(), 0.2325))
    assert main([str(folder), "--add-run", str(wide)]) == 0
    rows = json.loads((folder / "validation.json").read_text())["accurate"]["unbounded"]
    re20 = [r for r in rows if r["re"] == 20]
    assert [r["d_over_dp"] for r in re20] == [6.25, 12.5] and re20[1]["cd"] == 2.08
    assert re20[1]["targets"]["cd"]["pass"] and re20[1]["wake_length"] == pytest.approx(0.93, abs=0.05)
    other = tmp_path / "other"
    other.mkdir()
    paper_rung = _summary(by_name["ladder_re100_D25"], **_channel(0, 0, 0, 1))
    (other / "summary.json").write_text(json.dumps(paper_rung))
    assert main([str(folder), "--add-run", str(other)]) == 2


def test_an_ablation_run_and_its_baseline_are_added_to_the_stored_report(report, tmp_path):
    """`--add-run` of an ablation case replaces its row; re-adding the baseline (the ladder's
    level at the same Re and dp) recomputes every ablation row's change against it."""
    from taichi_sph_apps.validation_report import main
    data, by_name, folder = _stored_report(report, tmp_path)
    before = {r["case"]: r for r in data["accurate"]["ablation"]["rows"]}
    assert before["ablation_no_delta"]["change_cd"] == pytest.approx(1.10 / 1.05 - 1)
    runs = {"ablation_no_delta": _channel(-0.16, 0.0, 0.20, 100.0),
            "accurate_ladder_re100_D6.25": _channel(-0.20, 0.01, 0.20, 160.0)}
    for name, values in runs.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "summary.json").write_text(json.dumps(_summary(by_name[name], **values)))
    assert main([str(folder), "--add-run", str(tmp_path / "ablation_no_delta")]) == 0
    block = json.loads((folder / "validation.json").read_text())["accurate"]["ablation"]
    rows = {r["case"]: r for r in block["rows"]}
    assert rows.keys() == before.keys()
    assert rows["ablation_no_delta"]["err_cd"] == pytest.approx(-0.16)
    assert rows["ablation_no_delta"]["change_cd"] == pytest.approx(0.84 / 1.05 - 1)
    assert main([str(folder), "--add-run", str(tmp_path / "accurate_ladder_re100_D6.25")]) == 0
    block = json.loads((folder / "validation.json").read_text())["accurate"]["ablation"]
    rows = {r["case"]: r for r in block["rows"]}
    assert block["baseline"]["cd"] == pytest.approx(0.80 * CHANNEL_100["cd"])
    assert rows["ablation_no_delta"]["change_cd"] == pytest.approx(0.84 / 0.80 - 1)
    assert "helps" in rows["ablation_no_delta"]["verdict"]["sentence"] or \
        "does not help" in rows["ablation_no_delta"]["verdict"]["sentence"]
    assert "| delta |" in (folder / "report.md").read_text()
    stopped = tmp_path / "stopped"   # an ablation run that diverged is a row too, not a refusal
    stopped.mkdir()
    (stopped / "summary.json").write_text(json.dumps(_summary(by_name["ablation_no_walls"], status="diverged",
                                                              reason="fluid particle left the domain",
                                                              wall_time_s=15.0)))
    assert main([str(folder), "--add-run", str(stopped)]) == 0
    block = json.loads((folder / "validation.json").read_text())["accurate"]["ablation"]
    rows = {r["case"]: r for r in block["rows"]}
    assert rows["ablation_no_walls"]["status"] == "diverged"
    assert "needed for the run to finish" in rows["ablation_no_walls"]["verdict"]["sentence"]


def test_the_bodies_section_compares_each_body_case_with_its_reference(tmp_path):
    """Section 7: the rotating cylinder against the grid solution of its channel (and, in a
    line below, Stojkovic's unbounded table), the heaving one against its forcing (lock-in), the
    tandem pair with the St of the cylinder that sheds, each with pass or miss; a case without a
    run is listed as missing."""
    cases = [c for c in build_cases() if c.group == "bodies"]
    by_name = {c.name: c for c in cases}
    grid, stojkovic = ref.ROTATING_CHANNEL_RE100[1.0], ref.ROTATING_RE100[1.0]
    tandem = ref.TANDEM_CHANNEL_RE100
    results = {
        "body_rotating_a1": _summary(by_name["body_rotating_a1"], cd=grid["cd"] * 1.2,
                                     cl_mean=grid["cl_mean"] * 0.98, st=grid["st"] * 1.01,
                                     average_from_s=15.0, average_to_s=25.0, wall_time_s=100.0),
        "body_rotating_a1.5": _summary(by_name["body_rotating_a1.5"], cd=1.0, cl_mean=-3.9, st=0.17,
                                       wall_time_s=100.0),
        "body_tandem": _summary(by_name["body_tandem"], cd=tandem["cd"], cl_mean=0.0, st=None,
                                bodies=[{"name": "upstream", "cd": tandem["cd"], "cl_mean": 0.0, "st": None},
                                        {"name": "downstream", "cd": 0.05, "cl_mean": 0.0,
                                         "st": 1.1 * tandem["st"], "st_uncertainty": 0.01}],
                                wall_time_s=100.0),
        "body_oscillating": _summary(by_name["body_oscillating"], cd=1.45, cl_mean=0.0, st=0.1490,
                                     heave_st=0.1485, st_source="vortex lift (...)", wall_time_s=100.0),
    }
    data = evaluate(cases, results, tmp_path)
    rows = {r["case"]: r for r in data["accurate"]["bodies"]}
    spin = rows["body_rotating_a1"]
    assert spin["err_cd"] == pytest.approx(0.2) and spin["pass_cd"] is False
    assert spin["pass_cl_mean"] is True and spin["pass_st"] is True
    assert rows["body_oscillating"]["err_st"] == pytest.approx(0.1490 / 0.1485 - 1)
    assert spin["published"]["cd"] == pytest.approx(grid["cd"] * 1.2 / stojkovic["cd"] - 1)
    faster = rows["body_rotating_a1.5"]
    assert faster["err_cd"] == pytest.approx(1.0 / ref.ROTATING_CHANNEL_RE100[1.5]["cd"] - 1)
    assert faster["published"]["cd"] == pytest.approx(1.0 / ref.ROTATING_RE100[1.5]["cd"] - 1)
    pair = rows["body_tandem"]
    assert pair["err_cd"] == pytest.approx(0.0) and pair["err_st"] == pytest.approx(0.1)
    assert not pair["pass_st"]
    assert pair["st_resolved"] == pytest.approx(0.01 / tandem["st"])   # the downstream's window
    # a run without an St uncertainty: the half bin of its 10 s window, D / (2 T U), marked
    half_bin = 0.25 / (2 * 10.0 * by_name["body_rotating_a1"].resolved().u_ref)
    assert spin["st_resolved"] == pytest.approx(half_bin / grid["st"]) and spin["st_half_bin_only"]
    text = render_report(data, "test machine", "test", False, [])
    section = text.split("## 7. Bodies")[1]
    assert "+20.0 % miss" in section and "Stojkovic" in section and "`body_square`: missing" in section
    assert "body_rotating_a1 against Stojkovic" in section
    assert "St from the downstream's lift" in section
    assert f"± {100 * 0.01 / tandem['st']:.1f} % |" in section
    assert f"± {100 * half_bin / grid['st']:.1f} %* |" in section


def test_report_command_refuses_a_folder_without_results_in_one_line(tmp_path):
    """`python -m taichi_sph_apps.validation_report DIR` without DIR/validation.json: exit 2, one
    line on stderr, nothing on stdout (not even Taichi's banner)."""
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-m", "taichi_sph_apps.validation_report", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1 and "no validation.json" in proc.stderr


def test_richardson_of_st_needs_differences_the_runs_resolve():
    """Three Re 100 rungs whose St moves by less than each run's own half frequency bin give no
    order (the 2026-12-24 ladder: 0.1759, 0.1756, 0.1754 at +-0.0083); rungs that resolve their
    change are extrapolated as before."""
    from taichi_sph_apps.validation_eval import ladder_block
    dps = (0.04, 0.02, 2.5 / 177, 0.01)

    def levels(sts, spread):
        return [{"dp": dp, "d_over_dp": 0.25 / dp, "cd": 1.5 - 0.1 * dp, "st": st, "st_uncertainty": spread}
                for dp, st in zip(dps, (0.15, *sts))]
    unresolved = ladder_block(100, levels((0.1759, 0.1756, 0.1754), 0.0083))["richardson_st"]
    assert unresolved["order"] is None and unresolved["extrapolated"] is None
    assert "below the runs' own resolution (± 0.0083)" in unresolved["note"]
    resolved = ladder_block(100, levels((0.1700, 0.1740, 0.1760), 0.0010))["richardson_st"]
    assert resolved["order"] == pytest.approx(2.0, abs=0.1) and resolved["extrapolated"] > 0.1760
    # rows without an uncertainty (stored before summaries had one) are extrapolated as they are
    bare = [{k: v for k, v in r.items() if k != "st_uncertainty"}
            for r in levels((0.1759, 0.1756, 0.1754), 0.0)]
    assert ladder_block(100, bare)["richardson_st"]["order"] is not None
    # one row without it does not hide the other rows' resolution
    mixed = levels((0.1759, 0.1756, 0.1754), 0.0083)
    del mixed[-1]["st_uncertainty"]
    assert ladder_block(100, mixed)["richardson_st"]["order"] is None


def test_a_body_case_new_since_the_stored_report_is_added_as_its_own_row(report, tmp_path):
    """`--add-run` with a body case that the stored report has no row for (a case added since, as
    the D/dp 15 square): its row joins the section in the cases' order, and the stored rows stay."""
    from taichi_sph_apps.validation_report import main
    data, by_name, folder = _stored_report(report, tmp_path)
    stored = json.loads((folder / "validation.json").read_text())
    if not stored["accurate"].get("bodies"):
        pytest.skip("the report fixture has no body cases")
    before = [r["case"] for r in stored["accurate"]["bodies"] if r["case"] != "body_square_D15"]
    stored["accurate"]["bodies"] = [r for r in stored["accurate"]["bodies"] if r["case"] != "body_square_D15"]
    (folder / "validation.json").write_text(json.dumps(stored))
    run = tmp_path / "square_D15"
    run.mkdir()
    square = ref.SQUARE_CHANNEL_RE100
    (run / "summary.json").write_text(json.dumps(_summary(by_name["body_square_D15"], cd=square["cd"] * 0.985,
                                                          cl_mean=-0.03, st=square["st"] * 1.02,
                                                          st_uncertainty=0.004, wall_time_s=6000.0)))
    assert main([str(folder), "--add-run", str(run)]) == 0
    rows = json.loads((folder / "validation.json").read_text())["accurate"]["bodies"]
    names = [r["case"] for r in rows]
    assert [n for n in names if n != "body_square_D15"] == before
    assert names.index("body_square_D15") == names.index("body_square") + 1
    added = rows[names.index("body_square_D15")]
    assert added["err_cd"] == pytest.approx(-0.015) and added["pass_cd"]
    assert added["d_over_dp"] == pytest.approx(15)
    assert "| body_square_D15 |" in (folder / "report.md").read_text()
