"""Tait equation of state for a weakly compressible liquid.

P = B ((rho/rho0)^gamma - 1), B = c0^2 rho0 / gamma (Batchelor 1967; Monaghan 1994,
J. Comput. Phys. 110:399). Sound speed c = c0 (rho/rho0)^((gamma - 1)/2).
"""

import numpy as np
import taichi as ti


@ti.func
def tait_pressure(rho: ti.f32, rho0: ti.template(), b: ti.template(), gamma: ti.template()) -> ti.f32:
    return b * (ti.pow(rho / rho0, gamma) - 1.0)


@ti.func
def tait_sound_speed(rho: ti.f32, rho0: ti.template(), c0: ti.template(), gamma: ti.template()) -> ti.f32:
    return c0 * ti.pow(rho / rho0, 0.5 * (gamma - 1.0))


@ti.func
def tait_density(p: ti.f32, rho0: ti.template(), b: ti.template(), gamma: ti.template()) -> ti.f32:
    """Inverse of :func:`tait_pressure`, rho = rho0 (1 + P/B)^(1/gamma), for P > -B (clamped)."""
    return rho0 * ti.pow(ti.max(1.0 + p / b, 1e-3), 1.0 / gamma)


def tait_pressure_np(rho, rho0, c0, gamma):
    b = c0**2 * rho0 / gamma
    return b * ((np.asarray(rho) / rho0) ** gamma - 1.0)


def tait_density_np(p, rho0, c0, gamma):
    b = c0**2 * rho0 / gamma
    return rho0 * (1.0 + np.asarray(p) / b) ** (1.0 / gamma)
