"""`taichi-sph converge`: observed order, Richardson extrapolation and GCI of finished runs."""
import copy
import json
from pathlib import Path

import pytest

from taichi_sph_apps.cli import main
from taichi_sph_apps.converge import GCI_SAFETY_FACTOR, gci_fine, study

ASSETS = Path(__file__).resolve().parents[1] / "assets" / "validation"
STORED = ASSETS / "re100_t45" / "accurate_ladder_re100_D20" / "summary.json"
SPACINGS = (0.02, 0.0125, 0.01)   # D/dp 12.5, 20, 25 of the 0.25 m cylinder


def cd_of(dp: float) -> float:
    """A coefficient converging at order 2 onto 1.4."""
    return 1.4 + 400.0 * dp**2


def write_run(folder: Path, dp: float, **changes) -> Path:
    """A summary of the stored D/dp 20 run moved to spacing ``dp``: its start-up steps and time step
    scaled with dp (the same start in seconds), C_D from :func:`cd_of`."""
    s = copy.deepcopy(json.loads(STORED.read_text()))
    scale = dp / s["scene"]["dp"]
    s["scene"]["dp"] = dp
    for key in ("damping_steps", "ramp_steps"):
        s["scene"]["start"][key] = round(s["scene"]["start"][key] / scale)
    s["dt_s"] *= scale
    s["cd"] = cd_of(dp)
    for key, value in changes.items():
        if key.startswith("scene_"):
            s["scene"][key[len("scene_"):]] = value
        else:
            s[key] = value
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps(s))
    return folder


def ladder(tmp_path: Path, changes_of_finest=None) -> list[Path]:
    finest = changes_of_finest or {}
    return [write_run(tmp_path / f"D{0.25 / dp:g}", dp, **(finest if dp == SPACINGS[-1] else {}))
            for dp in SPACINGS]


def test_order_two_is_recovered_with_its_extrapolation_and_gci(tmp_path):
    result = study(ladder(tmp_path))
    cd = next(q for q in result["quantities"] if q["key"] == "cd")
    assert cd["order"] == pytest.approx(2.0, abs=1e-6)
    assert cd["extrapolated"] == pytest.approx(1.4, abs=1e-9)
    f2, f3 = cd_of(SPACINGS[1]), cd_of(SPACINGS[2])
    assert cd["gci_fine"] == pytest.approx(GCI_SAFETY_FACTOR * (f2 - f3) / f3 / (1.25**2 - 1.0))
    assert cd["finest_error"] == pytest.approx(f3 / 1.457 - 1.0)   # the stored run's reference
    assert cd["extrapolated_error"] == pytest.approx(1.4 / 1.457 - 1.0)
    assert [r["d_over_dp"] for r in result["runs"]] == pytest.approx([12.5, 20.0, 25.0])


def test_the_runs_may_come_in_any_order(tmp_path):
    paths = ladder(tmp_path)
    assert study(paths[::-1]) == {**study(paths), "runs": study(paths[::-1])["runs"]}
    assert [r["dp"] for r in study(paths[::-1])["runs"]] == list(SPACINGS)


def test_a_change_below_the_runs_resolution_gets_no_order(tmp_path):
    # the stored St is the same at every spacing: differences of 0 against its half bin
    st = next(q for q in study(ladder(tmp_path))["quantities"] if q["key"] == "st")
    assert st["order"] is None and "resolution" in st["note"]


