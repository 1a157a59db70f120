"""Runs the cross-backend cases on one arch and writes what they produced (used by
tests/test_backends.py, one process per arch: Taichi initialises once per process).

    python tests/backend_worker.py ARCH OUT_DIR [CASE ...]

For every case: OUT_DIR/CASE.npz with the final live particles (x, v, rho, kind), the body-force
history, the particle balance and the step count. Also OUT_DIR/primitives.json: the blocked
prefix sum against NumPy's cumsum and the blocked sum (f64 and the forced f32 fallback) against
NumPy's sum, at sizes that cross block boundaries, on this arch.
"""
import json
import sys
from pathlib import Path

import numpy as np

STEPS = 200
TOY = {"start.damping_steps": 10, "start.ramp_steps": 600, "output.force_every": 1}   # gentle: 0.2 U by
                                                                                      # step 200
# name: (scene file under assets/scenes or None for the paper's case, overrides, Simulation options)
CASES = {
    "paper_cylinder": ("paper_cylinder.toml", {"dp": 0.0625}, {}),
    "paper_cylinder_accurate": ("paper_cylinder.toml", {"dp": 0.0625, "scheme": "accurate"}, {}),
    "paper_cylinder_linear_walls": ("paper_cylinder.toml", {"dp": 0.0625, "scheme": "accurate",
                                                            "accurate.wall_pressure": "linear"}, {}),
    "quick_cylinder": ("quick_cylinder.toml", {"dp": 0.0625}, {}),
    "quick_cylinder_paper": ("quick_cylinder.toml", {"dp": 0.0625, "scheme": "paper"}, {}),
    "quick_cylinder_f32_sums": ("quick_cylinder.toml", {"dp": 0.0625}, {"f64_sums": False}),
    "square_accurate": ("paper_cylinder.toml", {"dp": 0.0625, "scheme": "accurate", "body.shape": "square",
                                                "body.angle": 30.0}, {}),
    "square_paper": ("paper_cylinder.toml", {"dp": 0.0625, "body.shape": "square"}, {}),
    "poiseuille": ("poiseuille.toml", {"dp": 0.05}, {}),
    "poiseuille_accurate": ("poiseuille.toml", {"dp": 0.05, "scheme": "accurate"}, {}),
    "taylor_green": ("taylor_green.toml", {"dp": 0.05}, {}),
    "taylor_green_accurate": ("taylor_green.toml", {"dp": 0.05, "scheme": "accurate"}, {}),
    "schafer_turek_2d1": ("schafer_turek_2d1.toml", {"dp": 0.02}, {}),
    # two bodies, both moving: a spinning cylinder and a heaving square behind it
    "moving_bodies_accurate": ("paper_cylinder.toml", {"dp": 0.0625, "scheme": "accurate", "body.spin": 1.0,
                                                       "body[2].shape": "square", "body[2].center_x": 3.2,
                                                       "body[2].heave_amplitude": 0.2,
                                                       "body[2].heave_frequency": 0.5}, {}),
    "unbounded_cylinder": ("unbounded_cylinder.toml", {"dp": 0.0625, "domain.length": 4.0,
                                                   "domain.width": 5.0, "body.center_x": 1.25,
                                                   "body.center_y": 2.5}, {}),
}
SCAN_SIZES = (1, 31, 64, 65, 4097, 100_003, 262_145)


def primitives() -> dict:
    import taichi as ti
    from taichi_sph.blocked import BlockedScan, BlockedSum
    rng = np.random.default_rng(3)
    out = {"scan": {}, "sum": {}}
    for n, block in [(n, b) for n in SCAN_SIZES for b in (None, 64)]:
        counts = rng.integers(0, 9, n).astype(np.int32)
        values = ti.field(ti.i32, n)
        values.from_numpy(counts)
        starts = ti.field(ti.i32, n)
        scan = BlockedScan(n, block)

        @ti.func
        def write(c, start):
            starts[c] = start

        @ti.kernel
        def run():
            scan.exclusive(values, write)

        run()
        expect = np.concatenate([[0], np.cumsum(counts)[:-1]])
        key = f"{n}" if block is None else f"{n}/block{block}"   # the arch's default, and the GPU's blocks
        out["scan"][key] = int(np.count_nonzero(starts.to_numpy() != expect))   # wrong entries
    n, live = 100_003, 99_001
    data = rng.normal(size=(n, 4)).astype(np.float32)
    field = ti.Vector.field(4, ti.f32, n)
    field.from_numpy(data)
    count = ti.field(ti.i32, ())
    count[None] = live
    expect = data[:live].astype(np.float64).sum(0)
    scale = float(np.abs(data[:live]).sum(0).max())

    @ti.func
    def value(i):
        return field[i]

    for f64, block in [(f, b) for f in (True, False) for b in (None, 64)]:
        total = BlockedSum(n, value, use_f64=f64, block=block)
        history = ti.Vector.field(4, total.dtype, 2)
        total.sum_into(count, history, 1)
        key = ("f64" if f64 else "f32") + ("" if block is None else f"/block{block}")
        out["sum"][key] = float(np.abs(history.to_numpy()[1] - expect).max() / scale)
    return out


def run_case(name: str, out: Path) -> None:
    from taichi_sph.scene import load_scene
    from taichi_sph.simulation import Simulation
    scene_file, overrides, options = CASES[name]
    root = Path(__file__).resolve().parents[1] / "assets" / "scenes"
    scene = load_scene(root / scene_file, {k: str(v) for k, v in {**TOY, **overrides}.items()})
    sim = Simulation(scene, deterministic=True, **options)
    sim.run_steps(STEPS)
    snap = sim.snapshot()
    # every body's force history, one after another
    histories = list(sim.force_histories().values()) or [sim.force_history()]
    alive, expected = sim.particle_balance(snap["kind"])
    np.savez(out / f"{name}.npz", x=snap["x"], v=snap["v"], rho=snap["rho"], kind=snap["kind"],
             fx=np.concatenate([h["fx"] for h in histories]), fy=np.concatenate([h["fy"] for h in histories]),
             steps=sim.step_count, alive=alive, expected=expected,
             dp=scene.dp, u_ref=scene.u_ref, rho0=scene.fluid.rho0,
             period=[sim.grid.length[a] if sim.grid.periodic[a] else 0.0 for a in range(2)])


def main(argv) -> int:
    arch, out, names = argv[0], Path(argv[1]), argv[2:] or list(CASES)
    out.mkdir(parents=True, exist_ok=True)
    from taichi_sph.runtime import device_summary, init_taichi
    init_taichi(arch)
    import taichi as ti
    cfg = ti.lang.impl.current_cfg()
    compile_settings = {"advanced_optimization": cfg.advanced_optimization, "opt_level": cfg.opt_level}
    (out / "primitives.json").write_text(json.dumps({"device": device_summary(), "compile": compile_settings,
                                                     **primitives()}))
    for name in names:
        run_case(name, out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
