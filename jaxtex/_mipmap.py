"""MIP-maps: the pyramid, and filtered lookups driven by a pixel's footprint.

A lookup takes uv *and its footprint* (the Jacobian J = ∂uv/∂p, see
`jaxtex.uv_jacobian`) and a filter from one vocabulary:

| filter             | what it does                                                                   |
| ------------------ | ------------------------------------------------------------------------------ |
| `"nearest"`        | nearest texel of level 0 (J unused)                                            |
| `"bilinear"`       | bilinear at level 0 (J unused)                                                 |
| `"bicubic"`        | Keys/Catmull-Rom at level 0 (J unused)                                         |
| `"nearest_mipmap"` | bilinear on the nearest level ⌈λ + ½⌉ − 1 (GL's LINEAR_MIPMAP_NEAREST)      |
| `"trilinear"`      | bilinear on levels ⌊λ⌋ and ⌊λ⌋+1, blended by λ − ⌊λ⌋ (GL's LINEAR_MIPMAP_LINEAR) |
| `"anisotropic"`    | N trilinear probes along the footprint's major axis (EXT_texture_filter_anisotropic) |
| `"ewa"`            | Greene–Heckbert elliptical Gaussian on two levels (pbrt-v4's MIPMap::EWA)       |

Footprint measures: trilinear and nearest_mipmap use `measure` (GL's larger
column norm by default); anisotropic uses the column norms (GL's rule) or
the singular values (`axes="singular"`); EWA uses the ellipse of J's two
columns with its minor axis clamped to the major / max_anisotropy, the level
chosen so that the minor axis spans about one texel.

The pyramid is stored as one packed buffer of texels with static per-level
offsets, so a lookup at a per-pixel level is one gather per tap whatever the
level — no evaluation of every level for every pixel.
"""

import functools
import math
from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._checks import as_shaped, check_option, float_dtype
from ._footprint import (
    MEASURES,
    column_norms,
    column_norms_of_entries,
    entries,
    footprint_lod_of_entries,
    log2_clamped,
    num_levels_for,
    singular_values_of_entries,
    texel_jacobian,
)
from ._numerics import safe_divide, safe_sqrt
from ._sampling import FILTERS, WRAPS, _reduce, check_image, interpolate, take_pairs, take_rows, weighted

MIP_FILTERS = ("nearest", "bilinear", "bicubic", "nearest_mipmap", "trilinear", "anisotropic", "ewa")
ANISOTROPIC_AXES = ("columns", "singular")

# Greene & Heckbert's Gaussian, as in pbrt: w(r²) = exp(−α r²) − exp(−α) on r² < 1.
EWA_ALPHA = 2.0


class MipMap(eqx.Module):
    """A texture pyramid, level 0 the finest, packed in one buffer.

    Each level is stored row by row. With one channel, every row is then
    followed by one *apron* texel, a copy of its first: with w =
    `shapes[l][1]` and a = `apron` (1 with one channel, else 0),
    `buffer[offsets[l] + i * (w + a) + j]` is texel (i, j) of level l for
    j < w, and texel (i, 0) for j = w. With the apron a row's two bilinear
    taps are one contiguous pair for every wrap (`repeat`'s seam pair
    (w − 1, 0) included), which one-channel lookups fetch by one gather
    (`_Level.bilinear`). Several channels have no apron: they are gathered
    a tap at a time, where longer rows would only cost index arithmetic
    (benchmarks/RESULTS.md, session 6). Build one
    with `jaxtex.build_mipmap`, or from levels of your own with
    `MipMap.from_levels`; both keep the apron equal to column 0.
    """

    buffer: Float[Array, "texels C"]
    shapes: tuple[tuple[int, int], ...] = eqx.field(static=True)
    offsets: tuple[int, ...] = eqx.field(static=True)

    @staticmethod
    def from_levels(levels: Sequence[Float[ArrayLike, "h w C"]]) -> "MipMap":
        """Pack a pyramid given as a sequence of `(h, w, C)` levels, finest first."""
        levels = [check_image(f"levels[{k}]", level) for k, level in enumerate(levels)]
        if not levels:
            raise ValueError("a MipMap needs at least one level, got none.")
        channels = levels[0].shape[2]
        for k, level in enumerate(levels):
            if level.shape[2] != channels:
                raise ValueError(f"levels[{k}] has {level.shape[2]} channels, expected {channels} like levels[0].")
        dtype = float_dtype(*levels)
        shapes = tuple((int(level.shape[0]), int(level.shape[1])) for level in levels)
        buffer = jnp.concatenate([_with_apron(level.astype(dtype)) for level in levels])
        return MipMap(buffer, shapes, _offsets(shapes, _apron(channels)))

    def astype(self, dtype) -> "MipMap":
        """The same pyramid with its texels in `dtype`."""
        return MipMap(self.buffer.astype(dtype), self.shapes, self.offsets)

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
        # The 2-tap box as the mean of two strided slices, which XLA fuses
        # with the other axis's into one pass (a reshape-mean along axis 1
        # ran as a separate, slower reduction).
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


