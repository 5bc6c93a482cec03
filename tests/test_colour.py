"""sRGB ↔ linear: published values, round trips, finite gradients, and why it matters."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_dtype, assert_eager_matches_jit, assert_grad_matches_fd, assert_vmap_matches_loop

import jaxtex


def test_published_values():
    # sRGB 0.5 decodes to 0.21404 (IEC 61966-2-1); the segments meet at 0.04045 / 0.0031308.
    lin = jaxtex.srgb_to_linear(jnp.array([0.0, 0.04045, 0.5, 1.0]))
    np.testing.assert_allclose(lin, [0.0, 0.04045 / 12.92, 0.214041, 1.0], rtol=1e-5)
    np.testing.assert_allclose(jaxtex.linear_to_srgb(lin), [0.0, 0.04045, 0.5, 1.0], rtol=1e-5, atol=1e-7)


def test_round_trip_and_monotone():
    c = jnp.linspace(0.0, 1.0, 1001)
    np.testing.assert_allclose(jaxtex.linear_to_srgb(jaxtex.srgb_to_linear(c)), c, atol=1e-12)
    assert bool(jnp.all(jnp.diff(jaxtex.srgb_to_linear(c)) > 0))


@pytest.mark.parametrize("fn", [jaxtex.srgb_to_linear, jaxtex.linear_to_srgb])
def test_gradients_finite_at_zero_and_match_fd(fn):
    grad = jax.vmap(jax.grad(fn))(jnp.array([-0.1, 0.0, 1e-12, 0.3, 1.0]))
    assert bool(jnp.all(jnp.isfinite(grad)))
    assert_grad_matches_fd(lambda x: jnp.sum(fn(x)), jnp.array([0.01, 0.2, 0.7]))


@pytest.mark.parametrize("fn", [jaxtex.srgb_to_linear, jaxtex.linear_to_srgb])
def test_jit_vmap_dtype(fn):
    x = jnp.array([[0.0, 0.2], [0.5, 0.9]], jnp.float32)
    assert_eager_matches_jit(fn, x)
    assert_vmap_matches_loop(fn, x)
    assert_dtype(fn(x), jnp.float32)
    assert_dtype(fn(x.astype(jnp.float64)), jnp.float64)


def test_filtering_encoded_values_darkens_edges():
    # A black/white edge averaged in sRGB gives 0.5 encoded = 21% of the light;
    # averaged in linear light it is 50%, which encodes to 0.735.
    edge = jnp.array([0.0, 1.0])
    in_srgb = jaxtex.srgb_to_linear(jnp.mean(edge))
    in_linear = jnp.mean(jaxtex.srgb_to_linear(edge))
    assert float(in_srgb) < 0.22 < 0.5 == float(in_linear)
    np.testing.assert_allclose(jaxtex.linear_to_srgb(in_linear), 0.7354, atol=1e-4)


def test_integer_input_refused():
    with pytest.raises(TypeError, match="floating-point"):
        jaxtex.srgb_to_linear(np.array([0, 128, 255], np.uint8))
