"""Image conversions where images cross into jaxtex: integer ↔ float, grey, channel order.

jaxtex's images are floating-point and channels-last `(H, W, C)`, a grey
image `(H, W, 1)`. Images from files, OpenCV, PIL or PyTorch come as
uint8/uint16, as `(H, W)`, or channels-first `(C, H, W)`; these functions
convert both ways. Each takes any leading (batch) axes, is one `jax.numpy`
expression (so it works under `jax.jit` and `jax.vmap`), and leaves values
alone apart from the integer ↔ float scaling.
"""

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float, Integer, Shaped

# the integer dtypes of images and the largest value of each, which stands for 1.0
INTEGER_DTYPES = {np.dtype(np.uint8): 255, np.dtype(np.uint16): 65535}


def _integer_dtype(name, dtype):
    dtype = np.dtype(dtype)
    if dtype not in INTEGER_DTYPES:
        raise TypeError(f"`{name}` must be uint8 or uint16, got {dtype}.")
    return dtype


def _check_rank(name, image, rank, what):
    if image.ndim < rank:
        raise ValueError(f"`{name}` must have shape {what}, got shape {image.shape}.")


def image_to_float(
    image: Integer[ArrayLike, "*batch H W C"], *, dtype: jnp.dtype = jnp.float32
) -> Float[Array, "*batch H W C"]:
    """A uint8 or uint16 image as floats in [0, 1]: x = q / (2ᵇ − 1).

    Computed in `dtype` (to within one rounding: XLA may multiply by the
    reciprocal); q = 0 → 0.0 and q = 2ᵇ − 1 (255 or 65535) → 1.0 exactly; no
    other offset (the convention of scikit-image's `img_as_float` and
    of PIL/torchvision's `to_tensor`). `image_to_uint(image_to_float(q))`
    returns q exactly, for every q, in float32 and float64. Values are not
    linearized: for sRGB-encoded files use `jaxtex.srgb_to_linear` after.
    Any shape (the scaling is elementwise).

    **Arguments:**
    - `image`: uint8 or uint16 array.
    - `dtype`: the floating dtype of the result (default float32).

    **Returns:** the image in `dtype`, values in [0, 1].
    """
    image = jnp.asarray(image)
    scale = INTEGER_DTYPES[_integer_dtype("image", image.dtype)]
    dtype = np.dtype(dtype)
    if not np.issubdtype(dtype, np.floating) or dtype.itemsize < 4:
        raise TypeError(f"`dtype` must be float32 or float64, got {dtype}.")
    return image.astype(dtype) / jnp.asarray(scale, dtype)


def image_to_uint(
    image: Float[ArrayLike, "*batch H W C"], *, dtype: jnp.dtype = jnp.uint8
) -> Integer[Array, "*batch H W C"]:
    """A float image in [0, 1] as uint8 or uint16: q = round(clip(x, 0, 1) · (2ᵇ − 1)).

    `round` is to the nearest integer, halves to even (`jnp.round`), after
    clipping to [0, 1]; NaN gives 0. The inverse of `image_to_float` on its
    values: every q survives the round trip. Not differentiable (the output
    is integer). Any shape.

    **Arguments:**
    - `image`: floating-point array.
    - `dtype`: `jnp.uint8` (default) or `jnp.uint16`.

    **Returns:** the image in `dtype`.
    """
    image = jnp.asarray(image)
    if not jnp.issubdtype(image.dtype, jnp.floating):
        raise TypeError(f"`image` must be floating-point, got {image.dtype}; it is integer already.")
    dtype = _integer_dtype("dtype", dtype)
    scale = INTEGER_DTYPES[dtype]
    x = jnp.clip(jnp.nan_to_num(image, nan=0.0), 0, 1)
    return jnp.round(x * scale).astype(dtype)


def add_channel_axis(image: Shaped[ArrayLike, "*batch H W"]) -> Shaped[Array, "*batch H W 1"]:
    """A grey `(..., H, W)` image as jaxtex's `(..., H, W, 1)`: `image[..., None]`.

    Every axis counts as image or batch: a `(B, H, W)` stack of grey images
    becomes `(B, H, W, 1)`. The inverse is `squeeze_channel_axis`.
    """
    image = jnp.asarray(image)
    _check_rank("image", image, 2, "(..., H, W)")
    return image[..., None]


def squeeze_channel_axis(image: Shaped[ArrayLike, "*batch H W 1"]) -> Shaped[Array, "*batch H W"]:
    """A one-channel `(..., H, W, 1)` image as `(..., H, W)`; the inverse of `add_channel_axis`."""
    image = jnp.asarray(image)
    _check_rank("image", image, 3, "(..., H, W, 1)")
    if image.shape[-1] != 1:
        raise ValueError(f"`image` must have one channel, shape (..., H, W, 1), got shape {image.shape}.")
    return image[..., 0]


def channels_last(image: Shaped[ArrayLike, "*batch C H W"]) -> Shaped[Array, "*batch H W C"]:
    """A channels-first `(..., C, H, W)` image (PyTorch, kornia) as jaxtex's `(..., H, W, C)`.

    `jnp.moveaxis(image, -3, -1)`; the inverse is `channels_first`.
    """
    image = jnp.asarray(image)
    _check_rank("image", image, 3, "(..., C, H, W)")
    return jnp.moveaxis(image, -3, -1)


def channels_first(image: Shaped[ArrayLike, "*batch H W C"]) -> Shaped[Array, "*batch C H W"]:
    """A channels-last `(..., H, W, C)` image as `(..., C, H, W)`: `jnp.moveaxis(image, -1, -3)`."""
    image = jnp.asarray(image)
    _check_rank("image", image, 3, "(..., H, W, C)")
    return jnp.moveaxis(image, -1, -3)