# Jitted as one program: op by op, the first build of a 64×96×3 pyramid took
# 5.3 s of compiling primitives, against 0.5 s (benchmarks/compile_times.py).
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
    float_dtype(texture)
    full = num_levels_for(texture.shape[:2])
    levels = full if levels is None else levels
    if not 1 <= levels <= full:
        raise ValueError(f"`levels` must be in [1, {full}] for a texture of shape {texture.shape[:2]}, got {levels}.")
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

    Faster with several channels: XLA fused the concatenation's chain of
    halvings two levels deep, recomputing each level from two levels up
    (1.6× the CPU time for a 512²×3 texture); with one channel that chain
    ran faster than the in-place writes, whose fixed cost per level then
    dominates. The pyramid is linear in the texture, so its tangent is the
    pyramid of the tangent — taken by concatenation, whose transpose (the
    gradient) is a tenth of the in-place one's (its zeroed slices copy the
    buffer once per level).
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


class _Level(eqx.Module):
    """One level of a MipMap at a traced index: its size, its offset in the buffer, and a texel gather.

    The size and offset are computed once, when the level is chosen, and
    shared by every lookup on it (the probes of an anisotropic lookup run
    in `lax.cond` branches, where XLA would not share them).
    """

    mipmap: MipMap
    height: Array
    width: Array
    offset: Array

    @staticmethod
    def at(mipmap: MipMap, index: Array, offset: Array | None = None) -> "_Level":
        def side(axis):
            sides = [shape[axis] for shape in mipmap.shapes]
            if all(n == max(1, sides[0] >> k) for k, n in enumerate(sides)):
                # build_mipmap's rule, n_k = max(1, ⌊n₀ / 2^k⌋), as arithmetic:
                # cheaper per point than a lookup in a table of sizes.
                return jnp.maximum(1, jnp.right_shift(jnp.int32(sides[0]), index))
            return jnp.asarray(sides, jnp.int32)[index]  # a pyramid of the user's own

        if offset is None:
            offset = jnp.asarray(mipmap.offsets, jnp.int32)[index]
        return _Level(mipmap, side(0), side(1), offset)

    def end(self):
        """The buffer index just past this level (its row `height`): the next level's offset."""
        return self.row_start(self.height)

    @property
    def row_length(self):
        """Texels per stored row: the width and the apron (`MipMap`'s layout)."""
        return self.width + self.mipmap.apron

    def row_start(self, row):
        """The buffer index of column 0 of a row."""
        return self.offset + row * self.row_length

    def lookup(self, uv, *, filter, wrap, border):
        """`interpolate` with any filter of `FILTERS` on this level (level 0's `nearest`/`bicubic`)."""
        height, width, buffer = self.height, self.width, self.mipmap.buffer

        def fetch(iy, ix):
            return take_rows(buffer, self.row_start(iy) + ix)

        x = uv[..., 0] * width - 0.5
        y = uv[..., 1] * height - 0.5
        valid = jnp.ones(x.shape, bool)
        return interpolate(fetch, x, y, valid, height, width, filter=filter, wrap=wrap, border=border)[0]

    def bilinear(self, point: "_Point", *, wrap, border):
        """Bilinear on this level at a point of `_Point.of`.

        The lean twin of `lookup(filter="bilinear")` for the MIP filters, which
        make two or more such lookups per point at per-point levels. XLA:CPU
        fuses the texel gathers and all the arithmetic feeding them into one
        loop, where that arithmetic costs several times what it costs in a
        loop without gathers (on the trilinear warp of benchmarks/aa_cost.py,
        the same program with the gathers stubbed out ran in a fraction of
        the time), so every operation per tap counts. With u, v already
        within one period (`_Point.of`), the taps ⌊x⌋ and ⌊x⌋ + 1 of
        x = u·w − ½ lie within one period of the level's texels, and an
        operation or two fixes each tap (`_tap_pair`, `_column_pair`): no division
        by the per-point size (`interpolate`'s general `_mod`), no coverage,
        no per-tap validity. Same values, to rounding.
        """
        height, width, buffer = self.height, self.width, self.mipmap.buffer
        x = point.u * width.astype(point.u.dtype) - 0.5
        y = point.v * height.astype(point.v.dtype) - 0.5
        x0, y0 = jnp.floor(x), jnp.floor(y)
        tx, ty = x - x0, y - y0
        rows = _tap_pair(y0.astype(jnp.int32), height, wrap)
        wy = [1 - ty, ty]
        if wrap == "border":
            # `border` is `clamp` scaled by the part of the weight inside the
            # level, which is separable: on an axis of n texels, the taps of
            # x = u·n − ½ inside [0, n) carry min(x + 1, n − x) clipped to
            # [0, 1] of it (the outer tap's share on [−1, 0] and [n − 1, n],
            # where both clamped taps are the edge texel), which is
            # d·n + ½ for d = min(u, 1 − u), the point's distance to the
            # nearer edge (`_Point`). The rest goes to the border value. Three
            # float operations per axis and level, folded into the row
            # weights, instead of masking every tap.
            def inside(d, n):
                return jnp.clip(d * n.astype(d.dtype) + 0.5, 0, 1)

            share = inside(point.u_edge, width) * inside(point.v_edge, height)
            wy = [w * share for w in wy]
        starts = [self.row_start(row) for row in rows]
        if buffer.shape[1] == 1:
            # One channel: each row's two taps are one gather of a (2, 1)
            # slice, half the gathers (trilinear on benchmarks/aa_cost.py's
            # checkerboard: 0.71–0.80× the time of a gather per tap).
            col, tx = _column_pair(x0.astype(jnp.int32), tx, width, wrap)
            pairs = [take_pairs(buffer, start + col) for start in starts]
            along_rows = [a + weighted(tx, b - a) for a, b in pairs]
        else:
            # With several channels, (2, C) slices made XLA:CPU's gather loop
            # dearer than a gather per tap (C = 3: 1.8× the trilinear warp's kernel time).
            cols = _tap_pair(x0.astype(jnp.int32), width, wrap)
            taps = [[take_rows(buffer, start + col) for col in cols] for start in starts]
            along_rows = [weighted(1 - tx, a) + weighted(tx, b) for a, b in taps]
        value = sum(weighted(w_row, along) for along, w_row in zip(along_rows, wy))
        if wrap == "border":
            value = value + weighted(1 - share, jnp.broadcast_to(border, value.shape))
        return value


