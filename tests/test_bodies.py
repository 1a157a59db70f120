"""Several bodies and prescribed motion: per-body forces, symmetry, momentum exchange with the
fluid, the bodies' kinematics, and the one-line refusals of bodies that collide."""
import math

import numpy as np
import pytest

from taichi_sph.scene import SceneError, load_scene
from taichi_sph.state import BODY, FLUID

BOX = {"inflow.profile": "none", "domain.periodic_x": "true", "domain.side_walls": "periodic",
       "domain.length": "1.0", "domain.width": "1.0", "dp": "0.025", "body.diameter": "0.2",
       "body.center_x": "0.5", "body.center_y": "0.5", "start.damping_steps": "0", "start.ramp_steps": "100",
       "scheme": "accurate"}


def _sim(overrides, **kw):
    from taichi_sph.simulation import Simulation
    return Simulation(load_scene(None, overrides), **kw)


def _fluid_momentum(sim):
    snap = sim.snapshot()
    fluid = snap["kind"] == FLUID
    return sim.scene.particle_mass * snap["v"][fluid].astype(np.float64).sum(axis=0)


def test_two_mirrored_bodies_feel_mirrored_forces():
    """Two equal cylinders placed symmetrically about the middle of a channel driven by a body
    force: the same drag, opposite lift; each body has its own history and summary entry."""
    sim = _sim({"inflow.profile": "none", "domain.periodic_x": "true", "domain.side_walls": "no_slip",
                "domain.length": "1.0", "domain.width": "1.0", "dp": "0.025", "scheme": "accurate",
                "body.diameter": "0.2", "body.center_x": "0.5", "body.center_y": "0.3",
                "body[2].diameter": "0.2", "body[2].center_x": "0.5", "body[2].center_y": "0.7",
                "sph.body_force_x": "0.5", "start.damping_steps": "0", "start.ramp_steps": "0"},
               deterministic=True)
    assert sim.scene.body_names == ("body1", "body2")
    n = sim.particle_count
    ids = sim.state.p.body_id.to_numpy()[:n][sim.state.p.kind.to_numpy()[:n] == BODY]
    assert set(ids) == {0, 1}
    sim.run_steps(150)
    one, two = sim.force_history(0), sim.force_history(1)
    fx1, fx2 = one["fx"][-50:].mean(), two["fx"][-50:].mean()
    assert fx1 > 0 and fx2 > 0
    assert fx1 == pytest.approx(fx2, rel=0.02)
    scale = abs(fx1)
    assert one["fy"][-50:].mean() == pytest.approx(-two["fy"][-50:].mean(), abs=0.05 * scale)
    assert set(sim.force_histories()) == {"body1", "body2"}


def test_summary_csv_and_report_list_every_body(tmp_path):
    from taichi_sph_apps.headless import format_report, run_headless
    scene = load_scene(None, {**BOX, "domain.length": "2.0", "body.center_x": "0.6", "body.name": "front",
                              "body[2].diameter": "0.2", "body[2].center_x": "1.4", "body[2].center_y": "0.5",
                              "body[2].name": "rear", "sph.body_force_x": "0.5", "t_end": "0.05"})
    summary = run_headless(scene, tmp_path, "cpu", stream=open("/dev/null", "w"))
    assert summary["status"] == "ok"
    assert [b["name"] for b in summary["bodies"]] == ["front", "rear"]
    assert summary["wake_length"] is None and summary["wake_length_samples"] is None   # two bodies: none
    with np.load(tmp_path / "final_state.npz") as final:   # whose each body particle is, for a restart
        assert set(final["body_id"][final["kind"] == BODY]) == {0, 1}
    assert summary["bodies"][0]["cd"] == pytest.approx(summary["cd"])
    for b in summary["bodies"]:   # the mean lift's split (pressure, wall shear) adds up to it, as the drag's
        assert b["cl_pressure"] + b["cl_viscous"] == pytest.approx(b["cl_mean"], abs=1e-6 * abs(b["cd"]))
        assert b["cd_pressure"] + b["cd_viscous"] == pytest.approx(b["cd"], rel=1e-6)
    header = (tmp_path / "forces.csv").read_text().splitlines()[0].split(",")
    assert header == ["time", "front_fx", "front_fy", "front_cd", "front_cl", "rear_fx", "rear_fy", "rear_cd",
                      "rear_cl"]
    # each body records the background pressure's share of its pressure force; the report names it
    assert all(math.isfinite(b["cd_background"]) for b in summary["bodies"])
    report = format_report(summary)
    assert ("background-pressure share" in report) == (summary["cd_background"] != 0.0)
    assert any(line.startswith("front ") and "C_L mean" in line and "(pressure" in line.split("C_L mean")[1]
               for line in report.splitlines())
    assert any(line.startswith("rear ") for line in report.splitlines())


