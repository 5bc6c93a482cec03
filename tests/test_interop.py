"""Conversions to and from kornia, OpenCV and scikit-image, each checked against the peer.

For each peer the same homography goes both ways: the matrices agree with the
peer's own conversion (kornia's `normalize_homography`), the same points are
mapped to the same places, and the same warp gives the same image as
`jaxtex.warp_backward` (bilinear, zero border), away from the image edges
where the peers' border rules differ from jaxtex's.
"""

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import skimage
import torch
from helpers import assert_dtype, assert_eager_matches_jit, assert_grads_match_fd, assert_vmap_matches_loop
from kornia.geometry.conversions import denormalize_homography, normalize_homography
from kornia.geometry.transform import homography_warp

import jaxtex

SRC_SHAPE, DST_SHAPE = (20, 28), (18, 24)  # (height, width), H ≠ W
H = np.array([[0.9, 0.12, 2.0], [-0.08, 1.05, 1.5], [0.002, -0.001, 1.0]])  # dst_from_src
RNG = np.random.default_rng(0)
POINTS = RNG.uniform(0, 20, size=(16, 2))
# A smooth image, so that bilinear interpolation differences are those of the coordinates.
yy, xx = np.mgrid[0 : SRC_SHAPE[0], 0 : SRC_SHAPE[1]]
IMAGE = np.stack([np.sin(0.3 * xx) + np.cos(0.2 * yy), 0.05 * xx * yy / 10], axis=-1)

warp = jax.jit(jaxtex.warp_backward, static_argnums=2)
JAXTEX_WARP = np.asarray(warp(IMAGE, H, DST_SHAPE))


def interior(shape=DST_SHAPE, src_shape=SRC_SHAPE, margin=1.0):
    """Destination pixels whose source point lies at least `margin` inside the source's pixel centres."""
    y, x = np.mgrid[0 : shape[0], 0 : shape[1]]
    p = np.asarray(jaxtex.apply_homography(jaxtex.invert_homography(H), np.stack([x, y], -1).astype(float)))
    inside = (p[..., 0] >= margin) & (p[..., 0] <= src_shape[1] - 1 - margin)
    inside &= (p[..., 1] >= margin) & (p[..., 1] <= src_shape[0] - 1 - margin)
    assert inside.mean() > 0.4  # the comparison has pixels to compare
    return inside


# --- kornia ---------------------------------------------------------------------


@pytest.mark.parametrize("align_corners", [True, False])
@pytest.mark.parametrize("src_shape, dst_shape", [(SRC_SHAPE, DST_SHAPE), ((1, 5), (4, 1))])
def test_kornia_normalized_is_kornias_normalize_homography(src_shape, dst_shape, align_corners):
    shapes = dict(src_shape=src_shape, dst_shape=dst_shape, align_corners=align_corners)
    ours = jaxtex.to_kornia_normalized(H, **shapes)
    theirs = normalize_homography(torch.tensor(H)[None], src_shape, dst_shape, align_corners=align_corners)[0]
    np.testing.assert_allclose(ours, theirs.numpy(), rtol=1e-12, atol=1e-12)
    back = jaxtex.from_kornia_normalized(ours, **shapes)
    np.testing.assert_allclose(back, H, rtol=1e-12, atol=1e-12)
    kornia_back = denormalize_homography(theirs[None], src_shape, dst_shape, align_corners=align_corners)[0]
    np.testing.assert_allclose(back, kornia_back.numpy(), rtol=1e-10, atol=1e-12)


def test_kornia_homography_warp_with_the_normalized_matrix_is_jaxtexs_warp():
    # homography_warp takes the normalized src_from_dst.
    src_from_dst = jaxtex.invert_homography(H)
    normalized = jaxtex.to_kornia_normalized(src_from_dst, src_shape=DST_SHAPE, dst_shape=SRC_SHAPE)
    image = torch.tensor(IMAGE).permute(2, 0, 1)[None]  # (1, C, H, W)
    out = homography_warp(image, torch.tensor(np.asarray(normalized))[None], DST_SHAPE, align_corners=True)
    out = out[0].permute(1, 2, 0).numpy()
    inside = interior()
    np.testing.assert_allclose(out[inside], JAXTEX_WARP[inside], rtol=0, atol=1e-9)


# --- OpenCV ---------------------------------------------------------------------


def test_opencv_dsize_is_width_height():
    assert jaxtex.opencv_dsize(DST_SHAPE) == (24, 18)
    assert jaxtex.shape_from_opencv_dsize((24, 18)) == DST_SHAPE


