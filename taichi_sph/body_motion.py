"""Prescribed body motion: the kinematics of each body, step by step, in NumPy (no Taichi).

A body may spin at the spin ratio alpha = omega D / (2 U) (counter-clockwise positive) and heave
across the flow as y(t) = y0 + A sin(2 pi f t). Both ramp in with the inflow: at step n, with
the start-up ramp factor r_n (:func:`taichi_sph.open_boundaries.ramp_factor`),

    omega_n = r_n 2 U alpha / D,     v_n = r_n A 2 pi f cos(2 pi f t_n),
    a_n = -r_n A (2 pi f)^2 sin(2 pi f t_n)          (the ramp's own rate is neglected),

and the turn and the centre advance with them: theta_{n+1} = theta_n + omega_n dt,
y_{n+1} = y_n + v_n dt (so the body follows the velocity its particles carry, exactly).
"""
from __future__ import annotations

import math

import numpy as np


class BodyMotion:
    """Turn and centre of every body of ``scene``; :meth:`table` is what the scheme uploads."""

    def __init__(self, scene):
        self.bodies = scene.bodies
        u = scene.u_ref
        self.omega0 = np.array([2.0 * u * b.spin / b.diameter for b in self.bodies])
        self.amplitude = np.array([b.heave_amplitude for b in self.bodies])
        self.frequency = np.array([b.heave_frequency for b in self.bodies])
        self.center0 = np.array([(b.center_x, b.center_y) for b in self.bodies], dtype=float).reshape(-1, 2)
        self.theta = np.zeros(len(self.bodies))        # turn since t = 0 [rad]
        self.center = self.center0.copy()              # centre now [m]

    def kinematics(self, time: float, ramp: float) -> np.ndarray:
        """One row per body: cx, cy, cos(theta), sin(theta), ux, uy, omega, ax, ay at ``time``."""
        omega = ramp * self.omega0
        vy, ay = heave(self.amplitude, self.frequency, time, ramp)
        zero = np.zeros(len(self.bodies))
        return np.stack([self.center[:, 0], self.center[:, 1], np.cos(self.theta), np.sin(self.theta),
                         zero, vy, omega, zero, ay], axis=1)

    def advance(self, table: np.ndarray, dt: float) -> None:
        """Move on by one step with the velocities of ``table`` (from :meth:`kinematics`)."""
        self.theta += table[:, 6] * dt
        self.center[:, 1] += table[:, 5] * dt

    def state(self) -> dict:
        return {"theta": self.theta.copy(), "center": self.center.copy()}

    def restore(self, state: dict) -> None:
        self.theta = np.asarray(state["theta"], dtype=float).copy()
        self.center = np.asarray(state["center"], dtype=float).reshape(-1, 2).copy()

    def angles_degrees(self) -> np.ndarray:
        """Each body's orientation now: its ``angle`` key plus the turn (for drawing and checks)."""
        return np.array([b.angle for b in self.bodies]) + np.degrees(self.theta)


def heave(amplitude, frequency, time, ramp):
    """Heave velocity and acceleration, v = r A 2 pi f cos(2 pi f t) and a = -r A (2 pi f)^2
    sin(2 pi f t), for NumPy arrays or scalars (per body, or per recorded time)."""
    w = 2.0 * math.pi * np.asarray(frequency)
    phase = w * np.asarray(time)
    scale = np.asarray(ramp) * np.asarray(amplitude) * w
    return scale * np.cos(phase), -scale * w * np.sin(phase)


def heave_acceleration(body, times: np.ndarray, ramps: np.ndarray) -> np.ndarray:
    """The body's transverse acceleration at the recorded times with their ramp factors (the law
    :meth:`BodyMotion.kinematics` moves it with)."""
    return heave(body.heave_amplitude, body.heave_frequency, times, ramps)[1]