class _Point(eqx.Module):
    """A lookup point's finite u, v, moved to where they sample the same texels on every level.

    `repeat` takes whole periods off, so that on a level of size n,
    x = u·n − ½ lies in [−½, n − ½]. `clamp` clips to [0, 1]: from u = 0
    outwards every level reads only its edge texel (both taps of x ≤ −½
    clamp to it), and likewise from u = 1. `mirror` folds u into [0, 1]
    (`_fold`) and is then `clamp`: the mirrored half's taps at x are the
    clamped taps at 2n − 1 − x, with the weights swapped, on every level at
    once. `border` takes `clamp`'s taps too, and keeps u, v clipped to
    [−1, 2] (beyond which every tap of every level is a border texel) for
    the share of the weight inside each level. Done once per point, for all
    the levels and both axes of a lookup (gradient ±1 inside, as the value
    is periodic, mirrored or constant outside).
    """

    u: Array
    v: Array
    # `border` only: the distances min(w, 1 − w) of u, v clipped to [−1, 2]
    # to the nearer edge (negative outside), for the part of each axis's
    # weight that falls inside a level (`_Level.bilinear`).
    u_edge: Array | None = None
    v_edge: Array | None = None

    @staticmethod
    def of(uv, wrap) -> "_Point":
        return _Point.wrapped(uv[..., 0], uv[..., 1], wrap)

    @staticmethod
    def wrapped(u, v, wrap) -> "_Point":
        if wrap == "repeat":
            return _Point(u - jnp.floor(u), v - jnp.floor(v))
        if wrap == "mirror":
            return _Point(_fold(u), _fold(v))
        clamped = _Point(jnp.clip(u, 0, 1), jnp.clip(v, 0, 1))
        if wrap == "clamp":
            return clamped
        u, v = jnp.clip(u, -1, 2), jnp.clip(v, -1, 2)
        return _Point(clamped.u, clamped.v, jnp.minimum(u, 1 - u), jnp.minimum(v, 1 - v))


def _fold(w):
    """w mod 2 reflected into [0, 1]: 2 − w on (1, 2), exactly (Sterbenz), the identity on [0, 1]."""
    w = w - 2 * jnp.floor(w / 2)
    return jnp.where(w > 1, 2 - w, w)


def _tap_pair(i, n, wrap):
    """Indices in [0, n) of the taps i, i + 1 of a `_Point`'s coordinate (rows; columns of several channels).

    i is ⌊u·n − ½⌋ with u as `_Point` leaves it: in [−1, n − 1], so one
    operation brings each tap into the period (`repeat`) or onto the edge
    (`clamp`, and `border` and `mirror`, which `_Level.bilinear` and
    `_Point` reduce to it). A two-sided clip against the per-point n cost
    the clamped trilinear warp of benchmarks/aa_cost.py's checkerboard 1.2×
    the gather loop's time.
    """
    if wrap == "repeat":
        # Only the first tap can fall below the period, only the second past it.
        return [jnp.where(i < 0, i + n, i), jnp.where(i + 1 >= n, i + 1 - n, i + 1)]
    return [jnp.maximum(i, 0), jnp.minimum(i + 1, n - 1)]


