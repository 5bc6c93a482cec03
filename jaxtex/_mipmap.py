"""MIP pyramids: `MipMap`, its packed layout, and `build_mipmap`.

The pyramid is stored as one packed buffer of texels with static per-level
offsets, so a lookup at a per-pixel level is one gather per tap whatever the
level — no evaluation of every level for every pixel (`jaxtex._levels`
addresses a level in it; `jaxtex.sample_mipmap` filters with it).
"""

import functools
import math
from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._checks import check_option, float_dtype
from ._cotangent import IMAGE_GRADIENTS
from ._footprint import num_levels_for
from ._sampling import check_image


class MipMap(eqx.Module):
    """A texture pyramid, level 0 the finest, packed in one buffer.

    Each level is stored row by row. With one channel, every row is then
    followed by one *apron* texel, a copy of its first: with w =
    `shapes[l][1]` and a = `apron` (1 with one channel, else 0),
    `buffer[offsets[l] + i * (w + a) + j]` is texel (i, j) of level l for
    j < w, and texel (i, 0) for j = w. With the apron a row's two bilinear
    taps are one contiguous pair for every wrap (`repeat`'s seam pair
    (w − 1, 0) included), which one-channel lookups fetch by one gather
    (`jaxtex._levels.Level.bilinear`). Several channels have no apron: they
    are gathered a tap at a time (docs/performance.md, "Texel pairs"). Build one
    with `jaxtex.build_mipmap`, or from levels of your own with
    `MipMap.from_levels`; both keep the apron equal to column 0.

    `image_gradient` is how reverse mode forms the gradient with respect to
    the texels (`buffer`, and so the texture): `"scatter"`, one scatter-add
    of every tap; `"sorted"`, the taps sorted by texel and summed by runs,
    scattered at unique indices — safe from the GPU's contended float
    scatter-add, where the coarse levels' texels are tapped by many pixels;
    `"auto"` (the default), `"scatter"` on CPU and `"sorted"` elsewhere
    (docs/performance.md, "The image gradient"). Values are the same.
    """

    buffer: Float[Array, "texels C"]
    shapes: tuple[tuple[int, int], ...] = eqx.field(static=True)
    offsets: tuple[int, ...] = eqx.field(static=True)
    image_gradient: str = eqx.field(static=True, default="auto")

    def __check_init__(self):
        check_option("image_gradient", self.image_gradient, IMAGE_GRADIENTS)

    @staticmethod
    def from_levels(levels: Sequence[Float[ArrayLike, "h w C"]]) -> "MipMap":
        """Pack a pyramid given as a sequence of `(h, w, C)` levels, finest first."""
        levels = [check_image(f"levels[{k}]", level) for k, level in enumerate(levels)]
        if not levels:
            raise ValueError("a MipMap needs at least one level, got none.")
        channels = levels[0].shape[2]
        for k, level in enumerate(levels):
            if level.shape[2] != channels:
                raise ValueError(
                    f"levels[{k}] has {level.shape[2]} channels, expected {channels} like levels[0]."
                )
        dtype = float_dtype(**{f"levels[{k}]": level for k, level in enumerate(levels)})
        shapes = tuple((int(level.shape[0]), int(level.shape[1])) for level in levels)
        buffer = jnp.concatenate([_with_apron(level.astype(dtype)) for level in levels])
        return MipMap(buffer, shapes, _offsets(shapes, _apron(channels)))

    def astype(self, dtype) -> "MipMap":
        """The same pyramid with its texels in `dtype`."""
        return MipMap(self.buffer.astype(dtype), self.shapes, self.offsets, self.image_gradient)

    def with_image_gradient(self, image_gradient: str) -> "MipMap":
        """The same pyramid, its gradient formed as `image_gradient` says (see the class)."""
        return MipMap(self.buffer, self.shapes, self.offsets, image_gradient)

    @property
    def num_levels(self) -> int:
        return len(self.shapes)

    @property
    def channels(self) -> int:
        return self.buffer.shape[1]

    @property
    def apron(self) -> int:
        """Texels stored after each row: 1 (a copy of its first) with one channel, else 0."""
        return _apron(self.channels)

    def level(self, k: int) -> Float[Array, "h w C"]:
        """Level `k` (static) as an `(h, w, C)` image."""
        return _without_apron(self.buffer, self.shapes[k], self.offsets[k])


def _apron(channels):
    return 1 if channels == 1 else 0


def _offsets(shapes, apron):
    """Each level's first texel in the buffer: the levels before it, h (w + apron) texels each."""
    return tuple(int(o) for o in np.cumsum([0] + [h * (w + apron) for h, w in shapes[:-1]]))


def _with_apron(level):
    """An `(h, w, C)` level as the buffer's rows: each image row, then its apron (`MipMap`)."""
    if _apron(level.shape[2]):
        level = jnp.concatenate([level, level[:, :1]], axis=1)
    return level.reshape(-1, level.shape[2])


def _without_apron(buffer, shape, offset):
    """The `(h, w, C)` level at `offset` of a buffer, its aprons dropped."""
    (h, w), channels = shape, buffer.shape[1]
    row = w + _apron(channels)
    return buffer[offset : offset + h * row].reshape(h, row, channels)[:, :w]


