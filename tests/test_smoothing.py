import numpy as np
import taichi as ti

from taichi_sph.smoothing import (boundary_phi, boundary_phi_np, wendland_c2, wendland_c2_dwdr_over_r,
                                  wendland_c2_dwdr_over_r_np, wendland_c2_np)


def test_wendland_normalised_in_2d():
    h = 0.03
    q = np.linspace(0.0, 2.0, 200001)
    integral = np.trapezoid(2 * np.pi * q * h * wendland_c2_np(q, h) * h, q)
    assert abs(integral - 1.0) < 1e-8


def test_lattice_sum_close_to_one():
    dp = 0.02
    h = 1.5 * dp
    g = np.arange(-6, 7) * dp
    x, y = np.meshgrid(g, g)
    q = np.hypot(x, y) / h
    assert abs(wendland_c2_np(q, h).sum() * dp * dp - 1.0) < 1e-2   # lattice quadrature: 1.005


def test_gradient_matches_finite_difference():
    h = 0.03
    r = np.linspace(0.001, 2 * h - 0.001, 50)
    eps = 1e-7
    dwdr = (wendland_c2_np((r + eps) / h, h) - wendland_c2_np((r - eps) / h, h)) / (2 * eps)
    assert np.allclose(wendland_c2_dwdr_over_r_np(r / h, h) * r, dwdr, rtol=1e-5, atol=1e-6)
    assert np.all(wendland_c2_dwdr_over_r_np(r / h, h) < 0)


def test_taichi_functions_match_numpy():
    h = 0.03
    q = np.linspace(0.0, 2.2, 64).astype(np.float32)
    qf = ti.field(ti.f32, 64)
    out = ti.Vector.field(3, ti.f32, 64)
    qf.from_numpy(q)

    @ti.kernel
    def fill():
        for i in qf:
            out[i] = ti.Vector([wendland_c2(qf[i], 1.0 / h**2), wendland_c2_dwdr_over_r(qf[i], 1.0 / h**4),
                                boundary_phi(qf[i])])

    fill()
    got = out.to_numpy()
    assert np.allclose(got[:, 0], wendland_c2_np(q, h), rtol=1e-5, atol=1e-3)
    assert np.allclose(got[:, 1], wendland_c2_dwdr_over_r_np(q, h), rtol=1e-5, atol=1.0)
    assert np.allclose(got[:, 2], boundary_phi_np(q), rtol=1e-5, atol=1e-7)
    assert got[-1, 0] == 0 and got[-1, 2] == 0          # compact support at q > 2
    assert abs(boundary_phi_np(0.0) - 1.77) < 1e-12


def test_kernel_gradients_np_picks_the_support_and_points_from_j_to_i():
    from taichi_sph.smoothing import kernel_gradients_np
    h = 0.1
    others = np.array([[0.05, 0.0], [0.0, -0.15], [0.3, 0.0], [0.0, 0.0]])
    near, grad = kernel_gradients_np([0.0, 0.0], others, h)
    assert list(near) == [0, 1, 3]      # 0.3 m is beyond 2 h; the point itself has r = 0, grad 0
    assert grad[0, 0] > 0 and grad[0, 1] == 0      # dW/dr < 0 times x_i - x_j = -0.05: along +x
    assert grad[1, 1] < 0 and np.all(grad[2] == 0)
    np.testing.assert_allclose(grad[0, 0], wendland_c2_dwdr_over_r_np(0.5, h) * -0.05)
