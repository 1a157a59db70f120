"""The validation report's prose quotes its numbers from the data: the scenes' set-up (start-up
durations, D, wall spacing), the ladder's refinement ratio and the reference tables. No simulation
runs: the case lists are built, their scenes resolved, and the report rendered from empty outputs.
"""
import dataclasses
import re
import shutil
from pathlib import Path

import pytest

from taichi_sph_apps import references as ref
from taichi_sph_apps.validation_cases import build_cases
from taichi_sph_apps.validation_eval import channel_vs_unbounded, ladder, refinement_ratio
from taichi_sph_apps.validation_format import and_list, fraction, table_head, table_row
from taichi_sph_apps.validation_io import CaseOutputs, load_validation
from taichi_sph_apps.validation_report import evaluate, render_report, rerender

ROOT = Path(__file__).resolve().parents[1]


def _changed(cases, group, change):
    """The case list with ``change(case) -> overrides`` merged into every case of ``group``."""
    return [dataclasses.replace(c, overrides={**c.overrides, **change(c)}) if c.group == group else c
            for c in cases]


def _report(cases, tmp_path) -> str:
    return render_report(evaluate(cases, {}, tmp_path), "test machine", "test", True, [])


@pytest.fixture(scope="module")
def quick():
    return build_cases(quick=True)


def test_start_up_in_the_prose_is_the_scenes_steps_times_its_time_step(quick, tmp_path):
    same = "Every level has the same physical start (1.5 s damping, {} s inflow ramp)."
    assert same.format(8) in _report(quick, tmp_path)

    def doubled(c):
        return {"start.ramp_steps": 2 * c.overrides["start.ramp_steps"]}
    assert same.format(16) in _report(_changed(quick, "ladder", doubled), tmp_path)
    one = _changed(quick, "ladder", lambda c: doubled(c) if c.meta["dp"] == 0.04 else {})
    text = _report(one, tmp_path)
    assert "Start by level: D/dp 4: 1.5 s damping, 8 s inflow ramp; " in text
    assert "; D/dp 6.25: 1.5 s damping, 16 s inflow ramp." in text


def test_diameter_and_wall_spacing_come_from_the_scenes(quick, tmp_path):
    text = _report(quick, tmp_path)
    assert "(its channel: walls 10 D apart, no-slip, uniform inflow, dp = 0.05 m, D/dp = 5)" in text
    assert "Free-slip side walls 40 D apart (blockage 2.5 %), inlet 10 D upstream;" in text
    wider = _changed(quick, "unbounded", lambda c: {"domain.width": 20.0})
    bigger = _changed(wider, "paper_table", lambda c: {"body.diameter": 0.5})
    text = _report(bigger, tmp_path)
    assert "(its channel: walls 5 D apart, no-slip, uniform inflow, dp = 0.05 m, D/dp = 10)" in text
    assert "Free-slip side walls 80 D apart (blockage 1.25 %), inlet 10 D upstream;" in text


def test_richardson_uses_the_ladders_refinement_ratio(quick, tmp_path):
    """The quick ladder refines by 1.25: a second-order C_D extrapolates to its limit at order 2."""
    cases = [c for c in quick if c.group == "ladder" and c.meta["re"] == 20]
    assert refinement_ratio([c.meta["dp"] for c in cases]) == pytest.approx(1.25)
    results = {c.name: {"status": "ok", "cd": 2.0 + 3.0 * c.meta["dp"] ** 2, "st": None} for c in cases}
    rich = ladder(cases, CaseOutputs(results, tmp_path))[20]["richardson_cd"]
    assert rich["order"] == pytest.approx(2.0) and rich["extrapolated"] == pytest.approx(2.0)
    assert "Richardson extrapolation uses the three levels (ratio 1.25)." in _report(quick, tmp_path)
    assert refinement_ratio([0.04, 0.02, 0.0125]) is None


def test_channel_against_unbounded_rises_come_from_the_reference_tables(quick, tmp_path, monkeypatch):
    rises = channel_vs_unbounded()
    assert [r["re"] for r in rises["cd"]] == [20, 40, 100] and [r["re"] for r in rises["st"]] == [100]
    assert rises["cd"][0]["rise"] == pytest.approx(2.364 / 2.05 - 1.0)
    assert rises["st"][0]["rise"] == pytest.approx(0.1761 / ref.williamson_st(100) - 1.0)
    text = _report(quick, tmp_path)
    assert "walls 10 D apart raise C_D by 15, 14 and 9 % at Re 20, 40 and 100 and St by 7 % at Re 100" in text
    monkeypatch.setitem(ref.CHANNEL_FREESLIP[20], "cd", 2.46)
    assert "raise C_D by 20, 14 and 9 % at Re 20, 40 and 100" in _report(quick, tmp_path)


def test_the_stored_report_regenerates_from_its_validation_json(tmp_path):
    """assets/validation/report.md is what the renderers write from the validation.json beside it, and
    every file it cites is in the repository."""
    stored = ROOT / "assets" / "validation"
    for path in [stored / "validation.json", *stored.glob("*.png")]:
        shutil.copy(path, tmp_path / path.name)
    data = load_validation(tmp_path / "validation.json")
    assert 20 in data["ladder"] and 20 in data["accurate"]["ladder"]   # the Re keys are integers again
    text = rerender(tmp_path).read_text()
    assert text == (stored / "report.md").read_text()
    assert "shared/" not in text and "../" not in text
    cited = set(re.findall(r"\b((?:assets|docs|apps)/[\w./-]+\.\w+)", text))
    assert cited and all((ROOT / path).exists() for path in cited), cited


def test_formatting_helpers():
    assert fraction(1.0 / 3.0) == "1/3" and fraction(0.3) == "3/10" and fraction(0.123456) == "0.123456"
    assert and_list([1]) == "1" and and_list([1, 2, 3]) == "1, 2 and 3" and and_list([]) == ""
    assert table_head(["a", "b"]) == ["| a | b |", "|---|---|"] and table_row([1, "x"]) == "| 1 | x |"


def test_the_accurate_ladder_says_the_timing_of_its_own_case_set(quick, tmp_path):
    """Section 6.1 states the end time, window and step that the report's own cases asked of each
    Re (the quick set's, not the full set's), and a report stored without that context says
    nothing rather than today's full-set timing."""
    text = _report(quick, tmp_path)
    assert "The cases run to t = 14 s and average over t = 10-14 s at a step of 0.5 h/c0" in text
    assert "The cases run to t = 18 s and average over t = 12-18 s at a step of 0.5 h/c0" in text
    assert "t = 45 s" not in text
    data = evaluate(quick, {}, tmp_path)
    del data["context"]["accurate_ladder_timing"]
    assert "The cases run to" not in render_report(data, "test machine", "test", True, [])
