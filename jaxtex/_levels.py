"""Level addressing in a packed MIP pyramid: a level at a traced index, a lookup point, lookups on levels.

Shared by every MIP filter (`_filters`, `_anisotropic`, `_ewa`) and the cube
map's trilinear (`_envmap`):

- `Level.at(mipmap, index)`: one level of a `MipMap` at a per-point index —
  its size, its offset in the packed buffer, and the buffer index of a texel;
- `Point.wrapped(u, v, wrap)`: a point's u, v moved to where they sample the
  same texels on every level, once for all the levels of a lookup;
- `Level.bilinear`, `trilinear_levels`, `trilinear_at`: bilinear on a level
  and the GL trilinear blend of two.

Written for arrays of any leading shape (uv `(..., 2)`, per-point levels
`(...)`): `sample_mipmap` calls them on all its points at once, and
`warp_backward` on whole blocks of pixels.
"""


import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from ._coords import to_pixel
from ._mipmap import MipMap
from ._sampling import interpolate, take_pairs, take_rows, weighted


class Level(eqx.Module):
    """One level of a MipMap at a traced index: its size, its offset in the buffer, and a texel gather.

    The size and offset are computed once, when the level is chosen, and
    shared by every lookup on it (docs/performance.md, "Levels chosen once").
    Texel (i, j) of the level is `buffer[row_start(i) + j]` (`MipMap`'s layout).
    """

    mipmap: MipMap
    height: Array
    width: Array
    offset: Array

    @staticmethod
    def at(mipmap: MipMap, index: Array, offset: Array | None = None) -> "Level":
        """Level `index` (int32, any shape) of `mipmap`; `offset`, if known, spares its table lookup."""

        def side(axis):
            sides = [shape[axis] for shape in mipmap.shapes]
            if all(n == max(1, sides[0] >> k) for k, n in enumerate(sides)):
                # build_mipmap's rule n_k = max(1, ⌊n₀ / 2^k⌋) as arithmetic
                # (docs/performance.md, "Level sizes as arithmetic").
                return jnp.maximum(1, jnp.right_shift(jnp.int32(sides[0]), index))
            return jnp.asarray(sides, jnp.int32)[index]  # a pyramid of the user's own

        if offset is None:
            offset = jnp.asarray(mipmap.offsets, jnp.int32)[index]
        return Level(mipmap, side(0), side(1), offset)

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
        """`interpolate` with a level-0 filter name (`"nearest"`, `"bilinear"`, `"bicubic"`) on this level."""
        height, width, buffer = self.height, self.width, self.mipmap.buffer

        def fetch(iy, ix):
            return take_rows(buffer, self.row_start(iy) + ix, self.mipmap.image_gradient)

        x = to_pixel(uv[..., 0], width)
        y = to_pixel(uv[..., 1], height)
        valid = jnp.ones(x.shape, bool)
        return interpolate(fetch, x, y, valid, height, width, filter=filter, wrap=wrap, border=border)[0]

    def bilinear(self, point: "Point", *, wrap, border, pairs=True):
        """Bilinear on this level at a point of `Point.wrapped`; `pairs=False`: a gather per tap.

        The lean twin of `lookup(filter="bilinear")` for the MIP filters, which
        make two or more such lookups per point at per-point levels
        (docs/performance.md, "The lean bilinear"). With u, v already within
        one period (`Point`), the taps ⌊x⌋ and ⌊x⌋ + 1 of x = u·w − ½ lie
        within one period of the level's texels, and an operation or two
        fixes each tap (`tap_pair`, `column_pair`): no division by the
        per-point size, no coverage, no per-tap validity. Same values, to
        rounding.
        """
        x = to_pixel(point.u, self.width.astype(point.u.dtype))
        y = to_pixel(point.v, self.height.astype(point.v.dtype))
        x0, y0 = jnp.floor(x), jnp.floor(y)
        tx, ty = x - x0, y - y0
        rows = tap_pair(y0.astype(jnp.int32), self.height, wrap)
        wy = [1 - ty, ty]
        if wrap == "border":
            share = self._share_inside(point)
            wy = [w * share for w in wy]
        starts = [self.row_start(row) for row in rows]
        along_rows = self._along_rows(starts, x0.astype(jnp.int32), tx, wrap, pairs)
        value = sum(weighted(w_row, along) for along, w_row in zip(along_rows, wy))
        if wrap == "border":
            value = value + weighted(1 - share, jnp.broadcast_to(border, value.shape))
        return value

    def _share_inside(self, point):
        """`border`'s part of the bilinear weight inside this level, separable in the two axes.

        On an axis of n texels, the taps of x = u·n − ½ inside [0, n) carry
        min(x + 1, n − x) clipped to [0, 1] of the weight (the outer tap's
        share on [−1, 0] and [n − 1, n], where both clamped taps are the edge
        texel), which is d·n + ½ for d = min(u, 1 − u), the point's distance
        to the nearer edge (`Point`). The rest goes to the border value:
        three float operations per axis and level instead of a mask per tap.
        """

        def inside(d, n):
            return jnp.clip(d * n.astype(d.dtype) + 0.5, 0, 1)

        return inside(point.u_edge, self.width) * inside(point.v_edge, self.height)

    def _along_rows(self, starts, x0, tx, wrap, pairs):
        """Bilinear along each of the rows starting at `starts`: one value per row."""
        buffer, form = self.mipmap.buffer, self.mipmap.image_gradient
        if buffer.shape[1] == 1 and pairs:
            # One channel: each row's two taps are one gather of a (2, 1)
            # slice (docs/performance.md, "Texel pairs").
            col, tx = column_pair(x0, tx, self.width, wrap)
            pairs = [take_pairs(buffer, start + col, form) for start in starts]
            return [a + weighted(tx, b - a) for a, b in pairs]
        # Several channels: a gather per tap (docs/performance.md, "Texel pairs").
        cols = tap_pair(x0, self.width, wrap)
        taps = [[take_rows(buffer, start + col, form) for col in cols] for start in starts]
        return [weighted(1 - tx, a) + weighted(tx, b) for a, b in taps]