def test_the_wake_st_of_several_bodies_is_the_strongest_shedder_s():
    """The tandem pair's upstream cylinder shows a harmonic, the downstream one sheds: the scene's
    St is the body's with the largest lift in the shedding band, and says whose it is."""
    from taichi_sph.diagnostics import SHEDDING_KEYS, wake_shedding

    def body(name, st, band):
        return {"name": name, "st": st, "st_uncertainty": 0.01, "shedding_snr": 50.0,
                "shedding_frequency_hz": None if st is None else 4 * st, "st_source": "lift",
                "cl_amplitude_band": band}
    upstream, downstream = body("upstream", 0.373, 0.042), body("downstream", 0.125, 0.195)
    wake = wake_shedding([upstream, downstream])
    assert wake["st"] == 0.125 and wake["st_source"] == "downstream's lift"
    assert set(wake) == set(SHEDDING_KEYS)
    assert wake_shedding([body("a", None, 0.3), body("b", 0.2, 0.01)])["st"] == 0.2   # only b has a peak
    quiet = [{**body("a", None, 0.3), "no_shedding": "no shedding peak: the largest stands 3 times"},
             body("b", None, 0.01)]
    assert wake_shedding(quiet) == {"no_shedding": "a: no shedding peak: the largest stands 3 times; "
                                                   "b: no shedding peak"}
    assert wake_shedding([upstream]) == {}   # one body: its own


def test_a_heaving_run_reports_its_forcing_and_draws_from_its_final_state(tmp_path, capsys):
    """A heaving circle's summary names its forcing f D / U and the lift its St comes from (the
    vortex lift); its final state records where the body is, and `render --from-run` draws that
    state in one PNG without running anything."""
    import imageio.v2 as imageio

    from taichi_sph_apps.cli import main
    from taichi_sph_apps.headless import run_headless
    from taichi_sph_apps.render import FRAME_SIZE
    scene = load_scene(None, {**BOX, "body.heave_amplitude": "0.05", "body.heave_frequency": "2.0",
                              "start.ramp_steps": "0", "t_end": "0.05"})
    run = tmp_path / "heave"
    summary = run_headless(scene, run, "cpu", stream=open("/dev/null", "w"))
    assert summary["heave_st"] == pytest.approx(2.0 * 0.2 / scene.u_ref)
    assert summary["st_source"].startswith("vortex lift")
    with np.load(run / "final_state.npz") as z:
        body_y = z["x"][z["kind"] == BODY][:, 1].mean()
        # the particles sit where the last step placed them, one step of the motion behind
        assert z["body_center"][0, 1] == pytest.approx(body_y, abs=1e-3)
        assert abs(body_y - 0.5) > 0.01   # it moved
    frames = tmp_path / "png"
    assert main(["render", "--from-run", str(run), "--field", "vorticity", "--out", str(frames)]) == 0
    image = imageio.imread(frames / "heave_vorticity.png")
    assert image.shape[1::-1] == FRAME_SIZE
    assert main(["render", "--from-run", str(tmp_path / "nothing"), "--out", str(tmp_path)]) == 2
    assert "--from-run" in capsys.readouterr().err


def test_a_body_at_rest_in_fluid_at_rest_feels_no_force():
    sim = _sim(BOX)
    sim.run_steps(60)
    h = sim.force_history()
    pressure_scale = sim.scene.background_pressure * sim.scene.body.diameter   # N/m on the body's width
    assert np.max(np.abs(h["fx"])) < 1e-3 * pressure_scale
    assert np.max(np.abs(h["fy"])) < 1e-3 * pressure_scale
    assert np.max(np.abs(_fluid_momentum(sim))) < 1e-6 * sim.scene.particle_mass * sim.particle_count


