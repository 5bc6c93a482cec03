"""Elliptical Gaussian filtering by probes along the major axis (Feline; Mavridis & Papaioannou).

The pixel filter is a Gaussian of σ = `EWA_SIGMA` pixels around the pixel
centre. Through the footprint J (texels per pixel) its image in the texture
is the elliptical Gaussian of covariance σ² J Jᵀ: standard deviations σ s₁
along the major axis and σ s₂ along the minor, s₁ ≥ s₂ the singular values
of J. It is approximated as in Feline (McCormack et al., 1999) and in
Mavridis & Papaioannou ("High quality elliptical texture filtering on GPU",
2011): trilinear probes on a line along the major axis, at the level whose
blur matches the minor axis, weighted by a Gaussian along the line.

Each step matches a second moment, in texels of level 0, of the filter it
stands for (the level-0 bilinear reconstruction is part of both):

- the eccentricity is clamped as pbrt's EWA does: s₂ ← max(s₂, s₁ / max_anisotropy);
- the minor axis: trilinear on the box pyramid at λ = l + t has the variance
  ((1 − t) 4^l + t 4^(l+1) − 1) / 4 beyond level 0's bilinear (the box
  cascade adds (4^l − 1)/12, the level's bilinear tent 4^l/6 − 1/6). It is
  set to σ² s₂²: with q = 1 + 4σ² s₂², l = ⌊log₄ q⌋ and t = (q / 4^l − 1) / 3;
- the major axis: the probes add the rest, σ_w² = σ² (s₁² − s₂²),
  as 2K + 1 probes at k · σ_w / √M₂(K), k = −K … K, of weights
  exp(−½ (κ k / K)²) normalized, M₂(K) their variance in units of k (so that
  the probes' variance is σ_w² exactly), κ = `EWA_REACH`;
- the count: K = ⌈κ σ_w / (c √q)⌉ (c = `EWA_SPACING`; √q is the probe's
  width, two of its standard deviations); the probes then lie
  σ_w / √M₂(K) ≤ 1.52 κ σ_w / K ≤ 1.52 c √q texels apart (κ = 1.2). K grows
  with the clamped axis ratio r, as (κ / 2c) √(r² − 1) for large footprints,
  and is at most `ewa_probe_bound(max_anisotropy)`.

A zero footprint is bilinear; under magnification (s₁ ≤ 1 texel) the
bilinear reconstruction is blurred by the pixel's Gaussian, at most σ
texels wide (up to three probes, levels 0 and 1). An isotropic footprint
is one trilinear probe. The footprint comes as its four
`entries` in texels of level 0, unstacked (docs/performance.md,
"Unstacked footprints").
"""

import functools
import math

import jax.numpy as jnp
import numpy as np

from ._anisotropic import major_axis
from ._checks import check_positive_int
from ._levels import Point, trilinear_at, trilinear_levels
from ._numerics import safe_divide, safe_sqrt
from ._sampling import weighted
from ._work import sum_over_counts

# The pixel filter's standard deviation, in pixels: that of the one-pixel
# box, 1/√12, so that EWA has the box's second moments (pbrt's α = 2 is
# σ = ½, which blurs: 10 dB further from the box on benchmarks/accuracy.md's
# checkerboard).
EWA_SIGMA = 1 / math.sqrt(12)
# The probes span ±κ σ_w along the major axis (the Gaussian's weight there:
# exp(−κ²/2) = 0.49); their variance is σ_w² whatever κ (`_layout`).
EWA_REACH = 1.2
# The probes' spacing, at most about this many probe widths.
EWA_SPACING = 1.2
# ⌈x⌉ of an x within this many ulps of an integer is that integer, as in `probe_count`.
COUNT_ULPS = 16
TEXEL_TAPS_PER_PROBE = 8  # a trilinear lookup: bilinear on two levels


def ewa_probe_bound(max_anisotropy: int) -> int:
    """The static bound K_max of K (2K + 1 probes): ⌈κ √(max_anisotropy² − 1) / (2c)⌉.

    With the eccentricity clamped, s₁ ≤ A s₂ (A = max_anisotropy), so
    σ_w² ≤ σ² (A² − 1) s₂², while (c √q)² ≥ 4 c² σ² s₂²; hence
    κ σ_w / (c √q) ≤ κ √(A² − 1) / (2c), whatever the scale or `lod_bias`.
    """
    return math.ceil(EWA_REACH * math.sqrt(max_anisotropy * max_anisotropy - 1) / (2 * EWA_SPACING))