@pytest.mark.parametrize("inverse_map", [False, True])
def test_opencv_warp_perspective_is_jaxtexs_warp(inverse_map):
    M = np.asarray(jaxtex.to_opencv_warp(H, inverse_map=inverse_map))
    flags = cv2.INTER_LINEAR | (cv2.WARP_INVERSE_MAP if inverse_map else 0)
    # OpenCV rounds the source coordinates to 1/32 px (INTER_BITS = 5) before interpolating.
    # So the image is the source coordinates themselves (x, y), which bilinear reproduces
    # exactly: the warp returns where each destination pixel sampled, to within 1/32 px;
    # a mistake of convention (half a pixel, x/y swapped, H the wrong way) is far larger.
    coordinates = np.stack([xx, yy], axis=-1).astype(np.float64)
    out = cv2.warpPerspective(coordinates, M, jaxtex.opencv_dsize(DST_SHAPE), flags=flags,
                              borderMode=cv2.BORDER_CONSTANT, borderValue=0)  # fmt: skip
    inside = interior()
    ours = np.asarray(warp(coordinates, H, DST_SHAPE))
    np.testing.assert_allclose(out[inside], ours[inside], rtol=0, atol=1 / 32)
    y, x = np.mgrid[0 : DST_SHAPE[0], 0 : DST_SHAPE[1]]
    sampled = jaxtex.apply_homography(jaxtex.invert_homography(H), np.stack([x, y], -1).astype(float))
    np.testing.assert_allclose(ours[inside], np.asarray(sampled)[inside], atol=1e-9)
    np.testing.assert_allclose(jaxtex.from_opencv_warp(M, inverse_map=inverse_map), H, rtol=1e-12, atol=1e-12)
    # The same points mapped: perspectiveTransform takes M as dst_from_src, without the flag.
    dst_from_src = H if not inverse_map else np.linalg.inv(M)
    mapped = cv2.perspectiveTransform(POINTS[None], dst_from_src)[0]
    np.testing.assert_allclose(jaxtex.apply_homography(H, POINTS), mapped, rtol=1e-12, atol=1e-9)


# --- scikit-image ---------------------------------------------------------------


def test_skimage_projective_transform_is_jaxtexs_h():
    transform = skimage.transform.ProjectiveTransform(matrix=H)
    np.testing.assert_allclose(transform(POINTS), jaxtex.apply_homography(H, POINTS), rtol=1e-12, atol=1e-9)
    inverse = skimage.transform.ProjectiveTransform(matrix=np.asarray(jaxtex.to_skimage_warp(H)))
    expected = transform.inverse.params
    np.testing.assert_allclose(inverse.params / inverse.params[2, 2], expected / expected[2, 2], atol=1e-12)
    out = skimage.transform.warp(IMAGE, inverse, output_shape=DST_SHAPE, order=1, mode="constant", cval=0)
    inside = interior()
    np.testing.assert_allclose(out[inside], JAXTEX_WARP[inside], rtol=0, atol=1e-9)


# --- the conversions themselves: jit, vmap, gradients, bad input ---------------


def everything(H):
    return (
        jaxtex.to_kornia_normalized(H, src_shape=SRC_SHAPE, dst_shape=DST_SHAPE),
        jaxtex.from_kornia_normalized(H, src_shape=SRC_SHAPE, dst_shape=DST_SHAPE, align_corners=False),
        jaxtex.to_opencv_warp(H, inverse_map=True),
        jaxtex.from_opencv_warp(H),
        jaxtex.to_skimage_warp(H),
    )


def test_eager_jit_vmap_and_gradients():
    jitted = jax.jit(everything)
    assert_eager_matches_jit(jitted, H, rtol=1e-12, atol=1e-12)
    assert_vmap_matches_loop(jitted, np.stack([H, H + 0.01]), rtol=1e-12, atol=1e-12)
    weights = RNG.normal(size=(5, 3, 3))

    def loss(H):
        return sum(jnp.sum(w * m) for w, m in zip(weights, everything(H)))

    assert_dtype(jitted(H.astype(np.float32)), np.float32)  # float32 stays float32 under x64
    assert_grads_match_fd(jax.jit(loss), H, grad=jax.jit(jax.grad(loss, argnums=(0,))), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: jaxtex.to_opencv_warp(np.eye(2)), r"`H` must have shape \(3, 3\)"),
        (lambda: jaxtex.opencv_dsize((4, 0)), r"`shape` must be a positive int, got 0"),
        (lambda: jaxtex.shape_from_opencv_dsize((4,)), r"`dsize` must be a pair of positive ints"),
        (lambda: jaxtex.to_kornia_normalized(H, src_shape=(4, 5, 3), dst_shape=(4, 5)), r"`src_shape`"),
        (lambda: jaxtex.from_kornia_normalized(H, src_shape=(4, 5), dst_shape=(4.0, 5)), r"`dst_shape`"),
    ],
)
def test_bad_input_names_the_argument(call, message):
    with pytest.raises(ValueError, match=message):
        call()