def test_the_background_pressure_share_of_the_body_force_is_recorded():
    """In fluid at rest at rho0 every particle's pressure is the background pressure P_b, so the
    body's pressure force is all P_b's share (nonzero: the body sits off the fluid's lattice, and a
    constant pressure cancels on a closed body only in the continuum); with P_b = 0 the share is 0."""
    off_lattice = {**BOX, "body.center_x": "0.5123", "body.center_y": "0.4871"}
    sim = _sim(off_lattice)
    sim.run_steps(1)
    h = sim.force_history()
    assert abs(h["fx_pressure"][0]) > 1e-6 * sim.scene.background_pressure * sim.scene.body.diameter
    assert h["fx_background"][0] == pytest.approx(h["fx_pressure"][0], rel=1e-4)
    assert h["fy_background"][0] == pytest.approx(h["fy_pressure"][0], rel=1e-4)
    sim = _sim({**off_lattice, "fluid.background_pressure": "0"})
    sim.run_steps(1)
    assert sim.force_history()["fx_background"][0] == 0.0


@pytest.mark.parametrize("motion", [{"body.heave_amplitude": "0.05", "body.heave_frequency": "2.0"},
                                    {"body.spin": "1.0", "body.shape": "square", "body.angle": "10"}])
def test_the_fluid_gains_the_momentum_the_moving_body_gives(motion):
    """A periodic box of fluid at rest around a heaving cylinder (or a spinning square): the
    fluid's momentum is minus the impulse of the force on the body (lab frame), step by step."""
    impulse = _momentum_exchange(motion)
    if "body.heave_amplitude" in motion:   # the heave pushes the fluid across: a real impulse
        assert abs(impulse[1]) > 1e-3


def _momentum_exchange(motion):
    sim = _sim({**BOX, **motion, "start.ramp_steps": "20"})
    b = sim.scene.body
    wall_speed = max(2 * math.pi * b.heave_frequency * b.heave_amplitude,
                     abs(2 * sim.scene.u_ref * b.spin / b.diameter) * sim.scene.body_shape.circumradius)
    p0 = _fluid_momentum(sim)
    impulse = np.zeros(2)
    for _ in range(6):
        sim.run_steps(30)
        h = sim.force_history()
        impulse = np.array([h["fx"].sum(), h["fy"].sum()]) * sim.dt
        gained = _fluid_momentum(sim) - p0
        # f32 round-off floor: the momentum of the fluid the body displaces at its wall speed
        floor = 1e-5 * sim.scene.fluid.rho0 * sim.scene.body_shape.area * wall_speed
        assert np.abs(gained + impulse).max() < 0.02 * np.abs(impulse).max() + floor, (gained, impulse)
    return impulse


def test_fluid_turning_with_a_spinning_body_feels_no_viscous_torque():
    """Fluid in rigid rotation with a spinning cylinder has no viscous stress (the Laplacian of
    omega e_z x r is zero), so the wall's no-slip ghosts must not drag it: the torque of the
    fluid's acceleration near the body (the pressure of this mirror-symmetric state gives none)
    stays a fraction of mu omega 2 pi R^2. Ghosts built from each dummy particle's own speed
    instead of the surface's lag by 2 omega d and give -0.78 of that scale at D/dp 8; the surface
    velocity gives +0.21 (the Shepard mean's residual mirror error)."""
    sim = _sim({**BOX, "body.spin": "1.0", "start.ramp_steps": "0"})
    sim.run_steps(2)   # the spin at its full rate (step 0 is the start-up's zero)
    n, p = sim.particle_count, sim.state.p
    x, kind = p.x.to_numpy()[:n] - 0.5, p.kind.to_numpy()[:n]
    omega, radius = 2 * sim.scene.u_ref * 1.0 / 0.2, 0.1
    fluid = kind == FLUID
    v = p.v.to_numpy()
    v[:n][fluid] = omega * np.stack([-x[fluid, 1], x[fluid, 0]], axis=1)
    p.v.from_numpy(v)
    sim.scheme.extrapolate_walls()
    sim.scheme.compute_acceleration()
    a = sim.state.acc.to_numpy()[:n]
    near = fluid & (np.hypot(x[:, 0], x[:, 1]) < radius + 3 * sim.scene.dp)
    torque = sim.scene.particle_mass * np.sum(x[near, 0] * a[near, 1] - x[near, 1] * a[near, 0])
    scale = sim.scene.viscosity * sim.scene.fluid.rho0 * omega * 2 * math.pi * radius**2
    assert abs(torque) < 0.35 * scale, torque / scale


