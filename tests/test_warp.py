"""Whole-image warps: `warp_backward` (pull, with its coverage mask) and `warp_forward` (push).

Cross-checked against scikit-image's `transform.warp` (orders 0, 1, 3) and
kornia's `warp_perspective` (bilinear, nearest), with every layout and
convention conversion written out where it is made. The images are small and
non-square, the outputs non-square and of other sizes; the jitted functions
are jitted once here, and most tests share the same shapes so that they share
compiled code.
"""

import functools

import jax
import jax.numpy as jnp
import kornia
import numpy as np
import pytest
import skimage.transform
import torch
from helpers import (
    assert_dtype,
    assert_eager_matches_jit,
    assert_grad_matches_fd,
    assert_vmap_matches_loop,
    catmull_rom_weights,
    count_compiles,
    reference_coverage,
    reference_remap,
)
from hypothesis import given
from hypothesis import strategies as st

import jaxtex

warp_backward = jax.jit(jaxtex.warp_backward, static_argnames=("out_shape", "filter", "wrap", "return_mask"))
warp_forward = jax.jit(jaxtex.warp_forward, static_argnames=("out_shape", "splat"))

IMG = np.random.default_rng(10).random((24, 37, 3))  # (H, W, C), H ≠ W
OUT = (29, 43)  # (height, width) of most outputs: larger than IMG and not square
CVAL = 0.3  # scalar border, the only kind scikit-image's `cval` takes
BORDER3 = np.array([0.25, -1.5, 2.0])  # a (C,) border vector
# A mild projective dst_from_src whose output reaches past the source on every
# side, with every output pixel's preimage in front (w > 0; checked below).
H_CROSS = np.array([[0.9, 0.12, 3.1], [-0.08, 1.05, 2.7], [0.002, -0.003, 1.0]])

FILTERS = ("nearest", "bilinear", "bicubic")


def preimages(H, out_shape):
    """numpy float64 source points `H⁻¹ p` of every output pixel p, `(h, w, 2)`, and their w."""
    h, w = out_shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    p = np.einsum("ij,jhw->ihw", np.linalg.inv(H), np.stack([xs, ys, np.ones_like(xs)]))
    return np.moveaxis(p[:2] / p[2], 0, -1), p[2]


def test_cross_check_homography_is_in_front_and_reaches_past_the_source():
    xy, w = preimages(H_CROSS, OUT)
    assert w.min() > 0.5
    assert xy[..., 0].min() < -2 and xy[..., 0].max() > IMG.shape[1] + 2
    assert xy[..., 1].min() < -2 and xy[..., 1].max() > IMG.shape[0] + 2


# --- scikit-image --------------------------------------------------------------
#
# Conventions of `skimage.transform.warp(image, inverse_map, output_shape, ...)`:
# - it pulls: output pixel (x, y) = (column, row) samples the input at
#   inverse_map((x, y)); `ProjectiveTransform(matrix=H)` maps src → dst with
#   the same (x, y) = (column, row) and pixel centres on the integers. So a
#   jaxtex `dst_from_src` is handed over unchanged and
#   `inverse_map = ProjectiveTransform(matrix=H).inverse`.
# - `output_shape` is (rows, cols), like jaxtex's `out_shape`.
# - layout: both (H, W[, C]). We call it on 2-D (H, W) channel slices: for a
#   2-D image and a projective transform, orders 1 and 3 take its Cython path,
#   whose order 3 is Catmull-Rom (checked in the next test); other paths go
#   through `scipy.ndimage.map_coordinates`, whose order 3 is a prefiltered
#   cubic B-spline, a different interpolant. Order 0 always goes through
#   scipy.ndimage (skimage 0.26), which rounds halves up, floor(x + ½), as
#   jaxtex does (checked below).
# - mode ↔ wrap: "constant" ↔ "border" (cval ↔ border, scalar only), "edge" ↔
#   "clamp", "symmetric" ↔ "mirror", "wrap" ↔ "repeat". Both extend the texel
#   grid the same way, so they agree on every pixel, not only the interior.
# - `clip=False`: by default skimage clips the output to the input's range,
#   which would cut bicubic overshoot; `preserve_range=True`: no rescaling.

ORDER = {"nearest": 0, "bilinear": 1, "bicubic": 3}
SKIMAGE_MODE = {"border": "constant", "clamp": "edge", "mirror": "symmetric", "repeat": "wrap"}


