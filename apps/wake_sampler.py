"""The recirculation length of the averaging window's mean flow, sampled while a run goes.

One snapshot's L/D (:func:`taichi_sph_apps.analytic.wake_length`, the centreline velocity binned
by dp) carries the particle field's disorder: in the wide domain's steady Re 20 wake at D/dp 12.5
snapshots 1 s apart scatter by 3-4 % (0.88-0.95 D), more than a validation target's tolerance
allows one of them to decide. :class:`WakeSampler`, a :class:`taichi_sph_apps.run_loop.RunLoop`
hook, adds the centreline profiles of ``WAKE_SAMPLES`` snapshots spread evenly over the force
averaging window (the last ``output.average_window`` seconds before the run's last step; the
whole run when it is shorter) and gives the L/D of their mean,
the time-averaged flow's recirculation length, with the standard deviation of the single
snapshots' lengths beside it. A resumed run samples from where it resumes (the profiles are not
checkpointed); the summary says over which times.

Only a scene with one body that does not move and is symmetric about its centreline has it: a
spinning, heaving, second or asymmetric body (an airfoil, a polygon, a rectangle at an angle)
has no single recirculation bubble on the centreline behind it.
"""
from __future__ import annotations

import math

import numpy as np

from .analytic import body_rear, centreline_profile, profile_wake_length

WAKE_SAMPLES = 40   # snapshots over the averaging window (every 0.25 s of a 10 s window)
WAKE_KEYS = ("wake_length", "wake_length_scatter", "wake_length_samples", "wake_length_from_s",
             "wake_length_to_s")


class MeanProfile:
    """Centreline profiles (:func:`taichi_sph_apps.analytic.centreline_profile`) added snapshot by
    snapshot: each snapshot's own L/D, and the L/D of their sum, the time-averaged flow's."""

    def __init__(self, scene):
        self.scene, self.rear = scene, body_rear(scene)
        self.centres = self.sums = self.counts = None
        self.lengths: list[float | None] = []

    def add(self, state: dict) -> float | None:
        """Add one snapshot (x, v, kind); returns its own L/D."""
        centres, sums, counts = centreline_profile(state, self.scene, self.rear)
        if self.sums is None:
            self.centres, self.sums, self.counts = centres, sums.astype(float), counts.astype(np.int64)
        else:
            self.sums += sums
            self.counts += counts
        length = profile_wake_length(centres, sums, counts, self.scene, self.rear)
        self.lengths.append(length)
        return length

    def mean_flow_length(self) -> float | None:
        """L/D of the summed profile (None before any snapshot)."""
        if self.sums is None:
            return None
        return profile_wake_length(self.centres, self.sums, self.counts, self.scene, self.rear)


class WakeSampler:
    """RunLoop hook: the centreline profile at ``samples`` steps evenly spread from the averaging
    window's first step (or the run's first, if later) to the last."""

    def __init__(self, sim, total_steps: int, samples: int = WAKE_SAMPLES):
        scene = sim.scene
        self.total_steps = int(total_steps)
        self.profile = MeanProfile(scene)
        # the force window's: the last average_window seconds before the run's last step
        window_start = self.total_steps - int(math.floor(scene.output.average_window / sim.dt + 1e-9))
        first = max(sim.step_count, window_start, 0)
        self.steps = sorted({int(round(k)) for k in np.linspace(first, self.total_steps, max(1, samples))}
                            if first <= self.total_steps else set())
        self.next_step = self.steps[0] if self.steps else None
        self.times: list[float] = []

    def at_step(self, sim) -> None:
        self.profile.add(sim.snapshot())
        self.times.append(float(sim.time))
        later = [k for k in self.steps if k > sim.step_count]
        self.next_step = later[0] if later else None

    def report(self) -> dict:
        """wake_length (L/D of the mean profile; None without samples or without a reattachment
        in the profile), wake_length_scatter (standard deviation of the single snapshots' L/D),
        the number of samples and the times they span."""
        if not self.times:
            return {k: None for k in WAKE_KEYS}
        single = [v for v in self.profile.lengths if v is not None]
        return {"wake_length": self.profile.mean_flow_length(),
                "wake_length_scatter": float(np.std(single, ddof=1)) if len(single) >= 2 else None,
                "wake_length_samples": len(self.times),
                "wake_length_from_s": self.times[0], "wake_length_to_s": self.times[-1]}


def symmetric_about_centreline(body) -> bool:
    """Whether the body's centreline y = y_c is its wake's axis: a circle; a square, rectangle
    or ellipse at 0 or 90 degrees; a square at 45 (a diamond). An airfoil, a polygon or a body at
    another angle has no single recirculation bubble on that line."""
    if body.shape == "circle":
        return True
    angle = body.angle % 180.0
    aligned = min(angle, abs(angle - 90.0), 180.0 - angle) < 1e-9
    if body.shape in ("square", "rectangle", "ellipse") and aligned:
        return True
    return body.shape == "square" and abs(angle % 90.0 - 45.0) < 1e-9


def wake_sampler(sim, total_steps: int) -> WakeSampler | None:
    """A sampler for a scene with one body, symmetric about its centreline, that neither spins
    nor heaves; else None."""
    scene = sim.scene
    if len(scene.bodies) != 1:
        return None
    body = scene.bodies[0]
    if body.spin != 0.0 or body.heave_amplitude != 0.0 or not symmetric_about_centreline(body):
        return None
    return WakeSampler(sim, total_steps)
