"""A run is compared with the reference that matches its configuration, and only then."""
import pytest

from taichi_sph.scene import load_scene
from taichi_sph_apps.references import compare_with_reference, reference_for


def test_the_free_slip_paper_channel_is_judged_against_the_openfoam_channel():
    scene = load_scene(None, {"re": "40", "domain.side_walls": "free_slip"})
    ref = compare_with_reference(scene, {"cd": 1.75 * 1.02, "st": None})
    assert "free-slip" in ref["name"] and ref["errors"]["cd"] == pytest.approx(0.02)
    assert reference_for(load_scene(None, {"re": "40"})) is None            # no-slip walls: nothing published
    assert reference_for(load_scene(None, {"re": "50", "domain.side_walls": "free_slip"})) is None


def test_schafer_turek_and_the_wide_domain_are_recognised():
    st = reference_for(load_scene("assets/scenes/schafer_turek_2d1.toml"))
    assert st["name"].startswith("Schafer-Turek") and st["values"]["cd"] == (5.57, 5.59)
    st2 = load_scene("assets/scenes/schafer_turek_2d2.toml")   # the same channel at Re 100: benchmark 2D-2
    ref2 = compare_with_reference(st2, {"cd": 3.4389, "st": 0.3016, "cl_amplitude": 0.993})
    assert ref2["name"] == "Schafer-Turek benchmark 2D-2" and ref2["errors"]["st"] == 0.0
    assert ref2["errors"]["cd"] == pytest.approx(3.4389 / 3.1958 - 1)
    assert ref2["errors"]["cl_amplitude"] == pytest.approx(0.993 / 1.0033 - 1)
    assert reference_for(load_scene("assets/scenes/schafer_turek_2d1.toml", {"re": "60"})) is None
    wide = load_scene("assets/scenes/unbounded_cylinder.toml", {"re": "100"})
    ref = compare_with_reference(wide, {"cd": 1.40, "st": 0.164, "cl_amplitude": 0.33})
    assert ref["errors"]["cd"] == pytest.approx(1.40 / 1.36 - 1) and abs(ref["errors"]["st"]) < 0.01
    assert ref["errors"]["cl_amplitude"] == 0.0
    assert reference_for(load_scene("assets/scenes/unbounded_cylinder.toml", {"domain.width": "5.0",
                                                                           "body.center_y": "2.5"})) is None


def test_the_channel_reference_table_is_the_one_kept_in_the_repository():
    """Every value of CHANNEL_FREESLIP is read back from the reference's own table, which lives in
    assets/references/ (not outside the project)."""
    from pathlib import Path

    from taichi_sph_apps.references import CHANNEL_FREESLIP, CHANNEL_FREESLIP_SOURCE
    path = Path(__file__).resolve().parents[1] / "assets" / "references" / "channel_freeslip_openfoam.md"
    assert str(path.relative_to(path.parents[2])) in CHANNEL_FREESLIP_SOURCE
    columns = ["cd", "cd_pressure", "cd_viscous", "cl_amplitude", "cl_rms", "st", "wake_length"]
    rows = {}
    for line in path.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 8 and cells[0].isdigit():
            rows[int(cells[0])] = {k: float(v) for k, v in zip(columns, cells[1:]) if v not in ("–", "-")}
    assert set(rows) == set(CHANNEL_FREESLIP)
    for re, values in CHANNEL_FREESLIP.items():
        for key, value in values.items():
            assert rows[re][key] == value, (re, key)


def test_the_square_in_breuers_channel_is_judged_against_the_grid_solution_on_the_mean_speed():
    """The shipped square-cylinder scene (Re 100 on U_max = 66.7 on the mean U) gets the OpenFOAM
    grid solution's midpoint, converted to the mean inflow speed (C_D x 9/4, St x 3/2); the same
    channel at another Re, a turned square or a circle there get none."""
    from taichi_sph_apps.references import SQUARE_CHANNEL_EXTRAPOLATIONS_UMAX as umax
    scene = load_scene("assets/scenes/square_cylinder_channel.toml")
    cd = 9 / 4 * sum(umax["cd"]) / 2
    ref = compare_with_reference(scene, {"cd": 1.03 * cd, "st": 3 / 2 * sum(umax["st"]) / 2})
    assert ref["name"].startswith("square cylinder") and "OpenFOAM" in ref["source"]
    assert ref["errors"]["cd"] == pytest.approx(0.03) and ref["errors"]["st"] == pytest.approx(0.0, abs=1e-12)
    for other in ({"re": "100"}, {"body.angle": "30"}, {"body.shape": "circle"}):
        assert reference_for(load_scene("assets/scenes/square_cylinder_channel.toml", other)) is None