def skimage_warp(image, H, out_shape, filter, wrap, cval=0.0):
    inverse_map = skimage.transform.ProjectiveTransform(matrix=H).inverse
    channels = [
        skimage.transform.warp(
            image[..., c], inverse_map, output_shape=out_shape, order=ORDER[filter],
            mode=SKIMAGE_MODE[wrap], cval=cval, preserve_range=True, clip=False,
        )
        for c in range(image.shape[2])
    ]
    return np.stack(channels, axis=-1)


@pytest.mark.parametrize("filter", FILTERS)
@pytest.mark.parametrize("wrap", ["border", "clamp", "mirror", "repeat"])
def test_warp_backward_matches_skimage(filter, wrap):
    out, mask = warp_backward(IMG, H_CROSS, OUT, filter=filter, wrap=wrap, border=CVAL, return_mask=True)
    expected = skimage_warp(IMG, H_CROSS, OUT, filter, wrap, cval=CVAL)
    xy, _ = preimages(H_CROSS, OUT)
    h, w = IMG.shape[:2]
    margin = 2  # the bicubic support
    interior = np.all((xy >= margin) & (xy <= np.array([w - 1, h - 1]) - margin), axis=-1)
    assert interior.mean() > 0.4
    np.testing.assert_allclose(out[interior], expected[interior], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)  # and up to the edges
    # The mask: the filter weight that fell inside the source, 1 in the
    # interior, 0 where the filter saw nothing of it (whatever the wrap).
    np.testing.assert_allclose(mask, reference_coverage(xy, (h, w), filter), rtol=0, atol=1e-12)
    np.testing.assert_allclose(mask[interior], 1, rtol=0, atol=1e-12)
    outside = np.any((xy < -margin - 0.5) | (xy > np.array([w, h]) + margin - 0.5), axis=-1)
    assert outside.sum() > 50
    np.testing.assert_array_equal(mask[outside], 0)


def test_skimage_order_3_is_catmull_rom():
    # The impulse response of skimage's order 3, shifted by a fraction t, is the
    # kernel itself: Catmull-Rom (Keys a = −½), not Keys a = −¾ (OpenCV, PyTorch).
    t = 0.3
    impulse = np.zeros((9, 9))
    impulse[4, 4] = 1.0
    shift = np.array([[1, 0, -t], [0, 1, 0], [0, 0, 1.0]])  # dst = src − t: output x samples x + t
    row = skimage_warp(impulse[..., None], shift, (9, 9), "bicubic", "border")[4, :, 0]
    # Output x samples x + t = 3 + t + k for k = −1…2 relative to floor; the impulse at 4
    # is the tap k = 1 of x = 3, k = 0 of x = 4, k = −1 of x = 5, k = 2 of x = 2.
    weights = catmull_rom_weights(t)  # taps floor + (−1, 0, 1, 2)
    np.testing.assert_allclose(row[[5, 4, 3, 2]], weights, rtol=0, atol=1e-14)
    a, s = -0.75, 1 + t  # Keys' kernel for 1 < |s| < 2, at the tap k = −1
    assert abs(row[5] - (a * s**3 - 5 * a * s**2 + 8 * a * s - 4 * a)) > 1e-2
    # and jaxtex agrees
    ours = warp_backward(impulse[..., None], shift, (9, 9), filter="bicubic", wrap="border", border=0.0)
    expected = skimage_warp(impulse[..., None], shift, (9, 9), "bicubic", "border")
    np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-15)


def test_skimage_order_0_rounds_halves_up_like_jaxtex():
    # A translation by exactly half a pixel puts every preimage on a tie.
    half = np.array([[1, 0, -0.5], [0, 1, -0.5], [0, 0, 1.0]])  # output (x, y) samples (x + ½, y + ½)
    ours = np.asarray(warp_backward(IMG, half, OUT, filter="nearest", wrap="border", border=CVAL))
    expected = skimage_warp(IMG, half, OUT, "nearest", "border", cval=CVAL)
    np.testing.assert_array_equal(ours, expected)
    # floor(x + ½): x + ½ = j + 1 → column j + 1 (and likewise rows)
    np.testing.assert_array_equal(ours[:23, :36], IMG[1:, 1:])
    np.testing.assert_array_equal(ours[23:], CVAL)