def test_a_cylinder_spun_up_in_fluid_at_rest_drags_it_as_the_exact_solution():
    """No slip on a spinning wall: a cylinder spun impulsively at omega R = U / 2 (spin ratio 0.5)
    in fluid at rest.
    The fluid's mean azimuthal velocity in rings 0.5-3 dp from the surface follows the exact
    axisymmetric solution (taichi_sph_apps.analytic.spin_up_profile) after 0.5 s (diffusion length
    sqrt(nu t) = 2.8 dp). Measured at D/dp 8: 0.04-0.055 omega R behind it in every ring (about 10 %
    of the local speed 2-3 dp out: the no-slip ghosts pass on a little less of the wall's motion
    than the exact wall); a ghost that lagged the surface or a slipping wall would sit further
    behind than the 0.1 omega R allowed here."""
    from taichi_sph_apps.analytic import spin_up_profile
    sim = _sim({**BOX, "body.spin": "0.5", "start.ramp_steps": "0"})
    sim.run_steps(int(round(0.5 / sim.dt)))
    snap = sim.snapshot()
    x = snap["x"].astype(np.float64) - 0.5
    r = np.hypot(x[:, 0], x[:, 1])
    fluid = snap["kind"] == FLUID
    v_theta = (x[:, 0] * snap["v"][:, 1] - x[:, 1] * snap["v"][:, 0]) / r
    radius, dp, nu = 0.1, sim.scene.dp, sim.scene.viscosity
    surface_speed = 2 * sim.scene.u_ref * 0.5 / 0.2 * radius
    exact_v = spin_up_profile(r, radius, surface_speed, nu, sim.time)   # one solve for every ring
    for lo in np.arange(0.5, 3.0, 0.5):
        ring = fluid & (r >= radius + lo * dp) & (r < radius + (lo + 0.5) * dp)
        exact = np.average(exact_v[ring], weights=r[ring])
        sph = np.average(v_theta[ring], weights=r[ring])
        assert abs(sph - exact) < 0.1 * surface_speed, (lo, sph / surface_speed, exact / surface_speed)


def test_the_bodies_follow_their_prescribed_motion():
    """Body particles turn with the spin (theta = sum of omega dt) and move with the heave, and
    carry the velocity of that motion."""
    sim = _sim({**BOX, "body.spin": "0.5", "start.ramp_steps": "0"})
    omega = 2 * sim.scene.u_ref * 0.5 / 0.2
    kinds = sim.state.p.kind.to_numpy()[: sim.particle_count]
    x0 = sim.state.p.x.to_numpy()[: sim.particle_count][kinds == BODY] - 0.5
    sim.run_steps(40)
    x = sim.state.p.x.to_numpy()[: sim.particle_count]
    v = sim.state.p.v.to_numpy()[: sim.particle_count]
    kinds = sim.state.p.kind.to_numpy()[: sim.particle_count]
    body, vb = x[kinds == BODY] - 0.5, v[kinds == BODY]
    # the last step placed the body at the turn before its own (the motion then advanced by omega dt)
    theta = sim.motion.theta[0] - omega * sim.dt
    radii0 = np.sort(np.hypot(x0[:, 0], x0[:, 1]))
    assert np.allclose(np.sort(np.hypot(body[:, 0], body[:, 1])), radii0, atol=1e-5)
    angle0 = np.sort(np.arctan2(x0[:, 1], x0[:, 0]) % (2 * math.pi))
    angle = np.sort((np.arctan2(body[:, 1], body[:, 0]) - theta) % (2 * math.pi))
    assert np.allclose(angle, angle0, atol=1e-4)
    tangential = body[:, 0] * vb[:, 1] - body[:, 1] * vb[:, 0]   # r x v = omega r^2
    assert np.allclose(tangential, omega * (body ** 2).sum(axis=1), rtol=1e-4, atol=1e-7)
    heave = _sim({**BOX, "body.heave_amplitude": "0.05", "body.heave_frequency": "1.0",
                  "start.ramp_steps": "0"})
    n = int(round(0.25 / heave.dt))   # a quarter period: the centre near +A
    heave.run_steps(n)
    assert heave.motion.center[0, 1] - 0.5 == pytest.approx(0.05, rel=0.02)
    shapes = heave.body_shapes()
    assert shapes[0].center[1] == pytest.approx(heave.motion.center[0, 1])