def _column_pair(i, t, n, wrap):
    """The first column s of a row's contiguous tap pair (s, s + 1) and the weight of s + 1 (one channel).

    Bilinear along the row is a + t'(b − a) of texels a, b at columns s and
    s + 1, where column n is the row's apron, a copy of column 0 (`MipMap`).
    For i = ⌊x⌋ in [−1, n − 1] (`_tap_pair`) and t = x − i: `repeat` moves
    i = −1 to n − 1, whose pair (n − 1, apron) is the seam's; the weight is
    t. The edge-clamped wraps keep the pair inside the row, s = i clipped to
    [0, n − 2], and the weight t' = x − s clipped to [0, 1], which is 0 on
    [−½, 0] (both taps column 0) and 1 on [n − 1, n − ½] (both n − 1): the
    clamped taps' value and gradient. A one-texel row reads (0, apron), its
    only texel twice, whatever the weight.
    """
    if wrap == "repeat":
        return jnp.where(i < 0, i + n, i), t
    s = jnp.maximum(jnp.minimum(i, n - 2), 0)
    return s, jnp.clip(t + (i - s).astype(t.dtype), 0, 1)


def _bilinear_at(mipmap, level, uv, wrap, border):
    return _Level.at(mipmap, level).bilinear(_Point.of(uv, wrap), wrap=wrap, border=border)


# The lookups below are written for arrays of any leading shape (uv `(..., 2)`,
# J `(..., 2, 2)`, per-point levels `(...)`): `sample_mipmap` calls them on
# all its points at once, and `warp_backward` on whole blocks of pixels.


def _trilinear_levels(mipmap, lam):
    """The two levels ⌊λ⌋, ⌊λ⌋ + 1 of a trilinear lookup and the blend λ − ⌊λ⌋ (differentiable in λ)."""
    lower = jnp.floor(lam)
    t = lam - lower
    lower = lower.astype(jnp.int32)
    last = mipmap.num_levels - 1
    first = _Level.at(mipmap, lower)
    # The next level starts where this one ends: arithmetic, not a second table lookup.
    offset = jnp.where(lower < last, first.end(), first.offset)
    second = _Level.at(mipmap, jnp.minimum(lower + 1, last), offset)
    return first, second, t


def _trilinear_at(levels, point, wrap, border):
    """Bilinear on both levels of `_trilinear_levels` at a `_Point`, blended linearly."""
    lower, upper, t = levels
    a = lower.bilinear(point, wrap=wrap, border=border)
    b = upper.bilinear(point, wrap=wrap, border=border)
    return a + weighted(t, b - a)


def _major_axis(J, axes):
    """(P_max, P_min) and the major axis (x, y), all in texels, of a footprint given by its `entries`."""
    j00, j01, j10, j11 = J
    if axes == "columns":
        # EXT_texture_filter_anisotropic: P_x, P_y are the column norms, the
        # major axis the longer column. Not rotation invariant.
        px, py = column_norms_of_entries(*J)
        first = px >= py
        major = jnp.where(first, j00, j01), jnp.where(first, j10, j11)
        return jnp.maximum(px, py), jnp.minimum(px, py), major
    # The footprint ellipse's true axes: σ₁ ≥ σ₂, the major axis along the
    # left singular vector of σ₁, the eigenvector of J Jᵀ = [[a, b], [b, c]]
    # of its larger eigenvalue, by algebra rather than at the angle
    # ½ atan2(2b, a − c) (arctan2, cos and sin cost more than the rest of the
    # axis): with r = λ₁ − λ₂ = σ₁² − σ₂², the vector (a − c + r, 2b) for
    # a ≥ c, else (2b, c − a + r) — each the better conditioned of the two
    # forms of (λ₁ − c, b) ∝ (b, λ₁ − a) — signed so that it points where the
    # angle form does (x ≥ 0).
    s1, s2 = singular_values_of_entries(*J)
    a = j00**2 + j01**2
    b = j00 * j10 + j01 * j11
    c = j10**2 + j11**2
    r = (s1 - s2) * (s1 + s2)
    wide = a >= c
    sign = jnp.where(b < 0, -1.0, 1.0).astype(b.dtype)
    x = jnp.where(wide, a - c + r, sign * 2 * b)
    y = jnp.where(wide, 2 * b, sign * (c - a + r))
    round_ = (x == 0) & (y == 0)  # isotropic: any direction is the major axis
    n = safe_sqrt(x * x + y * y)
    x, y = jnp.where(round_, 1.0, safe_divide(x, n)), jnp.where(round_, 0.0, safe_divide(y, n))
    return s1, s2, (s1 * x, s1 * y)


def _where_needed(needed, branch, zero):
    """`branch()` where some point needs it, else `zero` — skipped at run time when none does.

    Probes and scan lines past every point's own count are masked anyway;
    `lax.cond` on "any point needs it" saves their work for the whole batch
    (a block of a warp, a `sample_mipmap` call), keeping results, jit, vmap
    (where it becomes a select) and reverse-mode gradients unchanged.
    """
    return jax.lax.cond(jnp.any(needed), branch, lambda: zero)