# --- kornia --------------------------------------------------------------------
#
# `kornia.geometry.transform.warp_perspective(src, M, dsize, mode, padding_mode,
# align_corners)`:
# - layout: src is NCHW (batch, channels, rows, cols): `image.permute(2, 0, 1)[None]`,
#   and back with `[0].permute(1, 2, 0)`. M is (B, 3, 3).
# - M is src → dst in pixels, as jaxtex's `dst_from_src`; dsize = (h, w), as `out_shape`.
# - align_corners=True puts pixel centres at the integers (normalized −1 and +1
#   are the centres of the first and last pixels), jaxtex's convention.
# - padding "zeros" ↔ wrap="border", border=0; "border" ↔ "clamp" (for bilinear,
#   clamping the coordinate and repeating the edge texel agree). Its
#   "reflection" reflects about the edge pixels' centres (numpy "reflect"),
#   which is not jaxtex's "mirror" (numpy "symmetric"): shown below.
# - nearest: torch rounds half to even (and the normalization moves ties by an
#   ulp), jaxtex rounds halves up; H_CROSS has no preimage near a tie.
# - kornia ignores the sign of H (see the hard cases); H_CROSS keeps w > 0.


def kornia_warp(image, H, out_shape, **kw):
    src = torch.from_numpy(image).permute(2, 0, 1)[None]  # HWC → NCHW
    M = torch.from_numpy(H)[None]
    out = kornia.geometry.transform.warp_perspective(src, M, out_shape, align_corners=True, **kw)
    return out[0].permute(1, 2, 0).numpy()  # NCHW → HWC


@pytest.mark.parametrize("filter", ["bilinear", "nearest"])
def test_warp_backward_matches_kornia(filter):
    xy, _ = preimages(H_CROSS, OUT)
    assert np.abs(xy - np.floor(xy) - 0.5).min() > 1e-6  # no ties for nearest
    expected = kornia_warp(IMG, H_CROSS, OUT, mode=filter, padding_mode="zeros")
    out = warp_backward(IMG, H_CROSS, OUT, filter=filter, wrap="border", border=0.0, return_mask=True)[0]
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)


def test_kornia_padding_modes_vs_jaxtex_wraps():
    bilinear = functools.partial(warp_backward, IMG, H_CROSS, OUT, filter="bilinear", border=CVAL,
                                 return_mask=True)  # fmt: skip
    clamp = bilinear(wrap="clamp")[0]
    expected = kornia_warp(IMG, H_CROSS, OUT, padding_mode="border")
    np.testing.assert_allclose(clamp, expected, rtol=0, atol=1e-12)
    # "reflection" ≠ "mirror": equal inside the source, different just outside it.
    mirror = bilinear(wrap="mirror")[0]
    reflection = kornia_warp(IMG, H_CROSS, OUT, padding_mode="reflection")
    xy, _ = preimages(H_CROSS, OUT)
    inside = np.all((xy >= 0) & (xy <= np.array([36, 23])), axis=-1)
    np.testing.assert_allclose(mirror[inside], reflection[inside], rtol=0, atol=1e-12)
    assert np.abs(mirror[~inside] - reflection[~inside]).max() > 0.1


# --- Hard cases: the horizon, infinity, singular and negated H ------------------

# dst_from_src whose exact inverse has bottom row (−⅛, 0, 1): output column x
# has w = 1 − x/8, so columns < 8 lie in front, column 8 maps to infinity
# (w = 0 exactly) and columns > 8 lie behind the source plane's horizon.
H_HORIZON = np.array([[1, 0, 0], [0, 1, 0], [0.125, 0, 1.0]])
HORIZON_CASES = [("nearest", "repeat"), ("bilinear", "border"), ("bicubic", "mirror")]
SINGULAR = {"zero": np.zeros((3, 3)), "rank 2": np.array([[1, 2, 3], [2, 4, 6], [0, 0, 1.0]])}
R_OUT = np.random.default_rng(11).normal(size=OUT + (3,))  # loss weights


def _loss(image, H):
    out, mask = warp_backward(image, H, OUT, filter="bilinear", wrap="border", border=CVAL, return_mask=True)
    return jnp.sum(out * R_OUT) + jnp.sum(mask * R_OUT[..., 0])


grad_loss = jax.jit(jax.grad(_loss, argnums=(0, 1)))