def test_the_cli_prints_the_table_and_writes_json(tmp_path, capsys):
    paths = ladder(tmp_path)
    out, png = tmp_path / "study.json", tmp_path / "study.png"
    assert main(["converge", *map(str, paths), "--json", str(out), "--png", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    assert "| C_D | 1.56 | 1.462 | 1.44 | 2.00 | 1.4 | 3.47 % | 1.457 | -1.17 % | -3.91 % |" in text
    assert "C_D viscous: no change between the levels" in text
    assert json.loads(out.read_text())["quantities"][0]["key"] == "cd"


@pytest.mark.parametrize("change, message", [
    ({"scene_re": 40.0}, "re is 40.0"),
    ({"status": "diverged"}, "did not finish"),
])
def test_runs_that_do_not_make_a_study_are_refused_in_one_line(tmp_path, capsys, change, message):
    assert main(["converge", *map(str, ladder(tmp_path, change))]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_start_up_of_another_length_in_seconds_is_refused(tmp_path, capsys):
    paths = ladder(tmp_path)
    s = json.loads((paths[-1] / "summary.json").read_text())
    s["scene"]["start"]["ramp_steps"] *= 2
    (paths[-1] / "summary.json").write_text(json.dumps(s))
    assert main(["converge", *map(str, paths)]) == 2
    assert "start.ramp_steps" in capsys.readouterr().err


def test_too_few_runs_a_missing_folder_and_a_repeated_spacing_are_refused(tmp_path, capsys):
    paths = ladder(tmp_path)
    assert main(["converge", *map(str, paths[:2])]) == 2
    assert "three or more" in capsys.readouterr().err
    assert main(["converge", *map(str, paths[:2]), str(tmp_path / "nowhere")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["converge", *map(str, [paths[0], *paths])]) == 2
    assert "same spacing" in capsys.readouterr().err


def test_the_stored_re100_rungs_have_no_asymptotic_range():
    """The Re 100 rungs at D/dp 17.7, 20 and 25 (docs/validation.md): C_D falls monotonically but at
    an order of about 0.3, too low to extrapolate."""
    result = study([ASSETS / "d17" / "accurate_re100_D17.7_t45",
                    ASSETS / "re100_t45" / "accurate_ladder_re100_D20",
                    ASSETS / "re100_t45" / "accurate_ladder_re100_D25"])
    cd = next(q for q in result["quantities"] if q["key"] == "cd")
    assert 0.2 < cd["order"] < 0.5 and cd["extrapolated"] is None and cd["gci_fine"] is None


def test_several_bodies_get_a_row_each_and_no_mixed_reference(tmp_path):
    stored = json.loads((ASSETS / "bodies" / "tandem_re100_t60" / "summary.json").read_text())
    paths = []
    for dp in (0.025, 0.02, 0.0125):
        s = copy.deepcopy(stored)
        scale = dp / s["scene"]["dp"]
        s["scene"]["dp"], s["dt_s"] = dp, s["dt_s"] * scale
        for key in ("damping_steps", "ramp_steps"):
            s["scene"]["start"][key] = round(s["scene"]["start"][key] / scale)
        for k, body in enumerate(s["bodies"]):
            body["cd"] = (1.2, 0.05)[k] + 100.0 * dp**2
        paths.append(tmp_path / f"D{0.25 / dp:g}")
        paths[-1].mkdir()
        (paths[-1] / "summary.json").write_text(json.dumps(s))
    rows = study(paths)["quantities"]
    drags = {q["body"]: q for q in rows if q["key"] == "cd"}
    assert set(drags) == {"upstream", "downstream"}
    assert drags["downstream"]["extrapolated"] == pytest.approx(0.05)
    assert all(q["reference"] is None for q in rows)


@pytest.mark.parametrize("start, accepted", [
    ({"start.damping_time": "1.5", "start.ramp_time": "6"}, True),   # the same start in seconds
    ({"start.damping_steps": "1000", "start.ramp_steps": "4000"}, False),   # steps: shorter at finer dp
    ("mixed", True),   # the finest rung in seconds, the others in steps of the same seconds
])
def test_a_ladder_of_one_start_in_seconds_is_one_scene(tmp_path, start, accepted):
    from taichi_sph.scene import load_command_scene
    paths = []
    for dp in SPACINGS:
        if start == "mixed":
            timed = load_command_scene(None, {"start.damping_time": "1.5", "start.ramp_time": "6",
                                              "dp": str(dp), "re": "100"})
            rung = ({"start.damping_time": "1.5", "start.ramp_time": "6"} if dp == SPACINGS[-1] else
                    {"start.damping_steps": str(timed.start.damping_steps),
                     "start.ramp_steps": str(timed.start.ramp_steps)})
        else:
            rung = start
        scene = load_command_scene(None, {**rung, "dp": str(dp), "re": "100"})
        s = {**json.loads(STORED.read_text()), "scene": scene.to_dict(), "dt_s": scene.time_step}
        paths.append(tmp_path / f"D{0.25 / dp:g}")
        paths[-1].mkdir()
        (paths[-1] / "summary.json").write_text(json.dumps(s))
    if accepted:
        assert len(study(paths)["runs"]) == 3
    else:
        with pytest.raises(ValueError, match="start.damping_steps is .* s: not one scene"):
            study(paths)


def test_stored_runs_of_one_step_under_two_meanings_of_sph_courant_are_one_ladder(tmp_path):
    """The Re 20 rungs at D/dp 17.7 (sph.courant 0.5) and 25 (sph.courant 1.0, when the scheme's
    own step was 0.25 h/c0) both stepped at 0.25 h/c0: their dt_s says so. A run at twice that step
    is another rule."""
    d17 = ASSETS / "d17" / "accurate_ladder_re20_D17.7"
    d25 = ASSETS / "d25" / "accurate_ladder_re20_D25"
    s = json.loads((d17 / "summary.json").read_text())
    scale = 0.02 / s["scene"]["dp"]
    s["scene"]["dp"], s["dt_s"] = 0.02, s["dt_s"] * scale
    for key in ("damping_steps", "ramp_steps"):
        s["scene"]["start"][key] = round(s["scene"]["start"][key] / scale)
    coarse = tmp_path / "D12.5"
    coarse.mkdir()
    (coarse / "summary.json").write_text(json.dumps(s))
    result = study([coarse, d17, d25])
    assert [round(r["d_over_dp"], 1) for r in result["runs"]] == [12.5, 17.7, 25.0]
    s["dt_s"] *= 2
    (coarse / "summary.json").write_text(json.dumps(s))
    with pytest.raises(ValueError, match="not one time-step rule"):
        study([coarse, d17, d25])


def test_an_off_axis_body_keeps_its_mean_lift():
    from taichi_sph.scene import load_scene

    from taichi_sph_apps.converge import _mean_lift_by_symmetry
    scenes = Path(__file__).resolve().parents[1] / "assets" / "scenes"
    assert _mean_lift_by_symmetry(load_scene(None))
    assert not _mean_lift_by_symmetry(load_scene(scenes / "schafer_turek_2d1.toml"))   # 0.2 m in 0.41 m
    assert not _mean_lift_by_symmetry(load_scene(scenes / "rotating_cylinder_re100.toml"))


@pytest.mark.parametrize("change, message", [
    ({"dt_s": "abc"}, "dt_s is 'abc', not a number"),
    ({"cd": "x"}, "cd is 'x', not a number"),
    ({"bodies": [1, 2]}, "bodies are not a list of named coefficient tables"),
])
def test_malformed_summaries_are_refused_in_one_line(tmp_path, capsys, change, message):
    assert main(["converge", *map(str, ladder(tmp_path, change))]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_low_refinement_ratio_and_a_quantity_some_runs_lack_are_said(tmp_path):
    paths = ladder(tmp_path, {"wake_length": 2.0})
    result = study(paths)
    assert any("L/D: only the runs at D/dp 25 have it" in w for w in result["warnings"])
    assert any("refinement ratio 1.25 below the 1.3" in w for w in result["warnings"])


def test_a_sweep_folder_gives_a_study_per_ladder(tmp_path, capsys):
    """`converge SWEEP_DIR`: one study for each value of the other grids; a ladder with a case
    missing says so in place and makes the exit status 3."""
    from taichi_sph_apps.sweep import case_name
    grids = [["re", ["100", "40"]], ["dp", [str(dp) for dp in SPACINGS]]]
    (tmp_path / "sweep.json").write_text(json.dumps({"format": "taichi_sph-sweep", "grids": grids}))
    for dp in SPACINGS:
        write_run(tmp_path / "cases" / case_name({"re": "100", "dp": str(dp)}), dp)
    for dp in SPACINGS[:2]:
        write_run(tmp_path / "cases" / case_name({"re": "40", "dp": str(dp)}), dp, scene_re=40.0)
    png, out = tmp_path / "ladder.png", tmp_path / "ladders.json"
    assert main(["converge", str(tmp_path), "--png", str(png), "--json", str(out)]) == 3
    text = capsys.readouterr().out
    assert "## re = 100" in text and "| C_D | 1.56 | 1.462 | 1.44 | 2.00 | 1.4 |" in text
    assert "## re = 40\n\nno study:" in text and "cannot read" in text
    assert (tmp_path / "ladder_re=100.png").exists() and not (tmp_path / "ladder_re=40.png").exists()
    studies = json.loads(out.read_text())["studies"]
    assert [s["params"] for s in studies] == [{"re": "100"}, {"re": "40"}] and "error" in studies[1]
    (tmp_path / "sweep.json").write_text(json.dumps({"grids": [["re", ["100"]]]}))
    assert main(["converge", str(tmp_path)]) == 2
    assert "do not include dp" in capsys.readouterr().err


def test_no_relative_gci_for_a_value_about_zero():
    assert gci_fine([-0.004, -0.0015, 5e-7], 1.66, 1.25) is None
    assert gci_fine([1.2, 1.1, 1.05], 1.0, 2.0) == pytest.approx(1.25 * 0.05 / 1.05 / 1.0)


def test_a_second_body_s_polygon_file_is_compared_by_its_contents(tmp_path):
    """Every body's keys are compared (body[2].* too); a polygon file in two checkouts is the same
    file when its contents are."""
    from taichi_sph_apps.converge import check_one_scene
    from taichi_sph.scene import dotted_keys
    one, two, other = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "c.csv"
    one.write_text("0,0\n1,0\n0,1\n")
    two.write_text(one.read_text())
    other.write_text("0,0\n2,0\n0,2\n")
    base = {"dp": 0.02, "body": {"shape": "circle"}, "more_bodies": [{"shape": "polygon", "file": str(one)}]}

    def run(dp, file):
        scene = {**base, "dp": dp, "more_bodies": [{"shape": "polygon", "file": str(file)}]}
        return {"path": f"D{dp}", "scene": dotted_keys(scene), "dt": dp, "step_in_cfl": 0.5, "today_dt": dp,
                "start_steps": {"start.damping_steps": 1, "start.ramp_steps": 1}, "dp": dp}
    assert "body[2].file" in run(0.02, one)["scene"]
    check_one_scene([run(0.04, one), run(0.02, two)])
    with pytest.raises(ValueError, match=r"body\[2\].file"):
        check_one_scene([run(0.04, one), run(0.02, other)])


def test_a_ramp_without_an_inflow_is_not_compared():
    """A scene without an inflow (Taylor-Green, Poiseuille) has nothing to ramp: ladders whose ramp
    lasts different times are one scene there, and not where an inflow ramps."""
    from taichi_sph_apps.converge import check_one_scene

    def run(dp, has_inflow):
        return {"path": f"D{dp}", "scene": {"dp": dp}, "dt": dp, "step_in_cfl": 0.5, "today_dt": dp,
                "start_steps": {"start.damping_steps": 0, "start.ramp_steps": 40}, "dp": dp,
                "start_parts": ("damping", "ramp") if has_inflow else ("damping",)}
    check_one_scene([run(0.04, False), run(0.02, False)])
    with pytest.raises(ValueError, match="start.ramp_steps is .* s: not one scene"):
        check_one_scene([run(0.04, True), run(0.02, True)])