def _anisotropic(mipmap, u, v, J, wrap, border, max_anisotropy, axes):
    """GL anisotropic filtering: N = min(⌈P_max/P_min⌉, max) trilinear probes at log2(P_max/N).

    The probes are spread evenly over the major axis (its full length, one
    pixel's footprint), each weighted 1/N. The static loop runs up to
    `max_anisotropy` probes, masks those past N, and skips probe k at run
    time when no point of the batch has N > k. All probes share their two
    levels. Under magnification (P_max ≤ 1 texel) this is one probe at
    level 0: bilinear. u, v and J's `entries` (in texels of level 0) come
    unstacked, as the warp computes them.
    """
    p_max, p_min, (ax, ay) = _major_axis(J, axes)
    if max_anisotropy == 1:
        # One probe, at the centre, at level log2 P_max: trilinear with P_max
        # as the footprint's size. Written as such, without the probe loop:
        # the loop's masks let XLA:CPU pull the footprint into every texel
        # gather, where it ran as scalar code (1.5× the cost of ×2).
        levels = _trilinear_levels(mipmap, log2_clamped(p_max, 0.0, mipmap.num_levels))
        return _trilinear_at(levels, _Point.wrapped(u, v, wrap), wrap, border)
    ratio = safe_divide(p_max, p_min, fallback=float(max_anisotropy))
    # ⌈ratio⌉ of a ratio within rounding of an integer is that integer: an
    # isotropic footprint (ratio 1, the common case) used to come out as
    # 1 + 1 ulp about half the time, i.e. two probes one level finer instead
    # of trilinear (regression test: test_anisotropic_of_an_isotropic_footprint_is_trilinear).
    ratio = ratio * (1 - 16 * jnp.finfo(ratio.dtype).eps)
    count = jnp.clip(jnp.ceil(ratio), 1, max_anisotropy)
    count = jnp.where(p_max <= 1, 1.0, count)
    lam = log2_clamped(safe_divide(p_max, count), 0.0, mipmap.num_levels)
    levels = _trilinear_levels(mipmap, lam)
    height, width = mipmap.shapes[0]
    ax, ay = ax / width, ay / height  # in uv units

    def probe(k):
        active = k < count
        offset = safe_divide(k + 0.5, count) - 0.5
        point = _Point.wrapped(u + offset * ax, v + offset * ay, wrap)
        return jnp.where(active[..., None], _trilinear_at(levels, point, wrap, border), 0.0)

    zero = jnp.zeros(u.shape + (mipmap.channels,), mipmap.buffer.dtype)
    total = zero
    # Probe 0 too runs in a `lax.cond`, though every point needs it: outside
    # one, XLA:CPU fused the footprint's arithmetic (major axis, count,
    # levels) into its texel gathers, where it ran per tap; the cond's
    # operands are computed once. ×4/×8 took 0.80–0.94× the time.
    for k in range(max_anisotropy):
        total = total + _where_needed(k < count, functools.partial(probe, k), zero)
    return total / count[..., None]