@pytest.mark.parametrize("filter, wrap", HORIZON_CASES)
def test_beyond_the_horizon_is_border(filter, wrap):
    np.testing.assert_array_equal(np.asarray(jaxtex.invert_homography(H_HORIZON))[2], [-0.125, 0, 1])
    out, mask = warp_backward(IMG, H_HORIZON, OUT, filter=filter, wrap=wrap, border=CVAL, return_mask=True)
    out, mask = np.asarray(out), np.asarray(mask)
    assert np.all(np.isfinite(out)) and np.all(np.isfinite(mask))
    np.testing.assert_array_equal(out[:, 8:], CVAL)  # at infinity and behind: exactly the border
    np.testing.assert_array_equal(mask[:, 8:], 0)
    # In front, the preimage (x, y)/w is sampled as usual.
    xs, ys = np.meshgrid(np.arange(8.0), np.arange(OUT[0]))
    w = 1 - xs / 8
    xy = np.stack([xs / w, ys / w], axis=-1)
    near = np.all(np.abs(xy) < 60, axis=-1)
    expected = reference_remap(IMG, xy[near], filter, wrap, CVAL)
    np.testing.assert_allclose(out[:, :8][near], expected, rtol=0, atol=1e-12)
    assert mask[:, :8].max() == pytest.approx(1)


def test_gradients_are_finite_at_the_horizon_and_for_singular_or_negated_H():
    for H in (H_HORIZON, *SINGULAR.values(), -H_CROSS):
        d_image, d_H = grad_loss(IMG, H)
        assert np.all(np.isfinite(d_image)) and np.all(np.isfinite(d_H)), H
    d_image, d_H = grad_loss(IMG, H_HORIZON)
    assert np.abs(d_H).max() > 0 and np.abs(d_image).max() > 0  # the front part is differentiable


@pytest.mark.parametrize("name", SINGULAR)
def test_singular_H_gives_border_everywhere(name):
    H = SINGULAR[name]
    out, mask = warp_backward(IMG, H, OUT, filter="bilinear", wrap="clamp", border=BORDER3, return_mask=True)
    np.testing.assert_array_equal(out, np.broadcast_to(BORDER3, out.shape))
    np.testing.assert_array_equal(mask, 0)


def test_negated_H_maps_everything_behind():
    # H and −H map every point to the same place, but with w of the other sign.
    bilinear = functools.partial(warp_backward, IMG, filter="bilinear", wrap="repeat", border=CVAL,
                                 return_mask=True)  # fmt: skip
    out, mask = bilinear(H_CROSS, OUT)
    assert mask.mean() > 0.5
    out, mask = bilinear(-H_CROSS, OUT)
    np.testing.assert_array_equal(out, CVAL)
    np.testing.assert_array_equal(mask, 0)


@pytest.mark.parametrize("wrap", ["repeat", "mirror"])  # the periodic wraps, where it was NaN
def test_perspective_division_overflow_is_border_not_nan(wrap):
    # Regression: a preimage with finite X, Y and tiny w > 0 whose quotient
    # X/w overflows to inf was sampled, and repeat/mirror reduced inf by its
    # period: inf − inf = NaN. Here, in float32, output pixel x = 8 has
    # w ≈ 1e-6 and X = 8e33, so X/w ≈ 8e39 > float32's maximum.
    src_from_dst = np.array([[1e33, 0, 0], [0, 1, 0], [-(1 - 2**-20) / 8, 0, 1]])
    H = jnp.asarray(np.linalg.inv(src_from_dst), jnp.float32)
    image = jnp.asarray(IMG[:7, :11, :2], jnp.float32)
    out = warp_backward(image, H, (1, 10), filter="bilinear", wrap=wrap, border=0.5)
    assert_dtype(out, jnp.float32)
    assert np.all(np.isfinite(out))
    np.testing.assert_array_equal(out[0, 8:], 0.5)  # at float infinity, then behind
    d_image = jax.grad(lambda im: jnp.sum(warp_backward(im, H, (1, 10), filter="bilinear", wrap=wrap)))(image)
    assert np.all(np.isfinite(d_image))
    # (Not asserted here: the gradient with respect to H, NaN in float32 for
    # this H — `jaxtex.invert_homography` normalizes by a [2, 2] cofactor of
    # 1e-33, whose square underflows; an issue of `_projective`, not of the warp.)


# --- Round trip ----------------------------------------------------------------


def test_round_trip_recovers_the_interior():
    # Warp by a mild H, then by H⁻¹: a smooth image comes back in the
    # interior, up to two bilinear resamplings of its curvature.
    ys, xs = np.mgrid[0:24, 0:37].astype(np.float64)
    smooth = np.stack([np.sin(xs / 9 + ys / 13), np.cos(xs / 11 - ys / 7), 0.5 + 0.001 * xs * ys], axis=-1)
    H = np.array([[1.02, 0.05, 0.8], [-0.04, 0.97, -0.6], [0.001, 0.0015, 1.0]])
    bilinear = functools.partial(warp_backward, out_shape=(24, 37), filter="bilinear", wrap="border",
                                 border=CVAL, return_mask=True)  # fmt: skip
    there, _ = bilinear(smooth, H)
    back, mask2 = bilinear(there, np.linalg.inv(H))
    interior = np.zeros((24, 37), bool)
    interior[3:-3, 3:-3] = True
    assert np.all(np.asarray(mask2)[interior] > 1 - 1e-12)
    assert np.abs(np.asarray(there) - smooth)[interior].max() > 0.1  # the warp did move the image
    np.testing.assert_allclose(np.asarray(back)[interior], smooth[interior], rtol=0, atol=0.01)


