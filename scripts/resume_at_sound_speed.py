"""Continue a checkpointed run at a higher sound speed: a developed flow at c0 = k U, carried on at
c0 = k' U, so that the costly start-up and the shedding's growth run at the cheaper time step.

The weak-compressibility error of a mean drag grows as Ma^2 (issue 13 item 6: at D/dp 20 on
benchmark 2D-2 the drag falls 1.7 points from c0 = 10 U to 20 U); measuring it at a fine
resolution from rest costs the whole run at the small time step. This script rewrites a
checkpoint so that ``taichi-sph run --resume`` goes on at the new sound speed:

- every particle keeps its place and velocity, and its density is moved to the one that gives the
  same Tait pressure at the new c0, rho' = rho0 (1 + P/B')^(1/gamma), P = B ((rho/rho0)^gamma - 1),
  B = rho0 c0^2 / gamma (the pressure field is the developed flow's; only the density's
  compressible part shrinks by (c0/c0')^2); the background pressure depends on U, not on c0;
- the time step is the new scene's (CFL h / c0'); the time so far must be a whole number of new
  steps, so the old step must be an integer multiple n of the new one (n = 2 from 10 U to 20 U):
  the step counter, the force history's steps and the start-up's damping and ramp steps are
  multiplied by n, so every time t = step dt stays what it was;
- ``t_end`` and ``output.average_window`` may be given anew (the window should begin after the
  switch and its acoustic transient, a few channel crossings L / c0').

    python scripts/resume_at_sound_speed.py SRC_DIR DST_DIR --sound-speed-factor 20 [--t-end 9]
        [--average-window 2]
    taichi-sph run --resume DST_DIR --checkpoint-every 600s

DST_DIR gets the new checkpoint.npz and a switch.json saying what was changed; SRC_DIR is left as
it was. A switch is a continuation, not a run from rest at the new c0: the averaged window holds
the new c0 only, but the shedding grew at the old one (a check at D/dp 20 against a run from rest
at 20 U is in docs/validation.md).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from taichi_sph.equation_of_state import tait_density_np, tait_pressure_np
from taichi_sph.scene import SceneError, scene_from_dict
from taichi_sph_apps.checkpoint import (CheckpointError, check_new_run_folder, read_checkpoint,
                                       write_continuation)


def switch_sound_speed(header: dict, state: dict, factor: float, t_end: float | None = None,
                       average_window: float | None = None) -> tuple[dict, dict, dict]:
    """(header, state, record of the change) of a checkpoint continued at
    ``fluid.sound_speed_factor = factor``; ValueError where the steps do not map."""
    old = scene_from_dict(header["scene"])
    overrides = {"fluid.sound_speed_factor": float(factor)}
    if t_end is not None:
        overrides["t_end"] = float(t_end)
    if average_window is not None:
        overrides["output.average_window"] = float(average_window)
    new = scene_from_dict(header["scene"], overrides)
    dt_old, dt_new = float(header["dt"]), new.time_step
    ratio = dt_old / dt_new
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-6 * ratio:
        raise ValueError(f"the old time step {dt_old:.6g} s is not a whole multiple of the new one "
                         f"{dt_new:.6g} s (ratio {ratio:.6g}); choose a higher factor that makes it one")
    time_s = header["step_count"] * dt_old
    if new.t_end <= time_s:
        raise ValueError(f"t_end {new.t_end:g} s is not after the checkpoint's time {time_s:g} s")
    rho0, gamma = old.fluid.rho0, old.fluid.gamma
    records = dict(state["records"])
    tait = tait_pressure_np(records["rho"].astype(np.float64), rho0, old.c0, gamma)
    if np.any(1.0 + tait / (rho0 * new.c0**2 / gamma) <= 0.0):
        raise ValueError("a particle's pressure is below what the new sound speed can hold")
    records["rho"] = tait_density_np(tait, rho0, new.c0, gamma).astype(records["rho"].dtype)
    scene = new.to_dict()
    scene["start"]["damping_steps"] = old.start.damping_steps * n
    scene["start"]["ramp_steps"] = old.start.ramp_steps * n
    scene_from_dict(scene)   # the rewritten scene is checked as if it came from a file
    out_state = {**state, "records": records,
                 "history_steps": np.asarray(state["history_steps"], dtype=np.int64) * n}
    out_header = {**header, "scene": scene, "step_count": int(header["step_count"]) * n, "dt": dt_new,
                  "time_s": time_s}
    before = state["records"]["rho"]
    change = {"from_sound_speed_factor": old.fluid.sound_speed_factor, "to_sound_speed_factor": float(factor),
              "c0_from": old.c0, "c0_to": new.c0, "dt_from_s": dt_old, "dt_to_s": dt_new, "step_multiple": n,
              "switch_time_s": time_s, "t_end": new.t_end, "average_window": new.output.average_window,
              "density_range_before": [float(before.min()), float(before.max())],
              "density_range_after": [float(records["rho"].min()), float(records["rho"].max())]}
    return out_header, out_state, change


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src", type=Path, help="run folder with the checkpoint to continue")
    ap.add_argument("dst", type=Path, help="new run folder (created; must not hold a checkpoint)")
    ap.add_argument("--sound-speed-factor", type=float, required=True, help="the new c0 / U")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--average-window", type=float, default=None)
    args = ap.parse_args(argv)
    try:
        header, state = read_checkpoint(args.src)
        check_new_run_folder(args.dst)
        header, state, change = switch_sound_speed(header, state, args.sound_speed_factor, args.t_end,
                                                   args.average_window)
    except (CheckpointError, SceneError, ValueError) as exc:
        print(f"resume_at_sound_speed: error: {exc}", file=sys.stderr)
        return 2
    write_continuation(args.dst, header, state, "switch.json", {"source": str(args.src), **change})
    print(f"c0 {change['c0_from']:g} -> {change['c0_to']:g} m/s at t = {change['switch_time_s']:g} s, "
          f"dt / {change['step_multiple']}; resume with: taichi-sph run --resume {args.dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
