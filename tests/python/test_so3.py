"""tumble.so3 from Python: against finite differences and its own identities (the C++ kernel is
tested in depth by tests/so3; this checks the bindings' shapes and index conventions)."""
import numpy as np
import pytest

from tumble import so3

RNG = np.random.default_rng(20261217)
# Angles below pi, where log is exp's inverse (log returns the angle in [0, pi]).
ROTATIONS = [scale * u / np.linalg.norm(u) for scale, u in
             zip((1e-9, 1e-3, 0.5, 2.0, 3.1), RNG.normal(size=(5, 3)))]


def central(f, w, h=1e-6):
    return np.stack([(f(w + h * e) - f(w - h * e)) / (2 * h) for e in np.eye(3)])


@pytest.mark.parametrize("w", ROTATIONS)
def test_exp_is_a_rotation_and_log_inverts_it(w):
    R = so3.exp(w)
    assert R.shape == (3, 3)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    assert np.allclose(so3.log(R), w, atol=1e-12)
    assert np.allclose(so3.cross(w) @ np.array([1.0, 2.0, 3.0]), np.cross(w, [1.0, 2.0, 3.0]))


@pytest.mark.parametrize("w", ROTATIONS)
def test_derivatives_match_finite_differences(w):
    v = np.array([0.3, -1.2, 0.7])
    assert np.allclose(so3.exp_gradient(w), central(so3.exp, w), atol=1e-8)
    assert np.allclose(so3.exp_hessian(w), central(so3.exp_gradient, w), atol=1e-8)
    # rotate_gradient[a, j] = d(Rv)_a / dw_j: finite differences stack j first.
    assert np.allclose(so3.rotate_gradient(w, v), central(lambda x: so3.rotate(x, v), w).T,
                       atol=1e-8)
    fd = central(lambda x: so3.rotate_gradient(x, v), w)  # [k, a, j]
    assert np.allclose(so3.rotate_hessian(w, v), np.transpose(fd, (1, 2, 0)), atol=1e-8)


def test_identity_forms_equal_the_general_ones_at_zero():
    v = np.array([0.3, -1.2, 0.7])
    zero = np.zeros(3)
    assert np.array_equal(so3.rotate_gradient_at_identity(v), -so3.cross(v))
    assert np.allclose(so3.rotate_hessian_at_identity(v), so3.rotate_hessian(zero, v), atol=1e-15)
    assert np.allclose(so3.exp_gradient_at_identity(), so3.exp_gradient(zero), atol=1e-15)
    assert np.allclose(so3.exp_hessian_at_identity(), so3.exp_hessian(zero), atol=1e-15)