# --- warp_forward --------------------------------------------------------------


@pytest.mark.parametrize("splat", ["nearest", "bilinear"])
def test_forward_identity_reproduces_the_image_with_weight_one(splat):
    warped, weight = warp_forward(IMG, np.eye(3), OUT, splat=splat, border=BORDER3)
    np.testing.assert_array_equal(warped[:24, :37], IMG)
    np.testing.assert_array_equal(weight[:24, :37], 1)
    # The rest of the (larger) output saw nothing: weight 0, the border vector.
    np.testing.assert_array_equal(weight[24:], 0)
    np.testing.assert_array_equal(weight[:, 37:], 0)
    np.testing.assert_array_equal(warped[24:], np.broadcast_to(BORDER3, warped[24:].shape))


def test_forward_magnification_leaves_holes():
    # Scale 2: source pixel (j, i) lands on (2j, 2i); every other output pixel is a hole.
    warped, weight = warp_forward(IMG, np.diag([2.0, 2.0, 1.0]), OUT, splat="nearest", border=BORDER3)
    warped, weight = np.asarray(warped), np.asarray(weight)
    expected_weight = np.zeros(OUT)
    expected_weight[0::2, 0::2] = 1
    np.testing.assert_array_equal(weight, expected_weight)
    np.testing.assert_array_equal(warped[0::2, 0::2], IMG[:15, :22])
    holes = weight == 0
    assert holes.mean() > 0.7
    np.testing.assert_array_equal(warped[holes], np.broadcast_to(BORDER3, (holes.sum(), 3)))