def test_a_resumed_moving_body_continues_its_motion():
    from taichi_sph.simulation import Simulation
    overrides = {**BOX, "body.spin": "0.5", "body.heave_amplitude": "0.02", "body.heave_frequency": "1.0"}
    whole = _sim(overrides, deterministic=True)
    whole.run_steps(60)
    first = _sim(overrides, deterministic=True)
    first.run_steps(30)
    state = first.state_dict()
    second = Simulation(first.scene, deterministic=True)
    second.load_state_dict(state)
    second.run_steps(30)
    assert np.allclose(second.motion.theta, whole.motion.theta) and np.allclose(second.motion.center,
                                                                                whole.motion.center)
    assert np.allclose(second.force_history()["fx"], whole.force_history()["fx"], rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("overrides, fragment", [
    ({"body[2].center_x": "2.35"}, r"the bodies body and body\[2\] overlap"),
    ({"body[2].center_x": "2.46"}, "are 0.01 m apart"),
    ({"body[2].center_x": "2.2", "body[2].center_y": "1.8", "body.heave_amplitude": "0.3",
      "body.heave_frequency": "1"}, "over their motion"),
    ({"body.heave_amplitude": "1.1", "body.heave_frequency": "1"}, "body.heave_amplitude"),
    ({"body.shape": "square", "body.spin": "1", "body.center_y": "0.19"},
     "body.center_y: 0.19 puts the body"),
    ({"body[2].center_x": "3.0", "body.name": "a", "body[2].name": "a"}, "names must differ"),
    ({"body[3].center_x": "3.0"}, "numbered 2, 3"),
    ({"body[2].center_x": "2.8", "body[2].center_y": "1.6", "body.heave_amplitude": "0.3",
      "body.heave_frequency": "1"}, None),   # clear of each other over the motion: accepted
])
def test_colliding_bodies_are_refused_in_one_line(overrides, fragment):
    if fragment is None:
        assert len(load_scene(None, overrides).bodies) == 2
        return
    with pytest.raises(SceneError, match=fragment) as info:
        load_scene(None, overrides)
    assert "\n" not in str(info.value)


def test_a_body_array_in_toml(tmp_path):
    path = tmp_path / "tandem.toml"
    path.write_text('scheme = "accurate"\n[[body]]\nname = "upstream"\ncenter_x = 1.5\n'
                    '[[body]]\nname = "downstream"\ncenter_x = 2.25\n')
    scene = load_scene(path)
    assert scene.body_names == ("upstream", "downstream")
    assert [b.center_x for b in scene.bodies] == [1.5, 2.25]
    from taichi_sph.scene import scene_from_dict
    assert scene_from_dict(scene.to_dict()) == scene


def test_every_shipped_scene_loads_and_lays_out():
    from pathlib import Path

    from taichi_sph.geometry import build_layout
    scenes = sorted((Path(__file__).resolve().parents[1] / "assets" / "scenes").glob("*.toml"))
    assert len(scenes) >= 10
    for path in scenes:
        scene = load_scene(path)
        layout = build_layout(scene)
        assert layout.count(BODY) > 0 or not scene.has_body, path.name
        assert set(np.unique(layout.body_id[layout.kind == BODY])) == set(range(len(scene.bodies))), path.name
