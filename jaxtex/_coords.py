"""The one place where texture space (uv) and pixel space (x, y) meet.

Pixel space: `(x, y)` = (column, row); pixel (row i, column j) is centred at
`(j, i)` — OpenCV's and scikit-image's convention. Texture space: `uv ∈ [0, 1]²`,
uv (0, 0) the outer corner of texel (0, 0), texel (i, j) centred at
`((j + ½)/W, (i + ½)/H)`, v growing with the row — OpenGL's convention. So

    x = u·W − ½,   y = v·H − ½.

`to_pixel` and `to_uv` are that conversion along one axis, for any arrays
(or numpy arrays, or scalars) and a size n that may be traced (a MIP level's
size per point); `uv_to_pixel` and `pixel_to_uv` apply them to `(..., 2)` points.
"""

import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ._checks import check_shape


def to_pixel(u, n):
    """Pixel coordinate x = u·n − ½ of texture coordinate u along an axis of n texels."""
    return u * n - 0.5


def to_uv(x, n):
    """Texture coordinate u = (x + ½)/n of pixel coordinate x along an axis of n texels."""
    return (x + 0.5) / n


def _check(name, points, shape):
    points = jnp.asarray(points)
    check_shape(name, points, (2,), leading=True)
    if len(shape) != 2 or not all(isinstance(n, int) and n > 0 for n in shape):
        raise ValueError(f"`shape` must be (height, width), two positive ints, got {shape!r}.")
    return points


def uv_to_pixel(uv: Float[ArrayLike, "*batch 2"], shape: tuple[int, int]) -> Float[Array, "*batch 2"]:
    """Texture coordinates → pixel coordinates of a `(height, width)` image: `x = u·W − ½, y = v·H − ½`."""
    uv = _check("uv", uv, shape)
    height, width = shape
    return jnp.stack([to_pixel(uv[..., 0], width), to_pixel(uv[..., 1], height)], axis=-1)


def pixel_to_uv(xy: Float[ArrayLike, "*batch 2"], shape: tuple[int, int]) -> Float[Array, "*batch 2"]:
    """Pixel coordinates → texture coordinates of a `(height, width)` image: u = (x + ½)/W, v = (y + ½)/H."""
    xy = _check("xy", xy, shape)
    height, width = shape
    return jnp.stack([to_uv(xy[..., 0], width), to_uv(xy[..., 1], height)], axis=-1)