def test_forward_bilinear_splat_of_a_half_pixel_translation():
    # Source column j lands on j + ½: half its weight on column j, half on j + 1.
    half = np.array([[1, 0, 0.5], [0, 1, 0], [0, 0, 1.0]])
    warped, weight = warp_forward(IMG, half, OUT, splat="bilinear", border=BORDER3)
    warped, weight = np.asarray(warped), np.asarray(weight)
    expected_weight = np.zeros(OUT)
    expected_weight[:24, 0] = expected_weight[:24, 37] = 0.5
    expected_weight[:24, 1:37] = 1
    np.testing.assert_array_equal(weight, expected_weight)
    np.testing.assert_allclose(warped[:24, 1:37], (IMG[:, :-1] + IMG[:, 1:]) / 2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(warped[:24, 0], IMG[:, 0], rtol=0, atol=1e-15)  # divided by its weight ½
    np.testing.assert_allclose(warped[:24, 37], IMG[:, 36], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(warped[:, 38:], np.broadcast_to(BORDER3, warped[:, 38:].shape))


# A projective dst_from_src that pushes part of the source off the output.
H_PUSH = np.array([[0.8, 0.1, 5.2], [-0.05, 0.9, -3.1], [0.003, 0.001, 1.0]])


def _targets(H, shape):
    """numpy float64 images `H q` of every source pixel q of a `(height, width)` image."""
    ys, xs = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float64)
    p = np.einsum("ij,jhw->ihw", H, np.stack([xs, ys, np.ones_like(xs)]))
    return np.moveaxis(p[:2] / p[2], 0, -1)


@pytest.mark.parametrize("splat", ["nearest", "bilinear"])
def test_forward_total_weight_counts_what_lands_inside(splat):
    warped, weight = warp_forward(IMG, H_PUSH, OUT, splat=splat, border=BORDER3)
    targets = _targets(H_PUSH, IMG.shape[:2])
    landed = reference_coverage(targets, OUT, splat)  # per source pixel: its weight inside the output
    assert 0.5 * IMG[..., 0].size < landed.sum() < IMG[..., 0].size  # some, not all, land inside
    np.testing.assert_allclose(np.sum(weight), landed.sum(), rtol=1e-12)
    if splat == "nearest":
        # Each pixel's splat is one output pixel: the count of pixels that landed.
        assert np.sum(weight) == np.count_nonzero(landed)
    assert np.all(np.isfinite(warped))


def test_forward_drops_what_lands_behind():
    warped, weight = warp_forward(IMG, -H_PUSH, OUT, splat="bilinear", border=BORDER3)
    np.testing.assert_array_equal(weight, 0)
    np.testing.assert_array_equal(warped, np.broadcast_to(BORDER3, warped.shape))


# --- Small cases: eager vs jit, vmap vs loop, gradients, dtypes ---------------

SMALL = np.random.default_rng(12).random((7, 11, 2))
SMALL_OUT = (5, 8)
# src_from_dst chosen so that every output pixel's preimage is at least
# 1e-3 px away from the integers (bilinear kinks) and the half-integers
# (nearest jumps), far more than a finite-difference step moves it; some
# preimages fall in the one-pixel margin.
SRC_FROM_DST = np.array([[0.93, 0.07, -0.69], [0.04, 0.89, -0.23], [0.004, -0.003, 1.0]])
H_SMALL = np.linalg.inv(SRC_FROM_DST)


def test_small_homography_is_off_the_filter_boundaries():
    xy, w = preimages(H_SMALL, SMALL_OUT)
    frac = xy - np.floor(xy)
    assert w.min() > 0 and np.minimum(frac, 1 - frac).min() > 1e-3 and np.abs(frac - 0.5).min() > 1e-3
    assert xy.min() < 0  # some taps on the border


def test_eager_matches_jit():
    backward = functools.partial(jaxtex.warp_backward, out_shape=SMALL_OUT, filter="bilinear", wrap="mirror",
                                 border=BORDER3[:2], return_mask=True)  # fmt: skip
    assert_eager_matches_jit(backward, SMALL, H_SMALL, rtol=0, atol=1e-13)
    forward = functools.partial(jaxtex.warp_forward, out_shape=SMALL_OUT, splat="bilinear",
                                border=BORDER3[:2])  # fmt: skip
    assert_eager_matches_jit(forward, SMALL, H_PUSH, rtol=0, atol=1e-13)


def test_warps_compile_once_per_shape_and_options():
    # warp_backward and warp_forward jit their own programs, static in the
    # output shape and the options' names and counts, traced in the arrays:
    # a new border or lod_bias value (string shorthand or spec alike) reuses
    # the program, a new max_anisotropy compiles another.
    def backward(filter="trilinear", **options):
        return jaxtex.warp_backward(SMALL, H_SMALL, SMALL_OUT, filter=filter, **options)

    def forward(border):
        return jaxtex.warp_forward(SMALL, H_PUSH_SMALL, list(SMALL_OUT), border=border)

    backward(border=0.25, lod_bias=0.0)
    backward("anisotropic", max_anisotropy=3, lod_bias=0.0)
    forward(0.25)
    with count_compiles() as compiled:
        backward(border=-1.0, lod_bias=0.5)
        backward(jaxtex.Trilinear(lod_bias=-0.75), border=2.0)
        backward("anisotropic", max_anisotropy=3, lod_bias=1.5, border=0.5)
        forward(2.0)
    assert compiled == []
    with count_compiles() as compiled:
        backward("anisotropic", max_anisotropy=2, lod_bias=1.5)
    assert len(compiled) >= 1


def test_vmap_matches_loop():
    rng = np.random.default_rng(13)
    images = rng.random((3,) + SMALL.shape)
    Hs = H_SMALL + rng.normal(scale=0.01, size=(3, 3, 3)) * [[1, 1, 10], [1, 1, 10], [0.01, 0.01, 0]]
    backward = jax.jit(functools.partial(jaxtex.warp_backward, out_shape=SMALL_OUT, filter="bilinear",
                                         return_mask=True))  # fmt: skip
    assert_vmap_matches_loop(backward, images, Hs, rtol=0, atol=1e-13)
    forward = jax.jit(functools.partial(jaxtex.warp_forward, out_shape=SMALL_OUT, splat="bilinear"))
    assert_vmap_matches_loop(forward, images, Hs, rtol=0, atol=1e-13)


R_SMALL = np.random.default_rng(14).normal(size=SMALL_OUT + (2,))


# The filters' own derivatives are checked through `remap` (tests/test_sampling.py);
# what the warp adds, H → H⁻¹ → preimage → mask, is the same for every filter.
@pytest.mark.parametrize("filter", ["nearest", "bilinear"])
def test_warp_backward_gradients_match_finite_differences(filter):
    # With respect to the image and H (its 9 entries, through the inverse);
    # the border vector's gradient is checked through `remap`.
    @jax.jit
    def loss(image, H):
        out, mask = jaxtex.warp_backward(image, H, SMALL_OUT, filter=filter, border=0.3, return_mask=True)
        return jnp.sum(out * R_SMALL) + jnp.sum(mask * R_SMALL[..., 0])

    assert_grad_matches_fd(lambda image: loss(image, H_SMALL), SMALL, atol=1e-6)
    assert_grad_matches_fd(lambda H: loss(SMALL, H), H_SMALL, atol=1e-6)
    if filter == "bilinear":  # H moves the samples: the H part is not vacuous
        assert abs(loss(SMALL, H_SMALL + 1e-3) - loss(SMALL, H_SMALL)) > 1e-4


# Pushes SMALL mostly into SMALL_OUT, every target ≥ 5e-3 px off the splats' kinks.
H_PUSH_SMALL = np.array([[0.73, 0.11, 0.41], [-0.07, 0.79, -0.33], [0.0071, 0.0043, 1.0]])


@pytest.mark.parametrize("splat", ["nearest", "bilinear"])
def test_warp_forward_gradients_match_finite_differences(splat):
    targets = _targets(H_PUSH_SMALL, SMALL.shape[:2])
    frac = targets - np.floor(targets)
    assert np.minimum(frac, 1 - frac).min() > 1e-3 and np.abs(frac - 0.5).min() > 1e-3
    assert targets[..., 1].min() < -0.5  # some land outside

    @jax.jit
    def loss(image, H):
        warped, weight = jaxtex.warp_forward(image, H, SMALL_OUT, splat=splat, border=0.3)
        return jnp.sum(warped * R_SMALL) + jnp.sum(weight * R_SMALL[..., 0])

    assert_grad_matches_fd(lambda image: loss(image, H_PUSH_SMALL), SMALL, atol=1e-6)
    assert_grad_matches_fd(lambda H: loss(SMALL, H), H_PUSH_SMALL, atol=1e-6)
    if splat == "bilinear":  # the tent weights move with H: the H part is not vacuous
        assert abs(loss(SMALL, H_PUSH_SMALL + 1e-4) - loss(SMALL, H_PUSH_SMALL)) > 1e-5


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_dtype_in_is_dtype_out(dtype):
    # x64 is enabled for the whole process: float32 must still stay float32.
    image, H = SMALL.astype(dtype), H_SMALL.astype(dtype)
    bilinear = functools.partial(warp_backward, out_shape=SMALL_OUT, filter="bilinear", wrap="border",
                                 border=0.0, return_mask=True)  # fmt: skip
    out, mask = bilinear(image, H)
    assert_dtype((out, mask), dtype)
    assert_dtype(warp_forward(image, H, SMALL_OUT, splat="nearest", border=0.0), dtype)
    if dtype == np.float32:
        np.testing.assert_allclose(out, bilinear(SMALL, H_SMALL)[0], rtol=0, atol=1e-5)


# --- Bad input -----------------------------------------------------------------


@pytest.mark.parametrize("out_shape", [(5,), (5, 6, 1), (0, 6), (-1, 6), (5.0, 6), (True, 6), "ab", 5, None])
def test_bad_out_shape(out_shape):
    for warp in (jaxtex.warp_backward, jaxtex.warp_forward):
        with pytest.raises(ValueError, match=r"`out_shape` must be \(height, width\) of positive ints, got"):
            jax.eval_shape(lambda: warp(SMALL, H_SMALL, out_shape))


def test_numpy_integer_out_shape_is_accepted():
    shape = tuple(np.array([4, 9]))  # numpy int64s, e.g. from shape arithmetic
    # (traced, not compiled: the shapes are what is checked)
    out = jax.eval_shape(lambda im, H: jaxtex.warp_backward(im, H, shape), SMALL, H_SMALL)
    assert out.shape == (4, 9, 2)
    warped, weight = jax.eval_shape(lambda im, H: jaxtex.warp_forward(im, H, shape), SMALL, H_SMALL)
    assert warped.shape == (4, 9, 2) and weight.shape == (4, 9)


_BACKWARD_AND_FORWARD = {"backward": jaxtex.warp_backward, "forward": jaxtex.warp_forward}
# (error, message, arguments): structural mistakes raise while tracing, quoting what was expected.
BAD_INPUT = {
    "2-D image": (ValueError, r"\(height, width, channels\), got shape \(7, 11\).*`image\[\.\.\., None\]`",
                  (SMALL[..., 0], H_SMALL, SMALL_OUT), {}),
    "4-D image": (ValueError, r"`image` must have shape \(height, width, channels\)",
                  (SMALL[None], H_SMALL, SMALL_OUT), {}),
    "H (2, 3)": (ValueError, r"`H` must have shape \(3, 3\), got shape \(2, 3\)",
                 (SMALL, H_SMALL[:2], SMALL_OUT), {}),
    "H (1, 3, 3)": (ValueError, r"`H` must have shape \(3, 3\), got shape \(1, 3, 3\)",
                    (SMALL, H_SMALL[None], SMALL_OUT), {}),
    "uint8": (TypeError, r"`image`: expected floating-point arrays, got dtype uint8; convert first, e.g. "
             r"`jaxtex\.image_to_float\(image\)`",
              ((SMALL * 255).astype(np.uint8), H_SMALL, SMALL_OUT), {}),
    "float16": (TypeError, r"half precision \(float16\) is not supported",
                (SMALL.astype(np.float16), H_SMALL, SMALL_OUT), {}),
    "border (3,)": (ValueError, r"`border` must be a scalar or have shape \(2,\).*got shape \(3,\)",
                    (SMALL, H_SMALL, SMALL_OUT), {"border": BORDER3}),
}  # fmt: skip


@pytest.mark.parametrize("warp", _BACKWARD_AND_FORWARD)
@pytest.mark.parametrize("case", BAD_INPUT)
def test_bad_input_is_refused_with_a_clear_message(warp, case):
    error, match, args, kwargs = BAD_INPUT[case]
    with pytest.raises(error, match=match):
        jax.eval_shape(lambda: _BACKWARD_AND_FORWARD[warp](*args, **kwargs))  # traced, never run


def test_unknown_options_list_the_supported_ones():
    def trace(fn, **option):
        return jax.eval_shape(lambda: fn(SMALL, H_SMALL, SMALL_OUT, **option))

    # (warp_backward also takes the MIP filters, listed after these.)
    supported = r"supported: 'nearest', 'bilinear', 'bicubic',"
    with pytest.raises(ValueError, match=r"Unknown filter='cubic'; " + supported):
        trace(jaxtex.warp_backward, filter="cubic")
    wraps = r"supported: 'clamp', 'border', 'repeat', 'mirror'\."
    with pytest.raises(ValueError, match=r"Unknown wrap='wrap'; " + wraps):
        trace(jaxtex.warp_backward, wrap="wrap")
    with pytest.raises(ValueError, match=r"Unknown splat='bicubic'; supported: 'nearest', 'bilinear'\."):
        trace(jaxtex.warp_forward, splat="bicubic")


# --- Properties (values drawn, shapes fixed) -----------------------------------


@pytest.mark.parametrize("filter", FILTERS)
@given(tx=st.integers(-40, 40), ty=st.integers(-30, 30))
def test_integer_translation_is_exact(filter, tx, ty):
    # Backward and forward: output pixel (i, j) = source (i − ty, j − tx), border elsewhere.
    H = np.array([[1, 0, tx], [0, 1, ty], [0, 0, 1.0]])
    expected = np.full(OUT + (3,), CVAL)
    rows, cols = np.arange(OUT[0]) - ty, np.arange(OUT[1]) - tx
    r_ok, c_ok = (rows >= 0) & (rows < 24), (cols >= 0) & (cols < 37)
    expected[np.ix_(r_ok, c_ok)] = IMG[np.ix_(rows[r_ok], cols[c_ok])]
    out = warp_backward(IMG, H, OUT, filter=filter, wrap="border", border=CVAL, return_mask=True)[0]
    np.testing.assert_array_equal(out, expected)
    if filter != "bicubic":
        warped, weight = warp_forward(IMG, H, OUT, splat=filter, border=BORDER3)
        np.testing.assert_array_equal(np.asarray(warped)[np.ix_(r_ok, c_ok)], expected[np.ix_(r_ok, c_ok)])
        assert np.sum(weight) == r_ok.sum() * c_ok.sum()


@given(log_s=st.floats(-6, 6))
def test_positive_scale_does_not_change_the_warp(log_s):
    # A homography is defined up to a positive factor (a negative one flips it: see above).
    s = 10.0**log_s
    ref = warp_backward(IMG, H_CROSS, OUT, filter="bicubic", wrap="mirror", border=CVAL, return_mask=True)
    out = warp_backward(IMG, s * H_CROSS, OUT, filter="bicubic", wrap="mirror", border=CVAL, return_mask=True)
    np.testing.assert_allclose(out[0], ref[0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(out[1], ref[1], rtol=0, atol=1e-10)