def ewa_tap_count(max_anisotropy: int) -> int:
    """The static number of texel taps one EWA lookup evaluates at most: 8 (2 K_max + 1).

    2 K_max + 1 trilinear probes (`ewa_probe_bound`), 8 texel taps each.
    Probe pairs that no point of a batch needs are skipped at run time, so
    this is a bound, reached where the footprint is as eccentric as the
    clamp allows. It holds for every `lod_bias` (see `jaxtex.EWA`).
    """
    max_anisotropy = check_positive_int("max_anisotropy", max_anisotropy)
    return TEXEL_TAPS_PER_PROBE * (2 * ewa_probe_bound(max_anisotropy) + 1)


@functools.cache
def _layout(bound: int) -> tuple[np.ndarray, np.ndarray]:
    """For K = 0 … bound: 1 / Σ_k w_k and 1 / √M₂(K) (0 for K = 0), w_k = exp(−½ (κ k / K)²), |k| ≤ K."""
    inverse_sum, inverse_spread = [1.0], [0.0]
    for count in range(1, bound + 1):
        k = np.arange(-count, count + 1)
        w = np.exp(-0.5 * (EWA_REACH * k / count) ** 2)
        inverse_sum.append(1 / w.sum())
        inverse_spread.append(1 / math.sqrt((w * k * k).sum() / w.sum()))
    return np.asarray(inverse_sum), np.asarray(inverse_spread)


def probe_count(s1, s2, bound):
    """The probes' level λ, the count K (2K + 1 probes, ≤ `bound`) and σ_w, of the clamped axes s₁ ≥ s₂."""
    q = 1 + 4 * EWA_SIGMA**2 * (s2 * s2)
    level = jnp.floor(jnp.log2(q) / 2)
    lam = level + (q * jnp.exp2(-2 * level) - 1) / 3
    sigma_w = EWA_SIGMA * safe_sqrt((s1 - s2) * (s1 + s2))
    ratio = EWA_REACH * sigma_w / (EWA_SPACING * jnp.sqrt(q))
    count = jnp.clip(jnp.ceil(ratio * (1 - COUNT_ULPS * jnp.finfo(ratio.dtype).eps)), 0, bound)
    return lam, count.astype(jnp.int32), sigma_w


def ewa(mipmap, u, v, footprint, *, wrap, border, max_anisotropy, lod_bias):
    """The elliptical Gaussian of the module docstring, of a footprint's `entries` (level-0 texels).

    `lod_bias` scales the footprint by 2^lod_bias before anything is chosen
    (a bias of 1 on J is no bias on 2J); the probe bound holds for any bias.
    Up to `ewa_probe_bound(max_anisotropy)` probe pairs run around the
    centre probe; each point runs its own K + 1 terms (the centre, then
    the pairs), in tiles of like counts (`_work.sum_over_counts`, as
    anisotropic filtering's probes). All probes share two levels.
    """
    bound = ewa_probe_bound(max_anisotropy)
    scale = jnp.exp2(lod_bias)
    footprint = tuple(entry * scale for entry in footprint)
    s1, s2, (ax, ay) = major_axis(footprint, "singular")
    # s₁ capped at the fourth root of the largest float keeps s₁², q and their
    # products finite (float32 at grazing angles: past 1.8e9 texels per pixel,
    # far beyond any pyramid's last level).
    s1 = jnp.minimum(s1, jnp.finfo(s1.dtype).max ** 0.25)
    s2 = jnp.clip(s2, s1 / max_anisotropy, s1)  # clamp the eccentricity
    lam, count, sigma_w = probe_count(s1, s2, bound)
    inverse_sum, inverse_spread = (jnp.asarray(x, u.dtype)[count] for x in _layout(bound))
    # One probe step along the major axis, in uv: σ_w / √M₂(K) texels along (ax, ay) / s₁.
    height, width = mipmap.shapes[0]
    step = safe_divide(sigma_w * inverse_spread, s1)
    du, dv = step * ax / width, step * ay / height

    def term(k, point):
        """The centre probe (k = 0), or the pair of probes k steps either side of it."""
        u, v, du, dv, count, inverse_sum, lam = point
        levels = trilinear_levels(mipmap, lam)

        def probe(k):
            # A gather per tap, as anisotropic filtering's probes (docs/performance.md, "Work in tiles").
            wrapped = Point.wrapped(u + k * du, v + k * dv, wrap)
            return trilinear_at(levels, wrapped, wrap, border, pairs=False)

        weight = jnp.exp(-0.5 * (EWA_REACH * safe_divide(k, count.astype(u.dtype))) ** 2)
        # Term 0's second probe is masked: XLA:CPU skips a select's unused
        # side per point (docs/performance.md, "Work in tiles").
        pair = probe(k) + jnp.where((k > 0)[..., None], probe(-k), 0)
        return weighted(weight * inverse_sum, pair)

    # Each point runs its own K + 1 terms, tile by tile of like counts.
    points = (u, v, du, dv, count, inverse_sum, jnp.minimum(lam, mipmap.num_levels - 1))
    return sum_over_counts(term, count + 1, points, bound + 1)
