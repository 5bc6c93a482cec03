"""Image conversions: integer ↔ float (exact round trips), grey channel axis, channel order.

Oracles: every uint8 and uint16 value, the stated formulas written in numpy,
and scikit-image's `img_as_float`/`img_as_ubyte`/`img_as_uint`. Shapes are
small; batched inputs (leading axes) are checked against a loop.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import skimage
from helpers import assert_dtype, assert_eager_matches_jit, assert_grads_match_fd, assert_vmap_matches_loop

import jaxtex

EVERY_UINT8 = np.arange(256, dtype=np.uint8).reshape(4, 8, 8)
EVERY_UINT16 = np.arange(65536, dtype=np.uint32).astype(np.uint16).reshape(16, 64, 64)


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_integer_float_round_trips_are_exact(dtype):
    for q in (EVERY_UINT8, EVERY_UINT16):
        x = jaxtex.image_to_float(q, dtype=dtype)
        assert_dtype(x, dtype)
        scale = np.iinfo(q.dtype).max
        # x = q / (2ᵇ − 1) in `dtype`, to one rounding (XLA may multiply by the reciprocal).
        eps = np.finfo(dtype).eps
        np.testing.assert_allclose(x, q.astype(np.float64) / scale, rtol=eps, atol=0)
        assert float(x.min()) == 0.0 and float(x.max()) == 1.0
        back = jaxtex.image_to_uint(x, dtype=q.dtype)
        assert back.dtype == q.dtype
        np.testing.assert_array_equal(back, q)


def test_float_to_integer_rounds_to_nearest_and_clips():
    x = np.array([-0.5, 0.0, 0.4 / 255, 0.5 / 255, 1.5 / 255, 0.6 / 255, 254.5 / 255, 1.0, 3.0, np.nan])
    # Nearest, halves to even (0.5 → 0, 1.5 → 2, 254.5 → 254); clipped; NaN → 0.
    expected = [0, 0, 0, 0, 2, 1, 254, 255, 255, 0]
    np.testing.assert_array_equal(jaxtex.image_to_uint(x), expected)
    sixteen = jaxtex.image_to_uint(np.array([0.25, 1.0]), dtype=jnp.uint16)
    np.testing.assert_array_equal(sixteen, [16384, 65535])


def test_agrees_with_scikit_image():
    rng = np.random.default_rng(0)
    q8 = rng.integers(0, 256, size=(5, 7, 3), dtype=np.uint8)
    q16 = rng.integers(0, 65536, size=(5, 7, 3), dtype=np.uint16)
    for q in (q8, q16):
        expected = skimage.img_as_float(q)
        np.testing.assert_allclose(jaxtex.image_to_float(q, dtype=jnp.float64), expected, rtol=1e-15, atol=0)
    x = rng.uniform(0, 1, size=(5, 7, 3))
    # scikit-image rounds to nearest as well (ties aside, which uniform draws do not hit).
    np.testing.assert_array_equal(jaxtex.image_to_uint(x), skimage.img_as_ubyte(x))
    np.testing.assert_array_equal(jaxtex.image_to_uint(x, dtype=jnp.uint16), skimage.img_as_uint(x))


def test_channel_axis_and_order():
    grey = np.arange(2 * 3 * 4, dtype=np.float32).reshape(2, 3, 4)  # a batch of two (3, 4) grey images
    with_axis = jaxtex.add_channel_axis(grey)
    assert with_axis.shape == (2, 3, 4, 1)
    np.testing.assert_array_equal(jaxtex.squeeze_channel_axis(with_axis), grey)
    first = np.arange(2 * 3 * 4 * 5).reshape(2, 3, 4, 5)  # (B, C, H, W)
    last = jaxtex.channels_last(first)
    assert last.shape == (2, 4, 5, 3)
    np.testing.assert_array_equal(last[1, 2, 3], first[1, :, 2, 3])
    np.testing.assert_array_equal(jaxtex.channels_first(last), first)
    # The integer dtype is kept (no conversion hides in the reshapes).
    assert jaxtex.channels_last(first.astype(np.uint8)).dtype == np.uint8


def test_eager_jit_vmap_and_gradients():
    rng = np.random.default_rng(1)
    images = rng.uniform(0, 1, size=(3, 4, 5, 2))

    def everything(image):
        q = jaxtex.image_to_uint(image)
        chw = jaxtex.channels_first(jaxtex.image_to_float(q, dtype=jnp.float64))
        return jaxtex.channels_last(chw), jaxtex.add_channel_axis(image[..., 0])

    jitted = jax.jit(everything)
    assert_eager_matches_jit(jitted, images[0], rtol=0, atol=0)
    assert_vmap_matches_loop(jitted, images, rtol=0, atol=0)
    # The reshapes are differentiable (the integer conversions are not).
    weights = rng.normal(size=(2, 4, 5))  # (C, H, W)

    def loss(image):
        return jnp.sum(jaxtex.squeeze_channel_axis(jaxtex.channels_first(image)[..., None]) * weights)

    assert_grads_match_fd(jax.jit(loss), images[0], grad=jax.jit(jax.grad(loss, argnums=(0,))))


@pytest.mark.parametrize(
    "call, error, message",
    [
        (lambda: jaxtex.image_to_float(np.zeros((2, 2), np.float32)), TypeError, r"`image` must be uint8"),
        (lambda: jaxtex.image_to_float(np.zeros((2, 2), np.int32)), TypeError, r"got int32"),
        (lambda: jaxtex.image_to_float(np.zeros(2, np.uint8), dtype=jnp.float16), TypeError, r"`dtype`"),
        (lambda: jaxtex.image_to_uint(np.zeros(2, np.uint8)), TypeError, r"`image` must be floating-point"),
        (lambda: jaxtex.image_to_uint(np.zeros(2), dtype=jnp.int8), TypeError, r"`dtype` must be uint8"),
        (lambda: jaxtex.squeeze_channel_axis(np.zeros((2, 2, 3))), ValueError, r"one channel.*\(2, 2, 3\)"),
        (lambda: jaxtex.add_channel_axis(np.zeros(3)), ValueError, r"\(\.\.\., H, W\), got shape \(3,\)"),
        (lambda: jaxtex.channels_last(np.zeros((2, 2))), ValueError, r"\(\.\.\., C, H, W\)"),
    ],
)
def test_bad_input_names_the_argument(call, error, message):
    with pytest.raises(error, match=message):
        call()
