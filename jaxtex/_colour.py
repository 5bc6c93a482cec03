"""sRGB ↔ linear conversion (IEC 61966-2-1).

Filtering — interpolation, MIP levels, EWA, supersampling — is linear in the
values it is given. Photographs and most 8-bit textures are sRGB-encoded;
averaging encoded values is not averaging light: the mean of black and white
encoded values is 0.5, which decodes to 21% of white's intensity, so
filtering sRGB values directly darkens edges and fine detail. Decode with
`srgb_to_linear`, filter, and encode the result with `linear_to_srgb`.
"""

import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ._checks import float_dtype

# The two segments of the sRGB transfer function meet at these values
# (IEC 61966-2-1): encoded 0.04045 is linear 0.04045 / 12.92 = 0.0031308.
SRGB_LINEAR_SEGMENT_BELOW = 0.04045  # encoded
LINEAR_SEGMENT_BELOW = 0.0031308  # linear


def srgb_to_linear(srgb: Float[ArrayLike, "*shape"]) -> Float[Array, "*shape"]:
    """Decode sRGB values in [0, 1] to linear intensity.

    `c ≤ 0.04045: c / 12.92`, otherwise `((c + 0.055) / 1.055)^2.4`.
    Values below 0 follow the linear segment (finite, with finite gradients).
    """
    c = jnp.asarray(srgb)
    float_dtype(srgb=c)
    curved = c > SRGB_LINEAR_SEGMENT_BELOW
    base = jnp.where(curved, (c + 0.055) / 1.055, 1.0)
    return jnp.where(curved, base**2.4, c / 12.92)


def linear_to_srgb(linear: Float[ArrayLike, "*shape"]) -> Float[Array, "*shape"]:
    """Encode linear intensity in [0, 1] as sRGB.

    `l ≤ 0.0031308: 12.92 l`, otherwise `1.055 l^(1/2.4) − 0.055`. The
    double-`where` keeps the gradient finite at and below 0, where the power
    has an infinite slope.
    """
    x = jnp.asarray(linear)
    float_dtype(linear=x)
    curved = x > LINEAR_SEGMENT_BELOW
    base = jnp.where(curved, x, 1.0)
    return jnp.where(curved, 1.055 * base ** (1 / 2.4) - 0.055, 12.92 * x)
