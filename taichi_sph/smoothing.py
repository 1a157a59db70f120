"""Smoothing functions (the SPH "kernels"; that word is kept for ``@ti.kernel``).

Each function exists twice: a ``@ti.func`` for the solver and a NumPy twin for tests and setup.
"""

import math

import numpy as np
import taichi as ti

WENDLAND_C2_2D = 7.0 / (4.0 * math.pi)   # sigma in W = sigma / h^2 (1 - q/2)^4 (2q + 1)
BOUNDARY_PHI0 = 1.77                      # Phi(0) of Monaghan & Kajtar 2009, section 4


@ti.func
def wendland_c2(q: ti.f32, inv_h2: ti.f32) -> ti.f32:
    """Wendland C2 in 2D: W(q) = 7/(4 pi h^2) (1 - q/2)^4 (2q + 1), 0 <= q <= 2, q = r/h.

    Source: Wendland (1995); normalisation as in Monaghan (2005) Rep. Prog. Phys. 68:1703.
    (The paper's eq. 4 prints (2 - q)^2 (1 + 2q), a garbling of this form.)
    """
    w = 0.0
    if q < 2.0:
        t = 1.0 - 0.5 * q
        w = WENDLAND_C2_2D * inv_h2 * t * t * t * t * (2.0 * q + 1.0)
    return w


@ti.func
def wendland_c2_dwdr_over_r(q: ti.f32, inv_h4: ti.f32) -> ti.f32:
    """(1/r) dW/dr for Wendland C2 in 2D, so that grad_i W_ij = r_ij * this.

    dW/dq = sigma/h^2 * (-5 q)(1 - q/2)^3, hence (1/r) dW/dr = -5 sigma / h^4 (1 - q/2)^3.
    """
    g = 0.0
    if q < 2.0:
        t = 1.0 - 0.5 * q
        g = -5.0 * WENDLAND_C2_2D * inv_h4 * t * t * t
    return g


@ti.func
def boundary_phi(q: ti.f32) -> ti.f32:
    """1D Wendland C4 used by the Monaghan-Kajtar boundary force, normalised so Phi(0) = 1.77.

    Phi(q) = (1.77/32) (1 + 5q/2 + 2 q^2) (2 - q)^5 for q < 2 (Monaghan & Kajtar 2009, CPC
    180:1811, section 4). The paper's eq. 9 prints 3q^2/2 for the quadratic term; 2 q^2 is the
    Wendland C4 polynomial (1 - s)^5 (1 + 5s + 8 s^2) with s = q/2, which we use.
    """
    phi = 0.0
    if q < 2.0:
        t = 2.0 - q
        phi = (BOUNDARY_PHI0 / 32.0) * (1.0 + 2.5 * q + 2.0 * q * q) * t * t * t * t * t
    return phi


# ---- NumPy twins -------------------------------------------------------------------------
def wendland_c2_np(q, h):
    q = np.asarray(q, dtype=float)
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return WENDLAND_C2_2D / h**2 * t**4 * (2.0 * q + 1.0)


def wendland_c2_dwdr_over_r_np(q, h):
    q = np.asarray(q, dtype=float)
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return -5.0 * WENDLAND_C2_2D / h**4 * t**3


def kernel_gradients_np(x_i, x_others, h):
    """(indices of the points within the support 2 h of x_i, grad_i W_ij of each) of the Wendland
    C2 kernel: grad_i W_ij = (dW/dr / r) (x_i - x_j); an analysis helper of the scripts, which sum
    pair forces over stored particles with their own weights."""
    d = np.asarray(x_i, dtype=float) - np.asarray(x_others, dtype=float)
    r = np.hypot(d[:, 0], d[:, 1])
    near = np.flatnonzero(r < 2.0 * h)
    return near, wendland_c2_dwdr_over_r_np(r[near] / h, h)[:, None] * d[near]


def boundary_phi_np(q):
    q = np.asarray(q, dtype=float)
    t = np.clip(2.0 - q, 0.0, None)
    return BOUNDARY_PHI0 / 32.0 * (1.0 + 2.5 * q + 2.0 * q * q) * t**5