def _ewa_bounds(max_anisotropy: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """Static tap bounds (half-lines K_l, half-chord K_c) of EWA on its two levels.

    On the finer level the clamped minor axis m spans [1, 2) texels and the
    major a < 2·max_anisotropy; the coarser level halves both. The ellipse
    (with pbrt's unit reconstruction term) then spans at most
    √(a² + m² + 1) texels from its centre along the scan axis, and cuts each
    scan line in a chord of half-length ≤ √(2 (m² + 1)) (see `_ewa_level`).
    """
    bounds = []
    for major, minor in ((2.0 * max_anisotropy, 2.0), (1.0 * max_anisotropy, 1.0)):
        extent = math.sqrt(major * major + minor * minor + 1)
        chord = math.sqrt(2 * (minor * minor + 1))
        bounds.append((math.ceil(extent + 0.5), math.ceil(chord - 0.5)))
    return bounds[0], bounds[1]


def ewa_tap_count(max_anisotropy: int) -> int:
    """The static number of texel taps one EWA lookup evaluates at most (both levels).

    Scan lines that miss the ellipse of every point of a batch are skipped
    at run time, so this is a bound, reached where the footprint is as
    eccentric as the clamp allows.
    """
    check_max_anisotropy(max_anisotropy)
    return sum((2 * lines + 1) * (2 * chord + 1) for lines, chord in _ewa_bounds(max_anisotropy))


def _ewa_level(mipmap, level, uv, d0, d1, wrap, border, bounds):
    """Greene–Heckbert EWA on one level: Σ w(r²) texel / Σ w(r²) over the ellipse r² < 1.

    In the level's texel coordinates, with the axes d0, d1 scaled to texels,
    the ellipse is  A s² + B s t + C t² < 1,
        A = (d0_t² + d1_t² + 1) / F,  B = −2 (d0_s d0_t + d1_s d1_t) / F,
        C = (d0_s² + d1_s² + 1) / F,  F = A′C′ − B′²/4  (pbrt-v4, MIPMap::EWA),
    the +1 the unit reconstruction filter. Instead of pbrt's bounding box
    (whose area grows with the square of the major axis when the ellipse is
    diagonal), taps run along scan lines of the longer of s and t, each line
    over its chord only: lines × chord is bounded by the ellipse's area.
    A line at distance dq from the centre meets the ellipse iff dq² < α (the
    form's minimum on it is F dq²/α); lines that meet no point's ellipse are
    skipped.
    """
    lines_half, chord_half = bounds
    L = _Level.at(mipmap, level)
    height, width = L.height, L.width
    scale = jnp.stack([width, height], axis=-1).astype(uv.dtype)
    centre = uv * scale - 0.5
    # Bring the centre near the level before the taps' integer conversion, as
    # `interpolate` does: periodic wraps by whole periods (the same texels,
    # gradient 1), clamp/border to just past the ellipse's reach, beyond which
    # every tap is an edge or border texel anyway. Without this, a centre
    # beyond the int32 range saturated and `repeat`/`mirror` fetched the
    # wrong texels (regression test: test_ewa_far_coordinates_wrap_periodically).
    centre = jnp.stack(
        [_reduce(centre[..., 0], width, wrap, lines_half), _reduce(centre[..., 1], height, wrap, lines_half)],
        axis=-1,
    )
    d0, d1 = d0 * scale, d1 * scale
    a_ = d0[..., 1] ** 2 + d1[..., 1] ** 2 + 1
    b_ = -2 * (d0[..., 0] * d0[..., 1] + d1[..., 0] * d1[..., 1])
    c_ = d0[..., 0] ** 2 + d1[..., 0] ** 2 + 1
    # The form's matrix is adj(S + I) for S = [d0 d1][d0 d1]ᵀ, so the
    # ellipse's extent along t is √A′ and along s is √C′. Scan along the
    # longer one: lines of constant t (rows) when A′ ≥ C′.
    by_rows = a_ >= c_
    # In scan coordinates (chord coordinate p, line coordinate q) the form
    # is  α p² + β p q + γ q² < F.
    alpha = jnp.where(by_rows, a_, c_)
    gamma = jnp.where(by_rows, c_, a_)
    beta = b_
    F = a_ * c_ - b_ * b_ / 4
    p0 = jnp.where(by_rows, centre[..., 0], centre[..., 1])
    q0 = jnp.where(by_rows, centre[..., 1], centre[..., 0])
    fix = WRAPS[wrap][0]
    buffer = mipmap.buffer
    chord = jnp.arange(-chord_half, chord_half + 1).reshape((1,) * (uv.ndim - 1) + (-1,))
    # Each line's ints broadcast against the chord axis.
    by_rows_, width_, height_, offset_, row_length_ = (
        x[..., None] for x in (by_rows, width, height, L.offset, L.row_length)
    )

    def line(k, carry):
        q = jnp.round(q0) + k - lines_half
        dq = q - q0

        def taps():
            total, weight_sum = carry
            # Chord centre: the p minimizing the form on this line.
            p_mid = p0 - beta * dq / (2 * alpha)
            p = jnp.round(p_mid)[..., None] + chord
            dp = p - p0[..., None]
            form = alpha[..., None] * dp * dp + (beta * dq)[..., None] * dp + (gamma * dq * dq)[..., None]
            r2 = form / F[..., None]
            w = jnp.where(r2 < 1, jnp.exp(-EWA_ALPHA * r2) - math.exp(-EWA_ALPHA), 0.0)
            s = jnp.where(by_rows_, p, q[..., None]).astype(jnp.int32)
            t = jnp.where(by_rows_, q[..., None], p).astype(jnp.int32)
            inside = (s >= 0) & (s < width_) & (t >= 0) & (t < height_)
            index = offset_ + fix(t, height_) * row_length_ + fix(s, width_)
            texel = take_rows(buffer, index)
            if wrap == "border":
                texel = jnp.where(inside[..., None], texel, jnp.broadcast_to(border, texel.shape))
            return total + jnp.sum(weighted(w, texel), axis=-2), weight_sum + jnp.sum(w, axis=-1)

        return _where_needed(dq * dq < alpha, taps, carry)

    zero = jnp.zeros(uv.shape[:-1] + (mipmap.channels,), mipmap.buffer.dtype)
    total, weight_sum = jax.lax.fori_loop(
        0, 2 * lines_half + 1, line, (zero, jnp.zeros(uv.shape[:-1], zero.dtype))
    )
    # The ellipse contains the unit disc around the centre (the +1 term), and
    # every point lies within √½ of a texel centre, so some weight is
    # positive; the guard only keeps a non-finite footprint finite.
    return safe_divide(total, weight_sum[..., None])


def _ewa(mipmap, uv, J_uv, J, wrap, border, max_anisotropy):
    """EWA on two levels, blended (pbrt-v4 MIPMap::Filter with FilterFunction::EWA)."""
    height, width = mipmap.shapes[0]
    d0, d1 = J_uv[..., :, 0], J_uv[..., :, 1]
    len0, len1 = column_norms(J)
    swap = (len0 < len1)[..., None]
    major, minor = jnp.where(swap, d1, d0), jnp.where(swap, d0, d1)
    major_len, minor_len = jnp.maximum(len0, len1), jnp.minimum(len0, len1)
    # Clamp the eccentricity by growing the minor axis to major / max_anisotropy.
    # A zero minor axis has no direction: use the major's perpendicular
    # (in texels, converted back to uv).
    target = major_len / max_anisotropy
    grow = minor_len < target
    perpendicular = jnp.stack([-major[..., 1] * height / width, major[..., 0] * width / height], axis=-1)
    perpendicular_len = safe_sqrt(
        (perpendicular[..., 0] * width) ** 2 + (perpendicular[..., 1] * height) ** 2
    )
    unit = jnp.where(
        (minor_len > 0)[..., None],
        safe_divide(minor, minor_len[..., None]),
        safe_divide(perpendicular, perpendicular_len[..., None]),
    )
    minor = jnp.where(grow[..., None], target[..., None] * unit, minor)
    minor_len = jnp.maximum(minor_len, target)
    # Level: the clamped minor axis spans about one texel.
    lam = log2_clamped(minor_len, 0.0, mipmap.num_levels)
    lower = jnp.floor(lam)
    t = lam - lower
    lower = lower.astype(jnp.int32)
    upper = jnp.minimum(lower + 1, mipmap.num_levels - 1)
    fine_bounds, coarse_bounds = _ewa_bounds(max_anisotropy)
    a = _ewa_level(mipmap, lower, uv, major, minor, wrap, border, fine_bounds)
    b = _ewa_level(mipmap, upper, uv, major, minor, wrap, border, coarse_bounds)
    ewa = a + weighted(t, b - a)
    # Magnification: below a texel the Gaussian would blur, so hand over to
    # bilinear at level 0, smoothly while the major axis grows from 1 to 2 texels.
    blend = jnp.clip(log2_clamped(major_len, 0.0, 2.0), 0, 1)
    bilinear = _bilinear_at(mipmap, jnp.zeros((), jnp.int32), uv, wrap, border)
    return bilinear + weighted(blend, ewa - bilinear)


def check_mipmap(mipmap, *, channels: int | None = None) -> None:
    """A trace-time error unless `mipmap` is a MipMap (with `channels` channels, if given)."""
    if not isinstance(mipmap, MipMap):
        raise TypeError(f"`mipmap` must be a jaxtex.MipMap (from build_mipmap), got {type(mipmap).__name__}.")
    if channels is not None and mipmap.channels != channels:
        raise ValueError(f"`mipmap` has {mipmap.channels} channels, expected {channels} like `image`.")


def check_mip_options(filter, wrap, measure, axes, max_anisotropy):
    check_option("filter", filter, MIP_FILTERS)
    check_option("wrap", wrap, WRAPS)
    check_option("measure", measure, MEASURES)
    check_option("axes", axes, ANISOTROPIC_AXES)
    check_max_anisotropy(max_anisotropy)


def check_max_anisotropy(max_anisotropy) -> None:
    if not (isinstance(max_anisotropy, int) and max_anisotropy >= 1):
        raise ValueError(f"`max_anisotropy` must be a positive int, got {max_anisotropy!r}.")


def sample_mipmap(
    mipmap: MipMap,
    uv: Float[ArrayLike, "*batch 2"],
    jacobian: Float[ArrayLike, "*batch 2 2"],
    *,
    filter: str = "trilinear",
    max_anisotropy: int = 16,
    lod_bias: float | Float[ArrayLike, ""] = 0.0,
    measure: str = "gl",
    axes: str = "columns",
    wrap: str = "clamp",
    border: float | Float[ArrayLike, " C"] = 0.0,
) -> Float[Array, "*batch C"]:
    """Filtered texture lookup at uv with footprint `jacobian` (see the module table).

    **Arguments:**
    - `mipmap`: from `jaxtex.build_mipmap` or `MipMap.from_levels`.
    - `uv`: `(..., 2)` texture coordinates; `jacobian`: `(..., 2, 2)`,
      `J[..., i, j] = ∂uv_i/∂p_j` (from `jaxtex.uv_jacobian`).
    - `filter`: one of `"nearest"`, `"bilinear"`, `"bicubic"` (level 0 only),
      `"nearest_mipmap"`, `"trilinear"`, `"anisotropic"`, `"ewa"`.
    - `max_anisotropy`: static cap on the footprint's axis ratio (anisotropic:
      the number of probes, masked past each point's N and skipped where no
      point of the call needs them; EWA: the clamp of the ellipse, which
      fixes its static tap bound `ewa_tap_count`).
    - `lod_bias`: added to λ (trilinear, nearest_mipmap).
    - `measure`: footprint size for trilinear/nearest_mipmap: `"gl"`,
      `"singular"`, `"pbrt"` (see `jaxtex.mip_level`).
    - `axes`: anisotropic probe axes: `"columns"` (GL's rule, not rotation
      invariant) or `"singular"` (the footprint ellipse's axes).
    - `wrap`, `border`: as in `jaxtex.sample`.

    **Returns:** `(..., C)`; differentiable in the pyramid, uv and the Jacobian.
    """
    check_mipmap(mipmap)
    check_mip_options(filter, wrap, measure, axes, max_anisotropy)
    uv = as_shaped("uv", uv, (2,), leading=True)
    jacobian = as_shaped("jacobian", jacobian, uv.shape + (2,))
    dtype = float_dtype(mipmap.buffer, uv, jacobian)
    border = jnp.broadcast_to(jnp.asarray(border, dtype), (mipmap.channels,))
    mipmap = mipmap.astype(dtype)
    lod_bias = jnp.asarray(lod_bias, dtype)

    uv, J_uv = uv.astype(dtype), jacobian.astype(dtype)
    # Non-finite coordinates get the border value; the lookups below take
    # finite uv (a warp's preimages are finite by construction).
    finite = jnp.isfinite(uv[..., 0]) & jnp.isfinite(uv[..., 1])
    uv = jnp.where(finite[..., None], uv, 0)
    value = filtered_lookup(
        mipmap,
        uv[..., 0],
        uv[..., 1],
        entries(texel_jacobian(J_uv, mipmap.shapes[0])),
        filter=filter,
        max_anisotropy=max_anisotropy,
        lod_bias=lod_bias,
        measure=measure,
        axes=axes,
        wrap=wrap,
        border=border,
    )
    return jnp.where(finite[..., None], value, border)


def filtered_lookup(mipmap, u, v, J, *, filter, max_anisotropy, lod_bias, measure, axes, wrap, border):
    """`sample_mipmap` on checked arrays of one dtype: finite u, v and the footprint's `entries`.

    J = (J₀₀, J₀₁, J₁₀, J₁₁) in texels of level 0. Written for arrays of
    any leading shape (no vmap of a per-point closure), so that
    `warp_backward` calls this on whole blocks of pixels, with u, v and J's
    entries as it computes them: stacked into `(..., 2)` and `(..., 2, 2)`
    arrays only inside EWA, whose taps cost far more than the stacking
    (see `entries`).
    """
    if filter in FILTERS:
        uv = jnp.stack([u, v], axis=-1)
        return _Level.at(mipmap, jnp.zeros((), jnp.int32)).lookup(uv, filter=filter, wrap=wrap, border=border)
    if filter == "anisotropic":
        return _anisotropic(mipmap, u, v, J, wrap, border, max_anisotropy, axes)
    if filter == "ewa":
        J = jnp.stack([jnp.stack(J[:2], axis=-1), jnp.stack(J[2:], axis=-1)], axis=-2)
        height, width = mipmap.shapes[0]
        J_uv = jnp.stack([J[..., 0, :] / width, J[..., 1, :] / height], axis=-2)
        return _ewa(mipmap, jnp.stack([u, v], axis=-1), J_uv, J, wrap, border, max_anisotropy)
    lam = footprint_lod_of_entries(*J, measure, lod_bias, mipmap.num_levels)
    return lod_lookup(mipmap, _Point.wrapped(u, v, wrap), lam, filter=filter, wrap=wrap, border=border)


def lod_lookup(mipmap, point, lam, *, filter, wrap, border):
    """The filters driven by λ alone, `"nearest_mipmap"` and `"trilinear"`, at a `_Point` with λ given."""
    if filter == "nearest_mipmap":
        # GL 4.6 §8.14.3: level ⌈λ + ½⌉ − 1, the nearest, ties to the finer
        # one (jnp.round's half-to-even would send 1.5 up and 2.5 down).
        level = _Level.at(mipmap, (jnp.ceil(lam + 0.5) - 1).astype(jnp.int32))
        if mipmap.channels > 1:
            return level.bilinear(point, wrap=wrap, border=border)
        # One channel: in a `lax.cond` that always runs the lookup (λ is
        # clamped to ≥ 0), for its operands. Outside one, XLA:CPU fused λ's
        # logarithm and the level's arithmetic into the texel-pair gathers,
        # where they ran per gathered texel: on benchmarks/aa_cost.py's
        # checkerboard the lookup cost 2.0–2.3× bilinear, in the cond
        # 1.0–1.4×. With three channels, whose taps are gathered one by one,
        # the cond cost 1.05–1.1×; trilinear, whose λ XLA materializes
        # anyway, 1.5× in such a cond.
        zero = jnp.zeros(point.u.shape + (mipmap.channels,), mipmap.buffer.dtype)
        return _where_needed(~(lam < 0), lambda: level.bilinear(point, wrap=wrap, border=border), zero)
    return _trilinear_at(_trilinear_levels(mipmap, lam), point, wrap, border)
