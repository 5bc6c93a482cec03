"""Homographies and sizes in the conventions of kornia, OpenCV and scikit-image.

jaxtex's H is `dst_from_src` on pixel coordinates (x, y) = (column, row) with
pixel centres on the integers, and shapes are `(height, width)`. The peers:

- OpenCV, `cv2.warpPerspective(src, M, dsize)`: M = H (dst_from_src), or
  H⁻¹ with `flags=cv2.WARP_INVERSE_MAP`; `dsize = (width, height)`.
  `to_opencv_warp`, `from_opencv_warp`, `opencv_dsize`, `shape_from_opencv_dsize`.
- scikit-image, `ProjectiveTransform(matrix=M)`: M = H as it is, same (x, y)
  order and pixel centres; `output_shape = (height, width)`. Its
  `transform.warp` takes the inverse map: `to_skimage_warp`.
- kornia, `normalize_homography(H, dsize_src, dsize_dst)`: H on coordinates
  normalized to [−1, 1] (`align_corners`); `dsize = (height, width)`.
  `to_kornia_normalized`, `from_kornia_normalized`.

Matrices and sizes only: nothing here imports torch, cv2 or skimage. Each
conversion is tested against its peer in `tests/test_interop.py`.
"""

import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ._checks import as_shaped, check_positive_int, float_dtype
from ._projective import invert_homography


def _homography(name, H):
    H = as_shaped(name, H, (3, 3))
    return H.astype(float_dtype(**{name: H}))


def _shape(name, shape):
    """Two positive ints, or a `ValueError` naming `name`."""
    if not isinstance(shape, (tuple, list)) or len(shape) != 2:
        raise ValueError(f"`{name}` must be a pair of positive ints, got {shape!r}.")
    first, second = (check_positive_int(name, n) for n in shape)
    return first, second


def opencv_dsize(shape: tuple[int, int]) -> tuple[int, int]:
    """OpenCV's `dsize = (width, height)` of a jaxtex `shape = (height, width)`."""
    height, width = _shape("shape", shape)
    return width, height


def shape_from_opencv_dsize(dsize: tuple[int, int]) -> tuple[int, int]:
    """A jaxtex `(height, width)` from OpenCV's `dsize = (width, height)`."""
    width, height = _shape("dsize", dsize)
    return height, width


def to_opencv_warp(H: Float[ArrayLike, "3 3"], *, inverse_map: bool = False) -> Float[Array, "3 3"]:
    """The matrix `cv2.warpPerspective` takes for the warp `jaxtex.warp_backward(image, H, …)`.

    `cv2.warpPerspective(src, M, dsize)` sets dst(p) = src(M⁻¹ p), the same
    backward warp as jaxtex's with M = H = `dst_from_src`: the matrix passes
    unchanged. With `flags=cv2.WARP_INVERSE_MAP` OpenCV reads M as
    `src_from_dst`, dst(p) = src(M p): then M = H⁻¹ (`inverse_map=True`;
    `jaxtex.invert_homography`: oriented, scaled so that M[2, 2] = ±1). The
    size is `opencv_dsize(out_shape)`. (OpenCV rounds the source coordinates
    to 1/32 px, `INTER_BITS`; jaxtex does not.)
    """
    H = _homography("H", H)
    return invert_homography(H) if inverse_map else H


def from_opencv_warp(M: Float[ArrayLike, "3 3"], *, inverse_map: bool = False) -> Float[Array, "3 3"]:
    """jaxtex's `dst_from_src` from the M of `cv2.warpPerspective`; the inverse of `to_opencv_warp`.

    `inverse_map=True` for an M given with `flags=cv2.WARP_INVERSE_MAP` (then H = M⁻¹).
    """
    M = _homography("M", M)
    return invert_homography(M) if inverse_map else M


