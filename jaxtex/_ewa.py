"""Greene–Heckbert EWA: an elliptical Gaussian over the footprint, on two MIP levels (pbrt-v4's MIPMap::EWA).

The ellipse is the one of the Jacobian's two columns (in uv units, converted
to each level's texels), its minor axis clamped to the major / max_anisotropy,
the level chosen so that the minor axis spans about one texel.
"""

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array

from ._checks import check_positive_int
from ._coords import to_pixel
from ._footprint import column_norms, log2_clamped
from ._levels import Level, bilinear_at, where_needed
from ._numerics import safe_divide, safe_sqrt
from ._sampling import WRAPS, reduce_coordinate, take_rows, weighted

# Greene & Heckbert's Gaussian, as in pbrt: w(r²) = exp(−α r²) − exp(−α) on r² < 1.
EWA_ALPHA = 2.0


def _ewa_bounds(max_anisotropy: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """Static tap bounds (half-lines K_l, half-chord K_c) of EWA on its two levels.

    On the finer level the clamped minor axis m spans [1, 2) texels and the
    major a < 2·max_anisotropy; the coarser level halves both. The ellipse
    (with pbrt's unit reconstruction term) then spans at most
    √(a² + m² + 1) texels from its centre along the scan axis, and cuts each
    scan line in a chord of half-length ≤ √(2 (m² + 1)) (see `ewa_level`).
    Where the level is clamped at 0 the ellipse is only smaller.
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
    eccentric as the clamp allows. It holds for every `lod_bias`: the level
    is chosen from the biased ellipse (see `jaxtex.EWA`).
    """
    max_anisotropy = check_positive_int("max_anisotropy", max_anisotropy)
    return sum((2 * lines + 1) * (2 * chord + 1) for lines, chord in _ewa_bounds(max_anisotropy))


class _ScanForm(NamedTuple):
    """The ellipse α p² + β p q + γ q² < F in scan coordinates (p along a line, q across) around (p0, q0)."""

    alpha: Array
    beta: Array
    gamma: Array
    F: Array
    p0: Array
    q0: Array
    by_rows: Array  # lines of constant t (rows) rather than of constant s


def _scan_form(centre, d0, d1):
    """The ellipse of axes d0, d1 (texels) around `centre` (texels), with pbrt's unit reconstruction term.

    In texel coordinates (s, t) the ellipse is  A s² + B s t + C t² < 1,
        A = (d0_t² + d1_t² + 1) / F,  B = −2 (d0_s d0_t + d1_s d1_t) / F,
        C = (d0_s² + d1_s² + 1) / F,  F = A′C′ − B′²/4  (pbrt-v4, MIPMap::EWA).
    The form's matrix is adj(S + I) for S = [d0 d1][d0 d1]ᵀ, so the extent
    along t is √A′ and along s is √C′; scan along the longer one: lines of
    constant t (rows) when A′ ≥ C′.
    """
    a_ = d0[..., 1] ** 2 + d1[..., 1] ** 2 + 1
    b_ = -2 * (d0[..., 0] * d0[..., 1] + d1[..., 0] * d1[..., 1])
    c_ = d0[..., 0] ** 2 + d1[..., 0] ** 2 + 1
    by_rows = a_ >= c_
    return _ScanForm(
        alpha=jnp.where(by_rows, a_, c_),
        beta=b_,
        gamma=jnp.where(by_rows, c_, a_),
        F=a_ * c_ - b_ * b_ / 4,
        p0=jnp.where(by_rows, centre[..., 0], centre[..., 1]),
        q0=jnp.where(by_rows, centre[..., 1], centre[..., 0]),
        by_rows=by_rows,
    )


def _line_taps(level, form, q, dq, chord, wrap, border):
    """Σ w texel and Σ w over one scan line's chord taps (w = 0 outside the ellipse)."""
    fix = WRAPS[wrap][0]
    # Each line's ints broadcast against the chord axis.
    by_rows, width, height, row_length = (x[..., None] for x in (form.by_rows, level.width, level.height,
                                                                 level.row_length))  # fmt: skip
    # Chord centre: the p minimizing the form on this line.
    p_mid = form.p0 - form.beta * dq / (2 * form.alpha)
    p = jnp.round(p_mid)[..., None] + chord
    dp = p - form.p0[..., None]
    quadratic = form.alpha[..., None] * dp * dp + (form.beta * dq)[..., None] * dp
    r2 = (quadratic + (form.gamma * dq * dq)[..., None]) / form.F[..., None]
    w = jnp.where(r2 < 1, jnp.exp(-EWA_ALPHA * r2) - math.exp(-EWA_ALPHA), 0.0)
    s = jnp.where(by_rows, p, q[..., None]).astype(jnp.int32)
    t = jnp.where(by_rows, q[..., None], p).astype(jnp.int32)
    index = level.offset[..., None] + fix(t, height) * row_length + fix(s, width)
    texel = take_rows(level.mipmap.buffer, index)
    if wrap == "border":
        inside = (s >= 0) & (s < width) & (t >= 0) & (t < height)
        texel = jnp.where(inside[..., None], texel, jnp.broadcast_to(border, texel.shape))
    return jnp.sum(weighted(w, texel), axis=-2), jnp.sum(w, axis=-1)


def ewa_level(mipmap, level, uv, d0, d1, wrap, border, bounds):
    """Greene–Heckbert EWA on one level: Σ w(r²) texel / Σ w(r²) over the ellipse r² < 1 (`_scan_form`).

    Instead of pbrt's bounding box (whose area grows with the square of the
    major axis when the ellipse is diagonal), taps run along scan lines of
    the longer of s and t, each line over its chord only: lines × chord is
    bounded by the ellipse's area. A line at distance dq from the centre
    meets the ellipse iff dq² < α (the form's minimum on it is F dq²/α);
    lines that meet no point's ellipse are skipped.
    """
    lines_half, chord_half = bounds
    level = Level.at(mipmap, level)
    scale = jnp.stack([level.width, level.height], axis=-1).astype(uv.dtype)
    # Bring the centre near the level before the taps' integer conversion, as
    # `interpolate` does: periodic wraps by whole periods (the same texels,
    # gradient 1), clamp/border to just past the ellipse's reach, beyond which
    # every tap is an edge or border texel anyway. Without this, a centre
    # beyond the int32 range saturated and `repeat`/`mirror` fetched the
    # wrong texels (regression test: test_ewa_far_coordinates_wrap_periodically).
    centre = to_pixel(uv, scale)
    centre = jnp.stack(
        [
            reduce_coordinate(centre[..., 0], level.width, wrap, lines_half),
            reduce_coordinate(centre[..., 1], level.height, wrap, lines_half),
        ],
        axis=-1,
    )
    form = _scan_form(centre, d0 * scale, d1 * scale)
    chord = jnp.arange(-chord_half, chord_half + 1).reshape((1,) * (uv.ndim - 1) + (-1,))

    def line(k, carry):
        q = jnp.round(form.q0) + k - lines_half
        dq = q - form.q0

        def taps():
            total, weight_sum = _line_taps(level, form, q, dq, chord, wrap, border)
            return carry[0] + total, carry[1] + weight_sum

        return where_needed(dq * dq < form.alpha, taps, carry)

    zero = jnp.zeros(uv.shape[:-1] + (mipmap.channels,), mipmap.buffer.dtype)
    zeros = (zero, jnp.zeros(uv.shape[:-1], zero.dtype))
    total, weight_sum = jax.lax.fori_loop(0, 2 * lines_half + 1, line, zeros)
    # The ellipse contains the unit disc around the centre (the +1 term), and
    # every point lies within √½ of a texel centre, so some weight is
    # positive; the guard only keeps a non-finite footprint finite.
    return safe_divide(total, weight_sum[..., None])


def _clamped_axes(jacobian, footprint, shape, max_anisotropy):
    """The ellipse's axes (uv) and their lengths (texels), the minor grown to major / max_anisotropy.

    A zero minor axis has no direction: it takes the major's perpendicular
    (in texels, converted back to uv).
    """
    height, width = shape
    d0, d1 = jacobian[..., :, 0], jacobian[..., :, 1]
    len0, len1 = column_norms(footprint)
    swap = (len0 < len1)[..., None]
    major, minor = jnp.where(swap, d1, d0), jnp.where(swap, d0, d1)
    major_len, minor_len = jnp.maximum(len0, len1), jnp.minimum(len0, len1)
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
    return major, minor, major_len, jnp.maximum(minor_len, target)


def ewa(mipmap, u, v, footprint, *, wrap, border, max_anisotropy, lod_bias):
    """EWA on two levels, blended (pbrt-v4 MIPMap::Filter, FilterFunction::EWA), of a footprint's `entries`.

    `lod_bias` scales the ellipse by 2^lod_bias before the level and the
    magnification blend are chosen (a bias of 1 on J is no bias on 2J). The
    level then comes from the scaled minor axis, so the static tap bound
    (`ewa_tap_count`) holds for any bias: wherever the level is not clamped
    at 0 the minor axis spans [1, 2) texels of the finer level, and an
    ellipse clamped at level 0 is only smaller.
    """
    height, width = mipmap.shapes[0]
    scale = jnp.exp2(lod_bias)
    rows = [jnp.stack(footprint[:2], axis=-1), jnp.stack(footprint[2:], axis=-1)]
    footprint = jnp.stack(rows, axis=-2) * scale
    jacobian = jnp.stack([footprint[..., 0, :] / width, footprint[..., 1, :] / height], axis=-2)
    major, minor, major_len, minor_len = _clamped_axes(jacobian, footprint, (height, width), max_anisotropy)
    # Level: the clamped minor axis spans about one texel.
    lam = log2_clamped(minor_len, 0.0, mipmap.num_levels)
    lower = jnp.floor(lam)
    t = lam - lower
    lower = lower.astype(jnp.int32)
    upper = jnp.minimum(lower + 1, mipmap.num_levels - 1)
    fine_bounds, coarse_bounds = _ewa_bounds(max_anisotropy)
    uv = jnp.stack([u, v], axis=-1)
    a = ewa_level(mipmap, lower, uv, major, minor, wrap, border, fine_bounds)
    b = ewa_level(mipmap, upper, uv, major, minor, wrap, border, coarse_bounds)
    value = a + weighted(t, b - a)
    # Magnification: below a texel the Gaussian would blur, so hand over to
    # bilinear at level 0, smoothly while the major axis grows from 1 to 2 texels.
    blend = jnp.clip(log2_clamped(major_len, 0.0, 2.0), 0, 1)
    bilinear = bilinear_at(mipmap, jnp.zeros((), jnp.int32), uv, wrap, border)
    return bilinear + weighted(blend, value - bilinear)