class Point(eqx.Module):
    """A lookup point's finite u, v, moved to where they sample the same texels on every level.

    `repeat` takes whole periods off, so that on a level of size n,
    x = u·n − ½ lies in [−½, n − ½]. `clamp` clips to [0, 1]: from u = 0
    outwards every level reads only its edge texel (both taps of x ≤ −½
    clamp to it), and likewise from u = 1. `mirror` folds u into [0, 1]
    (`fold`) and is then `clamp`: the mirrored half's taps at x are the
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
    # weight that falls inside a level (`Level.bilinear`).
    u_edge: Array | None = None
    v_edge: Array | None = None

    @staticmethod
    def of(uv, wrap) -> "Point":
        """`Point.wrapped` of stacked `(..., 2)` uv."""
        return Point.wrapped(uv[..., 0], uv[..., 1], wrap)

    @staticmethod
    def wrapped(u, v, wrap) -> "Point":
        """The point (u, v) for lookups with `wrap`, see the class."""
        if wrap == "repeat":
            return Point(u - jnp.floor(u), v - jnp.floor(v))
        if wrap == "mirror":
            return Point(fold(u), fold(v))
        clamped = Point(jnp.clip(u, 0, 1), jnp.clip(v, 0, 1))
        if wrap == "clamp":
            return clamped
        u, v = jnp.clip(u, -1, 2), jnp.clip(v, -1, 2)
        return Point(clamped.u, clamped.v, jnp.minimum(u, 1 - u), jnp.minimum(v, 1 - v))


def fold(w):
    """w mod 2 reflected into [0, 1]: 2 − w on (1, 2), exactly (Sterbenz), the identity on [0, 1]."""
    w = w - 2 * jnp.floor(w / 2)
    return jnp.where(w > 1, 2 - w, w)


def tap_pair(i, n, wrap):
    """Indices in [0, n) of the taps i, i + 1 of a `Point`'s coordinate (rows; columns of several channels).

    i is ⌊u·n − ½⌋ with u as `Point` leaves it: in [−1, n − 1], so one
    operation brings each tap into the period (`repeat`) or onto the edge
    (`clamp`, and `border` and `mirror`, which `Level.bilinear` and
    `Point` reduce to it) (docs/performance.md, "Taps in one period").
    """
    if wrap == "repeat":
        # Only the first tap can fall below the period, only the second past it.
        return [jnp.where(i < 0, i + n, i), jnp.where(i + 1 >= n, i + 1 - n, i + 1)]
    return [jnp.maximum(i, 0), jnp.minimum(i + 1, n - 1)]


def column_pair(i, t, n, wrap):
    """The first column s of a row's contiguous tap pair (s, s + 1) and the weight of s + 1 (one channel).

    Bilinear along the row is a + t'(b − a) of texels a, b at columns s and
    s + 1, where column n is the row's apron, a copy of column 0 (`MipMap`).
    For i = ⌊x⌋ in [−1, n − 1] (`tap_pair`) and t = x − i: `repeat` moves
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


def bilinear_at(mipmap, level, uv, wrap, border):
    """Bilinear on level `level` (int32, any shape) of `mipmap` at stacked `(..., 2)` uv."""
    return Level.at(mipmap, level).bilinear(Point.of(uv, wrap), wrap=wrap, border=border)


def trilinear_levels(mipmap, lam):
    """The two levels ⌊λ⌋, ⌊λ⌋ + 1 of a trilinear lookup and the blend λ − ⌊λ⌋ (differentiable in λ)."""
    lower = jnp.floor(lam)
    t = lam - lower
    lower = lower.astype(jnp.int32)
    last = mipmap.num_levels - 1
    first = Level.at(mipmap, lower)
    # The next level starts where this one ends: arithmetic, not a second table lookup.
    offset = jnp.where(lower < last, first.end(), first.offset)
    second = Level.at(mipmap, jnp.minimum(lower + 1, last), offset)
    return first, second, t


def trilinear_at(levels, point, wrap, border, *, pairs=True):
    """Bilinear on both levels of `trilinear_levels` at a `Point`, blended (`pairs`: as `Level.bilinear`)."""
    lower, upper, t = levels
    a = lower.bilinear(point, wrap=wrap, border=border, pairs=pairs)
    b = upper.bilinear(point, wrap=wrap, border=border, pairs=pairs)
    return a + weighted(t, b - a)


def where_needed(needed, branch, zero):
    """`branch()` where some point needs it, else `zero` — skipped at run time when none does.

    In the `lax.cond`, XLA computes the branch's operands once instead of
    fusing them into its texel gathers (docs/performance.md, "Work in
    lax.cond"); results, jit, vmap (where it becomes a select) and
    reverse-mode gradients are unchanged.
    """
    return jax.lax.cond(jnp.any(needed), branch, lambda: zero)