def to_skimage_warp(H: Float[ArrayLike, "3 3"]) -> Float[Array, "3 3"]:
    """The matrix of the inverse map `skimage.transform.warp` takes for jaxtex's warp through H.

    `skimage.transform.ProjectiveTransform(matrix=H)` is jaxtex's H as it is
    (its `params`: (x, y) = (column, row), pixel centres on the integers,
    dst_from_src). `skimage.transform.warp(image, inverse_map, output_shape)`
    takes the map from output to input coordinates, `src_from_dst = H⁻¹`:
    `warp(image, ProjectiveTransform(matrix=to_skimage_warp(H)), output_shape=out_shape)`
    (or `ProjectiveTransform(matrix=H).inverse`) is `jaxtex.warp_backward(image, H, out_shape)`.
    """
    return invert_homography(_homography("H", H))


def _axis_normalization(n, align_corners):
    """(scale, shift) of one axis of n pixels: kornia's `normal_transform_pixel`."""
    if not align_corners:
        return 2 / n, (1 - n) / n  # pixel edges at ±1
    if n == 1:
        return 1.0, 0.0  # kornia's rule: a single pixel centre maps to 0, the matrix stays invertible
    return 2 / (n - 1), -1.0  # pixel centres 0 and n − 1 at ±1


def _normalization(name, shape, align_corners, dtype):
    """`norm_from_pixel` of a `(height, width)` image: x ↦ s_x x + t_x, y ↦ s_y y + t_y."""
    height, width = _shape(name, shape)
    (sx, tx), (sy, ty) = (_axis_normalization(n, align_corners) for n in (width, height))
    return jnp.array([[sx, 0, tx], [0, sy, ty], [0, 0, 1]], dtype)


def _denormalization(name, shape, align_corners, dtype):
    """`pixel_from_norm`, the inverse of `_normalization`, written out."""
    height, width = _shape(name, shape)
    (sx, tx), (sy, ty) = (_axis_normalization(n, align_corners) for n in (width, height))
    return jnp.array([[1 / sx, 0, -tx / sx], [0, 1 / sy, -ty / sy], [0, 0, 1]], dtype)


def to_kornia_normalized(
    H: Float[ArrayLike, "3 3"],
    *,
    src_shape: tuple[int, int],
    dst_shape: tuple[int, int],
    align_corners: bool = True,
) -> Float[Array, "3 3"]:
    """kornia's normalized homography of jaxtex's pixel H: `N_dst H N_src⁻¹`.

    kornia's `normalize_homography(H, dsize_src, dsize_dst, align_corners)`
    maps pixel coordinates to [−1, 1]: with `align_corners=True` (kornia's
    default) the outer pixel *centres* go to ±1,
    N = [[2/(W − 1), 0, −1], [0, 2/(H − 1), −1], [0, 0, 1]] for a `(H, W)`
    image (an axis of one pixel: scale 1, shift 0, as kornia does); with
    `align_corners=False` the outer pixel *edges* go to ±1, x ↦ (2x + 1)/W − 1.
    Its sizes are `(height, width)`, as jaxtex's. kornia's
    `homography_warp(image, src_homo_dst, dsize)` takes the normalized
    `src_from_dst`: `to_kornia_normalized(invert_homography(H), src_shape=out_shape,
    dst_shape=image_shape)`.

    **Arguments:**
    - `H`: `(3, 3)` jaxtex `dst_from_src` in pixels.
    - `src_shape`, `dst_shape`: `(height, width)` of the source and the destination.
    - `align_corners`: kornia's option of the same name.
    """
    H = _homography("H", H)
    dst = _normalization("dst_shape", dst_shape, align_corners, H.dtype)
    return dst @ H @ _denormalization("src_shape", src_shape, align_corners, H.dtype)


def from_kornia_normalized(
    H_normalized: Float[ArrayLike, "3 3"],
    *,
    src_shape: tuple[int, int],
    dst_shape: tuple[int, int],
    align_corners: bool = True,
) -> Float[Array, "3 3"]:
    """jaxtex's pixel H from kornia's normalized one: `N_dst⁻¹ H_normalized N_src`.

    The inverse of `to_kornia_normalized` and kornia's `denormalize_homography`
    (same arguments, sizes `(height, width)`).
    """
    H_normalized = _homography("H_normalized", H_normalized)
    dst = _denormalization("dst_shape", dst_shape, align_corners, H_normalized.dtype)
    return dst @ H_normalized @ _normalization("src_shape", src_shape, align_corners, H_normalized.dtype)