def test_the_body_scenes_channels_are_judged_against_their_own_grid_solutions():
    """The spinning cylinder's scene (alpha = 1) and the tandem pair's get the OpenFOAM solution of
    their own channel (free-slip walls 16 D apart); a spin without one, a moved body, another Re
    or a second body in the paper's channel get none."""
    from taichi_sph_apps.references import ROTATING_CHANNEL_RE100, TANDEM_CHANNEL_RE100
    spinning = load_scene("assets/scenes/rotating_cylinder_re100.toml")
    grid = ROTATING_CHANNEL_RE100[1.0]
    ref = compare_with_reference(spinning, {"cd": 1.04 * grid["cd"], "cl_mean": grid["cl_mean"], "st": None})
    assert "alpha = 1" in ref["name"] and "OpenFOAM" in ref["source"]
    assert ref["errors"]["cd"] == pytest.approx(0.04) and ref["errors"]["cl_mean"] == 0.0
    assert ref["errors"]["st"] is None
    faster = load_scene("assets/scenes/rotating_cylinder_re100.toml", {"body.spin": "1.5"})
    faster = compare_with_reference(faster, {"cd": ROTATING_CHANNEL_RE100[1.5]["cd"], "st": None})
    assert "alpha = 1.5" in faster["name"] and faster["errors"]["cd"] == 0.0
    tandem = load_scene("assets/scenes/tandem_cylinders_re100.toml")
    ref = compare_with_reference(tandem, {"cd": 0.95 * TANDEM_CHANNEL_RE100["cd"]})
    assert "tandem" in ref["name"] and ref["errors"]["cd"] == pytest.approx(-0.05)
    for scene in (load_scene("assets/scenes/rotating_cylinder_re100.toml", {"body.spin": "0.7"}),
                  load_scene("assets/scenes/rotating_cylinder_re100.toml", {"body.center_x": "1.75"}),
                  load_scene("assets/scenes/rotating_cylinder_re100.toml", {"re": "80"}),
                  load_scene("assets/scenes/tandem_cylinders_re100.toml", {"body[2].center_x": "2.5"}),
                  load_scene(None, {"re": "100", "domain.side_walls": "free_slip", "body[2].shape": "circle",
                                    "body[2].diameter": "0.25", "body[2].center_x": "3.5",
                                    "body[2].center_y": "1.25"})):
        assert reference_for(scene) is None


def test_the_lift_amplitude_is_compared_inside_the_shedding_band_where_the_run_has_one():
    """A reference's C_L amplitude is a clean shedding lift's: the run's band amplitude is compared
    with it (the raw half peak-to-peak carries the particle noise), the raw one only when the run
    has no band amplitude, and the printed line says which."""
    from taichi_sph_apps.headless import format_report
    from taichi_sph_apps.references import SQUARE_CHANNEL_RE100
    scene = load_scene("assets/scenes/square_cylinder_channel.toml")
    grid = SQUARE_CHANNEL_RE100["cl_amplitude"]
    ref = compare_with_reference(scene, {"cd": None, "st": None, "cl_amplitude": 1.6 * grid,
                                         "cl_amplitude_band": 0.7 * grid})
    assert ref["errors"]["cl_amplitude"] == pytest.approx(-0.3)
    assert ref["compared_as"]["cl_amplitude"] == "cl_amplitude_band"
    raw = compare_with_reference(scene, {"cd": None, "st": None, "cl_amplitude": 1.6 * grid,
                                         "cl_amplitude_band": None})
    assert raw["errors"]["cl_amplitude"] == pytest.approx(0.6)
    assert raw["compared_as"]["cl_amplitude"] == "cl_amplitude"
    summary = {"status": "ok", "reason": None, "cd": 3.2, "cd_pressure": 2.7, "cd_viscous": 0.5,
               "average_from_s": 25.0, "average_to_s": 40.0, "cl_mean": 0.0, "cl_rms": 0.3,
               "cl_amplitude": 1.6 * grid, "cl_amplitude_band": 0.7 * grid, "st": None, "bodies": [],
               "particle_counts": {"fluid": 1, "wall": 0, "body": 0, "inflow": 0, "outflow": 0},
               "particles": 1, "steps": 1, "dt_s": 1e-3, "sim_time_s": 1e-3, "wall_time_s": 1.0,
               "particle_steps_per_second": 1.0, "device": None, "arch": "x64", "compared_with": ref}
    line = next(s for s in format_report(summary).splitlines() if s.startswith("reference"))
    assert "C_L amplitude (shedding band)" in line and "-30.0 %" in line
