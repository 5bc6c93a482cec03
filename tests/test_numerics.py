"""The NaN-safe elementary operations of `jaxtex._numerics`: the fast arctangent and the small products."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtex._numerics import (
    all_computed,
    any_computed,
    arctan2_polynomial,
    dot,
    dot_kernel,
    matvec,
    safe_arctan2,
    sum_kernel,
)


def _ulps(approx, exact):
    """|approx − exact| in units of float32's spacing at exact."""
    spacing = np.spacing(np.abs(exact).astype(np.float32)).astype(np.float64)
    return np.abs(approx.astype(np.float64) - exact) / spacing


def _points():
    """Random points of every octant and scale, the axes and the diagonals (float32)."""
    rng = np.random.default_rng(0)
    random = rng.normal(size=(2, 100_000)) * 10.0 ** rng.uniform(-6, 6, size=(1, 100_000))
    t = np.array([1.0, 2.5e-3, 7e5])
    axes = np.concatenate([np.stack([t, 0 * t]), np.stack([0 * t, t]), np.stack([-t, 0 * t]),
                           np.stack([0 * t, -t]), np.stack([t, t]), np.stack([-t, t]),
                           np.stack([t, -t]), np.stack([-t, -t])], axis=1)  # fmt: skip
    return np.concatenate([random, axes], axis=1).astype(np.float32)


def test_arctan2_polynomial_is_within_its_stated_bound_of_the_true_angle():
    y, x = _points()
    exact = np.arctan2(y.astype(np.float64), x.astype(np.float64))
    approx = np.asarray(jax.jit(arctan2_polynomial)(y, x))
    assert approx.dtype == np.float32
    nonzero = exact != 0
    assert _ulps(approx[nonzero], exact[nonzero]).max() <= 2.5
    np.testing.assert_array_equal(approx[~nonzero], 0.0)


def test_safe_arctan2_is_the_polynomial_in_float32_and_arctan2_in_float64():
    y, x = _points()[:, :1000]
    safe, polynomial, exact = (jax.jit(f) for f in (safe_arctan2, arctan2_polynomial, jnp.arctan2))
    np.testing.assert_array_equal(np.asarray(safe(y, x)), np.asarray(polynomial(y, x)))
    y64, x64 = jnp.asarray(y, jnp.float64), jnp.asarray(x, jnp.float64)
    np.testing.assert_array_equal(np.asarray(safe(y64, x64)), np.asarray(exact(y64, x64)))


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_safe_arctan2_at_the_origin_is_zero_with_a_zero_gradient(dtype):
    zero = jnp.zeros((), dtype)
    value, grad = jax.jit(jax.value_and_grad(safe_arctan2, argnums=(0, 1)))(zero, zero)
    assert float(value) == 0.0
    assert [float(g) for g in grad] == [0.0, 0.0]


def test_the_float32_gradient_is_arctan2s():
    # ∂/∂y = x / r², ∂/∂x = −y / r²; the polynomial's derivative within float32 rounding.
    y, x = _points()[:, :2000]
    keep = (np.hypot(x, y) > 1e-3) & (np.hypot(x, y) < 1e3)
    y, x = y[keep], x[keep]
    gy, gx = jax.jit(jax.vmap(jax.grad(safe_arctan2, argnums=(0, 1))))(y, x)
    r = np.hypot(x.astype(np.float64), y.astype(np.float64))
    # r² ∂/∂y = x and r² ∂/∂x = −y, to 2e-5 of r (the gradient's scale times r²).
    assert np.all(np.abs(np.asarray(gy) * r**2 - x) <= 2e-5 * r)
    assert np.all(np.abs(np.asarray(gx) * r**2 + y) <= 2e-5 * r)


def test_dot_and_matvec_are_the_products():
    rng = np.random.default_rng(1)
    a, b, m = rng.normal(size=(5, 3)), rng.normal(size=(5, 3)), rng.normal(size=(5, 2, 3))
    # Batched by broadcasting and under vmap (as the renderer calls them): the same.
    both = jax.jit(lambda a, b, m: (dot(a, b), matvec(m, a), jax.vmap(dot)(a, b), matvec(m, a, b)))
    by_broadcast, products, by_vmap, offset = (np.asarray(r) for r in both(a, b, m))
    np.testing.assert_allclose(by_broadcast, np.einsum("bi,bi->b", a, b), rtol=1e-13)
    np.testing.assert_allclose(products, np.einsum("bij,bj->bi", m, a), rtol=1e-13)
    np.testing.assert_allclose(offset, np.einsum("bij,bj->bi", m, a - b), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(by_vmap, by_broadcast, rtol=1e-15)


def test_computed_masks_are_any_and_all_of_their_flags():
    # Every combination of three flags, one of them broadcast; jitted and vmapped alike.
    flags = np.array(np.meshgrid([False, True], [False, True], [False, True])).reshape(3, -1)
    a, b, c = flags
    masks = jax.jit(lambda a, b, c: (any_computed(a, b, c), all_computed(a, b, c), all_computed(a, True)))
    by_any, by_all, by_all_broadcast = (np.asarray(m) for m in masks(a, b, c))
    np.testing.assert_array_equal(by_any, a | b | c)
    np.testing.assert_array_equal(by_all, a & b & c)
    np.testing.assert_array_equal(by_all_broadcast, a)
    assert by_any.dtype == bool and by_all.dtype == bool
    vmapped = jax.vmap(lambda a, b, c: (any_computed(a, b, c), all_computed(a, b, c)))(a, b, c)
    np.testing.assert_array_equal(vmapped[0], by_any)
    np.testing.assert_array_equal(vmapped[1], by_all)


def test_dot_kernel_is_the_product_and_differentiates():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    products = jax.jit(lambda a, b: (dot_kernel(a, b), jax.vmap(dot_kernel)(a, b), dot(a, b)))
    by_broadcast, by_vmap, by_sum = (np.asarray(r) for r in products(a, b))
    np.testing.assert_allclose(by_broadcast, np.einsum("bi,bi->b", a, b), rtol=1e-13)
    np.testing.assert_allclose(by_vmap, by_broadcast, rtol=1e-15)
    np.testing.assert_allclose(by_sum, by_broadcast, rtol=1e-13)
    # ∂(a · b)/∂a = b, float64, and float32 stays float32.
    np.testing.assert_allclose(jax.grad(lambda a: dot_kernel(a, b[0]))(a[0]), b[0], rtol=1e-15)
    assert dot_kernel(a.astype(np.float32), b.astype(np.float32)).dtype == jnp.float32
    # The sum it is built on: over the last axis, batched and vmapped alike.
    sums = jax.jit(lambda a: (sum_kernel(a), jax.vmap(sum_kernel)(a)))(a)
    np.testing.assert_allclose(sums[0], a.sum(axis=-1), rtol=1e-13)
    np.testing.assert_allclose(sums[1], sums[0], rtol=1e-15)
