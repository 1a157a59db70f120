"""A checkpoint rebuilt from a finished run's final state, to continue a stored run whose own
checkpoint was not kept (the runs stored under ``assets/validation`` keep summary.json, forces.csv
and final_state.npz, not the checkpoint).

A final state holds every live particle's record that the accurate scheme carries (position,
velocity, density, kind, and with several bodies the body each body particle belongs to; inflow
and outflow buffers included), and the summary holds the scene, the
time step and the step count; the time, the start-up's ramp and the Shepard/Euler cadence follow
from the step (``Simulation.state_dict``). What it does not hold is the force history's
pressure/viscous/background parts (forces.csv keeps only the totals), so the rebuilt checkpoint
starts an empty history at the final step: the continued run's own summary averages over its
new leg only, and ``scripts/rewindow.py --earlier RUN_DIR`` reads the stored totals before it for a
window that spans both legs.

    python scripts/checkpoint_from_final_state.py RUN_DIR DST_DIR --t-end 70 [--average-window 32]
    taichi-sph run --resume DST_DIR --checkpoint-every 600s

Refused, in one line: a run that did not finish, a scheme whose record needs more than the final
state holds (the paper scheme's previous-step fields), moving bodies (their turn is not stored in
radians), several bodies without their body_id (final states written before 2026-12-24), a final time
that is not a whole number of steps, and a ``t_end`` not after it. DST_DIR gets checkpoint.npz and
continued_from.json (what was rebuilt from where); RUN_DIR is left as it was.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from taichi_sph.scene import SceneError, scene_from_dict
from taichi_sph_apps.checkpoint import check_new_run_folder, resume_arch, write_continuation

RECORD = ("x", "v", "rho", "kind")   # the accurate scheme's particle record (ParticleState.record)


def rebuild(summary: dict, final: dict, t_end: float, average_window: float | None = None
            ) -> tuple[dict, dict, dict]:
    """(header, state, record of what was rebuilt) of a checkpoint at the final state's time;
    ValueError where the run cannot be continued this way."""
    scene_dict = summary["scene"]
    if summary.get("status") != "ok":
        raise ValueError(f"the run did not finish (status {summary.get('status')!r}): continue it from its "
                         f"own checkpoint")
    if scene_dict.get("scheme") != "accurate":
        raise ValueError(f"scheme {scene_dict.get('scheme')!r}: only the accurate scheme's record "
                         f"({', '.join(RECORD)}) is all in a final state")
    if "body_center" in final:
        raise ValueError("the run has moving bodies, whose turn a final state does not keep")
    overrides = {"t_end": float(t_end)}
    if average_window is not None:
        overrides["output.average_window"] = float(average_window)
    scene = scene_from_dict(scene_dict, overrides)
    record = RECORD + (("body_id",) if len(scene.bodies) > 1 else ())   # several bodies: whose particle
    missing = [k for k in record + ("time",) if k not in final]
    if missing:
        raise ValueError(f"the final state lacks {', '.join(missing)} (a run with several bodies written "
                         f"before 2026-12-24 did not keep body_id)")
    dt = float(summary["dt_s"])
    if abs(scene.time_step - dt) > 1e-12 * dt:
        raise ValueError(f"the summary's time step {dt:.6g} s is not its scene's {scene.time_step:.6g} s")
    time_s = float(final["time"])
    steps = int(round(time_s / dt))
    if abs(steps * dt - time_s) > 1e-6 * dt:
        raise ValueError(f"the final time {time_s:.9g} s is not a whole number of steps of {dt:.6g} s")
    if scene.t_end <= time_s:
        raise ValueError(f"t_end {scene.t_end:g} s is not after the final state's time {time_s:g} s")
    records = {k: np.asarray(final[k]) for k in record}
    particles = len(records["kind"])
    state = {"records": records, "history_steps": np.zeros(0, dtype=np.int64),
             "history": np.zeros((0, 0), dtype=np.float64)}
    header = {"scene": scene.to_dict(), "step_count": steps,
              "particle_steps": int(summary.get("steps") or steps) * particles,   # a tally for the rate only
              "dt": dt, "time_s": steps * dt, "deterministic": bool(summary.get("deterministic", False)),
              "arch": resume_arch(summary.get("arch")),
              "extra": {}, "wall_time_s": summary.get("wall_time_all_legs_s") or summary.get("wall_time_s")}
    change = {"time_s": steps * dt, "step": steps, "particles": particles, "t_end": scene.t_end,
              "average_window": scene.output.average_window,
              "note": "the force history restarts empty at this step; forces.csv of the source holds "
                      "the totals before it"}
    return header, state, change


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src", type=Path, help="finished run folder: summary.json and final_state.npz")
    ap.add_argument("dst", type=Path, help="new run folder (created; must not hold a checkpoint)")
    ap.add_argument("--t-end", type=float, required=True)
    ap.add_argument("--average-window", type=float, default=None)
    args = ap.parse_args(argv)
    try:
        check_new_run_folder(args.dst)
        try:
            summary = json.loads((args.src / "summary.json").read_text())
            with np.load(args.src / "final_state.npz") as data:
                final = {k: data[k] for k in data.files}
        except (OSError, ValueError) as exc:
            raise ValueError(f"{args.src}: no readable summary.json and final_state.npz ({exc})") from None
        header, state, change = rebuild(summary, final, args.t_end, args.average_window)
    except (SceneError, ValueError, KeyError) as exc:
        print(f"checkpoint_from_final_state: error: {exc}", file=sys.stderr)
        return 2
    write_continuation(args.dst, header, state, "continued_from.json", {"source": str(args.src), **change})
    print(f"checkpoint at t = {change['time_s']:g} s (step {change['step']}, {change['particles']} "
          f"particles); resume with: taichi-sph run --resume {args.dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