def _area_weights(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Static taps of the area-weighted box from n samples to ⌊n/2⌋ (n odd).

    Output k covers [k r, (k + 1) r] of the input, r = n / ⌊n/2⌋; each input
    sample i covers [i, i + 1] and weighs its overlap / r. The weights of one
    output sum to 1 and all outputs cover equal areas, so the mean is exact.
    """
    m = n // 2
    r = n / m
    taps = math.ceil(r) + 1
    index = np.zeros((m, taps), np.int32)
    weight = np.zeros((m, taps))
    for k in range(m):
        lo, hi = k * r, (k + 1) * r
        for t, i in enumerate(range(math.floor(lo), min(math.ceil(hi), n))):
            index[k, t] = i
            weight[k, t] = (min(hi, i + 1) - max(lo, i)) / r
    return index, weight


def _halve(x: Array, axis: int) -> Array:
    """Box-filter one axis from n to max(1, ⌊n/2⌋) samples, preserving the mean."""
    n = x.shape[axis]
    if n == 1:
        return x
    if n % 2 == 0:
        # The 2-tap box as the mean of two strided slices (docs/performance.md, "Halving by strided slices").
        even = jax.lax.slice_in_dim(x, 0, n, 2, axis)
        odd = jax.lax.slice_in_dim(x, 1, n, 2, axis)
        return (even + odd) / 2
    x = jnp.moveaxis(x, axis, 0)
    index, weight = _area_weights(n)
    out = sum(
        jnp.asarray(weight[:, t], x.dtype).reshape((-1,) + (1,) * (x.ndim - 1)) * x[index[:, t]]
        for t in range(index.shape[1])
    )
    return jnp.moveaxis(out, 0, axis)


# Jitted as one program (docs/performance.md, "Jitted programs").
@functools.partial(jax.jit, static_argnames="levels")
def build_mipmap(texture: Float[ArrayLike, "H W C"], *, levels: int | None = None) -> MipMap:
    """Build the MIP pyramid of a texture of any size, level 0 the texture itself.

    Each level halves each side (⌊n/2⌋, at least 1) down to 1×1. Even sides
    use the 2×2 box; odd sides an area-weighted box, each output texel the
    exact average of the input area it covers — so every level has the
    texture's mean and there are no black margins (Williams 1983 for the
    power-of-two case).

    **Arguments:**
    - `texture`: `(H, W, C)`, floating point.
    - `levels`: how many levels to keep (default: all, ⌊log2 max(H, W)⌋ + 1).
    """
    texture = check_image("texture", texture)
    float_dtype(texture=texture)
    full = num_levels_for(texture.shape[:2])
    levels = full if levels is None else levels
    if isinstance(levels, bool) or not isinstance(levels, int | np.integer) or not 1 <= levels <= full:
        raise ValueError(
            f"`levels` must be an int in [1, {full}] for a texture of shape {texture.shape[:2]}, "
            f"got {levels!r}."
        )
    if texture.shape[2] == 1:
        return MipMap.from_levels(_halvings(texture, levels))
    # The layout (static shapes and offsets) is the concatenated pyramid's.
    layout = jax.eval_shape(lambda t: MipMap.from_levels(_halvings(t, levels)), texture)
    return MipMap(_pyramid_in_place(texture, layout.shapes, layout.offsets), layout.shapes, layout.offsets)


def _halvings(texture, levels):
    """The texture and its first `levels` − 1 halvings, each from the one before."""
    pyramid = [texture]
    for _ in range(levels - 1):
        pyramid.append(_halve(_halve(pyramid[-1], 0), 1))
    return pyramid


@functools.partial(jax.custom_jvp, nondiff_argnums=(1, 2))
def _pyramid_in_place(texture, shapes, offsets):
    """The concatenated pyramid's buffer, each level read back from the buffer and written into it.

    Used with several channels (docs/performance.md, "The in-place pyramid").
    The pyramid is linear in the texture, so its tangent is the pyramid of
    the tangent — taken by concatenation, whose transpose (the gradient) is
    cheaper than the in-place one's.
    """
    channels = texture.shape[2]
    flat = _with_apron(texture)
    total = offsets[-1] + shapes[-1][0] * (shapes[-1][1] + _apron(channels))
    buffer = jnp.concatenate([flat, jnp.zeros((total - flat.shape[0], channels), flat.dtype)])
    for k in range(1, len(shapes)):
        previous = _without_apron(buffer, shapes[k - 1], offsets[k - 1])
        level = _with_apron(_halve(_halve(previous, 0), 1))
        buffer = jax.lax.dynamic_update_slice(buffer, level, (offsets[k], 0))
    return buffer


@_pyramid_in_place.defjvp
def _pyramid_in_place_jvp(shapes, offsets, primals, tangents):
    tangent = MipMap.from_levels(_halvings(tangents[0], len(shapes))).buffer
    return _pyramid_in_place(primals[0], shapes, offsets), tangent


def check_mipmap(mipmap, *, channels: int | None = None) -> None:
    """A trace-time error unless `mipmap` is a MipMap (with `channels` channels, if given)."""
    if not isinstance(mipmap, MipMap):
        raise TypeError(f"`mipmap` must be a jaxtex.MipMap (from build_mipmap), got {type(mipmap).__name__}.")
    if channels is not None and mipmap.channels != channels:
        raise ValueError(f"`mipmap` has {mipmap.channels} channels, expected {channels} like `image`.")
