"""Projective maps of the plane (homographies): closed forms, estimation, application.

Convention (see `docs/conventions.md`): a homography is a 3×3 matrix acting on
column vectors, named `dst_from_src`, so `[x, y, w]ᵀ = H [u, v, 1]ᵀ` and
composition cancels frames: `a_from_c = a_from_b @ b_from_c`. Points are
`(x, y)` = (column, row) in pixels with pixel centres on the integers, as in
OpenCV's `getPerspectiveTransform` and scikit-image's `ProjectiveTransform`.

Homographies are *oriented* (Stolfi, "Oriented Projective Geometry", 1991): H
and −H are different maps, and the sign of w says on which side of the
horizon a point lies. Functions here keep the sign: inverses are true
inverses (not adjugates of either sign), and normalization divides by
`|H[2, 2]|`, never by the signed value.
"""

import functools
import operator

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Bool, Float

from ._checks import as_shaped, check_shape, float_dtype, over_points
from ._compile import compile_once
from ._numerics import safe_divide, safe_sqrt

# `quad_is_valid`'s default tolerance on the sine of a turn, in units of ε:
# each cross product of edges rounds with a relative error of a few ε, and
# 64 ε leaves room for the edges' own rounding without accepting a visibly
# degenerate quad (sin 7.6e-6 rad in float32).
QUAD_RTOL_IN_EPS = 64


def _det2(a, b, c, d):
    """|a b; c d| = ad − bc."""
    return a * d - b * c


# The closed forms below work on a 3×3 matrix as a tuple of rows of scalars
# (arrays of the batch shape under vmap) and stack only at the end: XLA then
# fuses a whole batched quad → H into one elementwise loop, where stacked
# (…, 3, 3) intermediates, `jnp.cross` and a 3×3 matmul each became kernels
# of their own (2× slower at 10,000 quads).


def _rows(H):
    return tuple(tuple(H[i, j] for j in range(3)) for i in range(3))


def _matmul(A, B):
    return tuple(tuple(sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)) for i in range(3))


def _flat(rows):
    """The nine entries as one vector, by a single stack (a stack of stacked rows ran ~1.5× slower)."""
    return jnp.stack([entry for row in rows for entry in row])


def _scaled(rows, s):
    return tuple(tuple(s * entry for entry in row) for row in rows)


def _cofactors(H):
    """The cofactor matrix C of H: row i is the cross product of rows i+1 and i+2.

    adj(H) = Cᵀ = det(H) H⁻¹ (Wolberg's A′ is the same matrix for row vectors),
    and det(H) = H₀ · C₀.
    """

    def cross(a, b):
        return (_det2(a[1], a[2], b[1], b[2]), _det2(a[2], a[0], b[2], b[0]), _det2(a[0], a[1], b[0], b[1]))

    return tuple(cross(H[(i + 1) % 3], H[(i + 2) % 3]) for i in range(3))


def _oriented_adjugate(H):
    """sign(det H) · adj(H): H⁻¹ up to a positive factor; zero where H is singular."""
    cof = _cofactors(H)
    sign = jnp.sign(sum(H[0][k] * cof[0][k] for k in range(3)))
    return _scaled(tuple(zip(*cof)), sign)


# Below this many ulps of ‖H‖, H[2, 2] counts as 0 in `normalize_homography`.
# Genuine homographies stay far above it: a translation t gives |H[2, 2]| / ‖H‖
# ≈ 1/t, 2e-6 at t = 5·10⁵ px, the float32 floor (16 ε ≈ 1.9e-6).
H22_RELATIVE_FLOOR = 16


def _normalized(H):
    """`normalize_homography` of a matrix given as rows of scalars.

    The nine entries are stacked once into a flat vector, and the scale is
    computed from that vector: written on the scalars, XLA recomputed every
    entry in each consumer (the Frobenius norm, the reciprocal, each output
    entry), 1.8× slower at 10,000 quads.
    """
    m = _flat(H)
    s = jnp.abs(m[8])
    norm = safe_sqrt(jnp.sum(m * m))
    # H[2, 2] within rounding of 0 relative to H is 0: dividing by it would
    # blow the entries up to 1/ε (a DLT whose true H[2, 2] is 0 returned
    # entries of 1e15), so those matrices take the unit norm.
    front = s > H22_RELATIVE_FLOOR * jnp.finfo(m.dtype).eps * norm
    scale = jnp.where(front, s, norm)
    out = m * safe_divide(jnp.ones_like(scale), scale)
    # H[2, 2] / |H[2, 2]| is ±1 exactly, but the reciprocal may be an ulp off:
    # set the entry (its derivative is 0 either way).
    return jnp.where(front, out.at[8].set(jnp.sign(m[8])), out).reshape(3, 3)


def normalize_homography(H: Float[ArrayLike, "3 3"]) -> Float[Array, "3 3"]:
    """Scale H by a positive factor so that `H[2, 2] = ±1`, keeping its orientation.

    Where `H[2, 2] = 0` (the source origin maps to infinity), or is within
    rounding of 0 — |H[2, 2]| ≤ 16 ε ‖H‖_F, ε of the dtype — H is scaled to
    unit Frobenius norm instead, its orientation kept, so the result stays
    bounded whatever H[2, 2] is; a zero matrix stays zero.
    """
    H = as_shaped("H", H, (3, 3))
    return _normalized(_rows(H.astype(float_dtype(H=H))))


def _check_quad(name, quad):
    quad = as_shaped(name, quad, (4, 2))
    return quad.astype(float_dtype(**{name: quad}))


def _turns(corners, rtol):
    """The four turns of a quad (corners as scalars `(x, y)`): each `(cross, bound)`.

    Turn k is (c_k, c_{k+1}, c_{k+2}), cross = e_k × e_{k+1} of the edges
    e_k = c_{k+1} − c_k, and bound = rtol |e_k| |e_{k+1}|: |cross| ≤ bound is
    a straight turn (three collinear corners), to a sine of rtol. The four
    turns are the four triples of corners.
    """
    edges = [(b[0] - a[0], b[1] - a[1]) for a, b in zip(corners, corners[1:] + corners[:1])]
    length = [jnp.sqrt(ex * ex + ey * ey) for ex, ey in edges]
    return [
        (ax * by - ay * bx, rtol * la * lb)
        for (ax, ay), (bx, by), la, lb in zip(edges, edges[1:] + edges[:1], length, length[1:] + length[:1])
    ]


def _three_collinear(corners):
    """Whether some three of the four corners are collinear, within `quad_is_valid`'s default tolerance."""
    rtol = QUAD_RTOL_IN_EPS * jnp.finfo(corners[0][0].dtype).eps
    return functools.reduce(operator.or_, [jnp.abs(cross) <= bound for cross, bound in _turns(corners, rtol)])


def _heckbert(quad):
    """Rows of `square_to_quad(quad)` (see there); the zero matrix where three corners are collinear."""
    corners = _rows_of_quad(quad)
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = corners
    dx1, dy1 = x1 - x2, y1 - y2
    dx2, dy2 = x3 - x2, y3 - y2
    dx3, dy3 = x0 - x1 + x2 - x3, y0 - y1 + y2 - y3
    den = _det2(dx1, dx2, dy1, dy2)
    a13 = safe_divide(_det2(dx3, dx2, dy3, dy2), den)
    a23 = safe_divide(_det2(dx1, dx3, dy1, dy3), den)
    # Row-vector matrix M exactly as published ...
    M = (
        (x1 - x0 + a13 * x1, y1 - y0 + a13 * y1, a13),
        (x3 - x0 + a23 * x3, y3 - y0 + a23 * y3, a23),
        (x0, y0, jnp.ones_like(x0)),
    )
    # ... and the one transpose to the column-vector convention.
    H = tuple(zip(*M))
    # D = 0 is corners 1, 2, 3 collinear; any other three collinear corners
    # give a finite but rank-deficient M, which would map a corner to a
    # point (and a warp would smear it): neither is a homography.
    degenerate = (den == 0) | _three_collinear(corners)
    return _scaled(H, jnp.where(degenerate, 0, 1).astype(x0.dtype))


def _rows_of_quad(quad):
    return tuple((quad[k, 0], quad[k, 1]) for k in range(4))


def square_to_quad(quad: Float[ArrayLike, "4 2"]) -> Float[Array, "3 3"]:
    """The homography `quad_from_square` taking the unit square to a quadrilateral.

    Heckbert's closed form (Heckbert 1989, §2.2.3; Wolberg 1990, §3.4.2), as
    published for row vectors `[x, y, w] = [u, v, 1] · M`: with

        Δx1 = x1 − x2,  Δx2 = x3 − x2,  Δx3 = x0 − x1 + x2 − x3  (same for y),
        D   = |Δx1 Δx2; Δy1 Δy2|,
        a13 = |Δx3 Δx2; Δy3 Δy2| / D,   a23 = |Δx1 Δx3; Δy1 Δy3| / D,
        a11 = x1 − x0 + a13 x1,  a21 = x3 − x0 + a23 x3,  a31 = x0,
        a12 = y1 − y0 + a13 y1,  a22 = y3 − y0 + a23 y3,  a32 = y0,  a33 = 1,

    and H = Mᵀ (the one transpose between the two conventions). There is no
    affine branch: at Δx3 = Δy3 = 0 the projective expression gives a13 = a23 = 0
    and equals the affine form, with the right gradients (a branch would give
    ∂a13/∂x0 = 0 at every parallelogram, where it is in fact Δy2/D).

    **Arguments:**
    - `quad`: corners `(4, 2)`, images of the square's (0,0), (1,0), (1,1), (0,1).

    **Returns:** H with `H[2, 2] = 1`. A quad with any three corners collinear
    (to the rounding tolerance of `quad_is_valid`: the sine of a turn within
    64 ε), repeated corners among them, has no homography: there the zero
    matrix is returned, which every function of jaxtex treats as mapping nothing
    (w = 0, so points are invalid and warps give their border value), with
    zero gradients. `quad_is_valid` tells these and the other bad quads apart.
    """
    H = _heckbert(_check_quad("quad", quad))
    return _flat(H).reshape(3, 3)


def invert_homography(H: Float[ArrayLike, "3 3"]) -> Float[Array, "3 3"]:
    """The oriented inverse `src_from_dst` of `dst_from_src`, normalized.

    By the adjugate: H⁻¹ = adj(H) / det(H), in closed form (no LU, which
    batches badly on the CPU). Dividing by det(H), not just taking adj(H), is
    what keeps the orientation: adj(H) is −H⁻¹ (up to a positive factor)
    whenever det(H) < 0. The result is scaled by a positive factor so that
    its [2, 2] entry is ±1. A singular H (det = 0) gives the zero matrix.
    """
    H = as_shaped("H", H, (3, 3))
    float_dtype(H=H)
    # Only the sign of det survives the positive normalization.
    return _normalized(_oriented_adjugate(_rows(H)))


def quad_to_square(quad: Float[ArrayLike, "4 2"]) -> Float[Array, "3 3"]:
    """The homography `square_from_quad`: the inverse of `square_to_quad(quad)`.

    Wolberg's case 2: the adjugate of the square-to-quad matrix (his A′),
    oriented by det and normalized so that `H[2, 2] = ±1`: the quad's points
    map in front (w > 0), and `H[2, 2] = −1` where the origin of the quad's
    plane lies beyond the horizon (e.g. a trapezoid whose sides meet between
    the origin and the quad).
    """
    return _normalized(_oriented_adjugate(_heckbert(_check_quad("quad", quad))))


def quad_to_quad(src_quad: Float[ArrayLike, "4 2"], dst_quad: Float[ArrayLike, "4 2"]) -> Float[Array, "3 3"]:
    """The homography `dst_from_src` taking `src_quad`'s corners to `dst_quad`'s.

    Composed through the parameter square: `dst_from_square @ square_from_src`
    (Heckbert 1989, §2.2.3). Normalized so that `H[2, 2] = ±1`. This is what
    `cv2.getPerspectiveTransform(src, dst)` and kornia's
    `get_perspective_transform` compute.
    """
    src_quad = _check_quad("src_quad", src_quad)
    dst_quad = _check_quad("dst_quad", dst_quad)
    dtype = jnp.result_type(src_quad, dst_quad)
    src_quad, dst_quad = src_quad.astype(dtype), dst_quad.astype(dtype)
    # square_from_src is needed only up to a positive factor: the final
    # normalization fixes the scale.
    return _normalized(_matmul(_heckbert(dst_quad), _oriented_adjugate(_heckbert(src_quad))))


def apply_homography(
    H: Float[ArrayLike, "3 3"], points: Float[ArrayLike, "*batch 2"], *, return_valid: bool = False
) -> Float[Array, "*batch 2"] | tuple[Float[Array, "*batch 2"], Bool[Array, "*batch"]]:
    """Map points `(..., 2)` through `H`: `(x, y) = (H₀·p / H₂·p, H₁·p / H₂·p)`, p = (u, v, 1).

    Where w = H₂·p ≤ 0 the point lies at or beyond the horizon of the oriented
    map. Such points are *invalid*: their coordinates are still the projective
    ones (the mirror image for w < 0, zero for w = 0) and finite, with finite
    gradients, but they do not describe a point in front. Pass
    `return_valid=True` to get the mask of valid points as a second output:
    w > 0 and both coordinates finite (a NaN or inf in `H` or a point, or an
    overflow, makes the point invalid).
    """
    H = as_shaped("H", H, (3, 3))
    points = as_shaped("points", points, (2,), leading=True)
    dtype = float_dtype(H=H, points=points)
    H, points = H.astype(dtype), points.astype(dtype)
    u, v = points[..., 0], points[..., 1]
    x = H[0, 0] * u + H[0, 1] * v + H[0, 2]
    y = H[1, 0] * u + H[1, 1] * v + H[1, 2]
    w = H[2, 0] * u + H[2, 1] * v + H[2, 2]
    out = jnp.stack([safe_divide(x, w), safe_divide(y, w)], axis=-1)
    if not return_valid:
        return out
    # An infinite w (an inf in H's last row) sends the point to 0: finite, yet invalid.
    return out, (w > 0) & jnp.isfinite(w) & jnp.isfinite(out[..., 0]) & jnp.isfinite(out[..., 1])


def orient_homography(
    H: Float[ArrayLike, "3 3"],
    points: Float[ArrayLike, "n 2"],
    *,
    weights: Float[ArrayLike, " n"] | None = None,
) -> Float[Array, "3 3"]:
    """Choose the sign of a homography known only up to scale so that `points` lie in front.

    Returns ±H, normalized (`H[2, 2] = ±1`), with the sign that makes the
    (weighted) majority of `points` map with w > 0 — for points that are
    all in front of either H or −H, that is all of them.
    """
    H = as_shaped("H", H, (3, 3))
    points = as_shaped("points", points, (None, 2))
    arrays = {"H": H, "points": points} | ({} if weights is None else {"weights": weights})
    H = H.astype(float_dtype(**arrays))
    w = H[2, 0] * points[:, 0] + H[2, 1] * points[:, 1] + H[2, 2]
    votes = jnp.sign(w)
    if weights is not None:
        weights = as_shaped("weights", weights, (points.shape[0],))
        # Each point votes with its weight (sign(w · weight) would be a plain count).
        votes = votes * weights
    sign = jnp.where(jnp.sum(votes) < 0, -1.0, 1.0).astype(H.dtype)
    return normalize_homography(sign * H)


def quad_is_valid(quad: Float[ArrayLike, "4 2"], *, rtol: float | None = None) -> Bool[Array, ""]:
    """Whether a quadrilateral is strictly convex, so that a homography maps the
    square onto it with every interior point in front (w > 0).

    Every turn `(c_{k+1} − c_k) × (c_{k+2} − c_{k+1})` must have the same strict
    sign (clockwise or counter-clockwise, both allowed: the latter is a
    mirror), beyond `rtol` times the two edge lengths — the sine of the turn
    angle. False for three collinear corners, repeated corners, a bow-tie
    (self-intersecting) or a concave quad. Works under jit and vmap.

    `rtol` defaults to 64 ε of the dtype (`QUAD_RTOL_IN_EPS`: rounding in the cross products).
    """
    quad = _check_quad("quad", quad)
    rtol = QUAD_RTOL_IN_EPS * jnp.finfo(quad.dtype).eps if rtol is None else rtol
    turns = _turns(_rows_of_quad(quad), rtol)
    left = functools.reduce(operator.and_, [cross > bound for cross, bound in turns])
    right = functools.reduce(operator.and_, [cross < -bound for cross, bound in turns])
    return jnp.all(jnp.isfinite(quad)) & (left | right)


def hartley_normalization(points: Float[Array, "n 2"], weights: Float[Array, " n"]) -> Float[Array, "3 3"]:
    """The similarity T with T·points centred at the origin, weighted RMS distance √2 (Hartley 1997).

    T = [[s, 0, −s m_x], [0, s, −s m_y], [0, 0, 1]], m the weighted centroid and
    s = √2 / RMS distance from m (s = 1 where all points coincide). Shared by
    the DLT here and the fits of `jaxtex/_fit.py` (an internal name, not
    re-exported by `jaxtex`).
    """
    wsum = jnp.sum(weights)
    centre = safe_divide(jnp.sum(weights[:, None] * points, axis=0), wsum)
    # (centre[None]: explicit, so that it runs under jax_numpy_rank_promotion="raise")
    d2 = safe_divide(jnp.sum(weights * jnp.sum((points - centre[None]) ** 2, axis=1)), wsum)
    # A positive RMS radius exists for any set of two or more distinct points;
    # all points equal is degenerate anyway (the DLT reports it through `result`).
    scale = safe_divide(jnp.sqrt(2.0), jnp.sqrt(jnp.where(d2 > 0, d2, 1.0)), where=d2 > 0, fallback=1.0)
    zero = jnp.zeros((), points.dtype)
    one = jnp.ones((), points.dtype)
    return jnp.stack(
        [
            jnp.stack([scale, zero, -scale * centre[0]]),
            jnp.stack([zero, scale, -scale * centre[1]]),
            jnp.stack([zero, zero, one]),
        ]
    )


# The DLT's null vector, without an SVD.
#
# With p = (x, y, 1) a normalized source point and (x′, y′) its normalized
# destination, the two rows of A are [0ᵀ, −pᵀ, y′pᵀ] and [pᵀ, 0ᵀ, −x′pᵀ], so
# the 9 × 9 normal matrix M = Aᵀ W A has four distinct 3 × 3 blocks,
#
#     M = [ S    0   −Bx ]     S  = Σ w p pᵀ,          Bx = Σ w x′ p pᵀ,
#         [ 0    S   −By ]     By = Σ w y′ p pᵀ,       C  = Σ w (x′² + y′²) p pᵀ,
#         [ −Bx −By   C  ],
#
# 24 sums over the points (`_moments`). Everything below is small arithmetic
# on those sums, in short loops: under vmap it is elementwise over the batch,
# where a batched SVD, eigh or LU ran one small LAPACK call per problem (and
# vmapped batched solves have deadlocked XLA:CPU at batch ≥ 8192). Solves
# with M are only ever needed in the gauge h₉ = 1 (the normalized H[2, 2],
# proportional to w at the source centroid: positive when the points lie in
# front), i.e. with M's leading 8 × 8 block M₁₁, by its Cholesky factor
# (`_gauge_factor`, `_gauge_solve`).

# The shift of M₁₁ in the gauge solves (and their pivot floor), in ε of the
# dtype times trace(M₁₁): it keeps them finite and the refinement's steps
# bounded where M₁₁ is singular (collinear or too few points), and cannot
# bias the result, the fixed point of a refinement whose residuals do not
# involve the solve; it only slows it by reg / λ_min(M₁₁) per step.
GAUGE_REGULARIZATION_IN_EPS = 1
# Refinement steps after the gauge solution. Each shrinks the error by about
# ρ / λ_min(M₁₁) + ε cond(M₁₁), ρ the least-squares residual: one step
# reaches the rounding floor for exact data, three leave noisy data (the
# tests' 0.05 px noise) at float64's rounding, matching scikit-image's SVD to
# 1e-11 (docs/performance.md, "Batched DLT").
DLT_REFINEMENT_STEPS = 3


def _point_columns(p, q):
    one = jnp.ones_like(p[:, 0])
    return (p[:, 0], p[:, 1], one), q[:, 0], q[:, 1]


def _moments(p, q, w):
    """S, Bx, By, C (see above), stacked on the last axis: `(3, 3, 4)`.

    Sums of per-point scalars, one sum per distinct entry: under vmap they
    fuse into loops over the points, where a stacked `(n, 3, 3, 4)` product
    ran 8× slower at 10,000 problems.
    """
    P, xq, yq = _point_columns(p, q)
    factors = (w, w * xq, w * yq, w * (xq * xq + yq * yq))
    pairs = [(a, b) for a in range(3) for b in range(a, 3)]
    upper = {(a, b, k): jnp.sum(f * P[a] * P[b]) for k, f in enumerate(factors) for a, b in pairs}
    entries = [upper[min(a, b), max(a, b), k] for a in range(3) for b in range(3) for k in range(4)]
    return jnp.stack(entries).reshape(3, 3, 4)


def _normal_product(p, q, w, h):
    """`(Aᵀ W A h, Σ w (A h)²)` from the per-point residuals A h, for h of shape `(9,)`.

    Never through M: the residuals' rounding is a small perturbation of A
    (backward stable), so a fixed point of the refinement is as accurate as
    the SVD of A, where rounding in M (any product M h) costs cond(A)².
    """
    P, xq, yq = _point_columns(p, q)
    a, b, c = (sum(h[3 * i + j] * P[j] for j in range(3)) for i in range(3))
    # The barrier keeps XLA from factoring h out of the sums below, which
    # turns them back into M h (nearly collinear points in float64 then
    # stalled at 1e-7 where the residuals reach 1e-11).
    rx, ry = jax.lax.optimization_barrier((yq * c - b, a - xq * c))
    coefficients = (w * ry, -w * rx, w * (yq * rx - xq * ry))
    g = jnp.stack([jnp.sum(k * P[j]) for k in coefficients for j in range(3)])
    return g, jnp.sum(w * (rx * rx + ry * ry))


def _normal_matrix(moments):
    """M (9 × 9) from its blocks (see above)."""
    S, Bx, By, C = (moments[..., k] for k in range(4))
    zero = jnp.zeros_like(S)
    return jnp.block([[S, zero, -Bx], [zero, S, -By], [-Bx, -By, C]])


def _gauge_factor(moments):
    """The Cholesky factor L of K = M₁₁ + reg·I, M₁₁ the leading 8 × 8 block of M, and reg.

    Stable without pivoting as K is positive definite: the computed L is
    exact for K plus a perturbation of ε‖K‖, whatever K's conditioning (an
    elimination by the explicit inverse of the 3 × 3 block S was not: nearly
    collinear points stalled the refinement at 1e-7). reg is
    `GAUGE_REGULARIZATION_IN_EPS` ε of trace(M₁₁); a pivot that rounding
    takes below it is raised to it, and a zero pivot (no weight at all) gives
    zero rows. A loop over the columns, each an elementwise product and sum
    (no LAPACK call, no batched dot under vmap): unrolled, the factor and
    its solves made the DLT's program compile 4× longer than the SVD's.
    """
    M11 = _normal_matrix(moments)[:8, :8]
    reg = GAUGE_REGULARIZATION_IN_EPS * jnp.finfo(M11.dtype).eps * jnp.trace(M11)
    K = M11 + reg * jnp.eye(8, dtype=M11.dtype)
    below = jnp.arange(8)

    def column(j, L):
        # L's columns j and beyond are still zero, so the sum runs over k < j.
        c = K[:, j] - jnp.sum(L * L[j][None, :], axis=1)
        pivot = jnp.maximum(c[j], reg)
        return L.at[:, j].set(
            jnp.where(below >= j, c, 0) * safe_divide(1.0, jnp.sqrt(pivot), where=pivot > 0)
        )

    return jax.lax.fori_loop(0, 8, column, jnp.zeros_like(K)), reg


def _gauge_solve(L, e):
    """K⁻¹ e = L⁻ᵀ L⁻¹ e for e of shape `(8,)`, by forward then back substitution.

    Loops over the rows; the entries not yet solved are zero, so each row's
    sum is over the whole row.
    """

    def forward(i, y):
        return y.at[i].set(safe_divide(e[i] - jnp.sum(L[i] * y), L[i, i]))

    def back(t, x):
        i = 7 - t
        return x.at[i].set(safe_divide(y[i] - jnp.sum(L[:, i] * x), L[i, i]))

    y = jax.lax.fori_loop(0, 8, forward, jnp.zeros_like(e))
    return jax.lax.fori_loop(0, 8, back, jnp.zeros_like(e))


def _gauge_null_vector(p, q, w):
    """The null vector of M in the gauge h₉ = 1, the Cholesky factor of K = M₁₁, and its pivot floor.

    Start: the minimizer of hᵀ M h with h₉ = 1 fixed (what kornia's "lu"
    solver computes), K z = −m₁₂, m₁₂ the first 8 entries of M's last
    column. Then refinement steps h ← h − K⁻¹ ((M − ρ) h)₁..₈ (h₉ = 1 kept), ρ
    the Rayleigh quotient, whose fixed point is the eigenvector of the
    smallest eigenvalue — the SVD's null vector, on noisy data too; the
    error shrinks by about ρ / λ_min(M₁₁) + ε cond(M₁₁) per step.
    """
    moments = _moments(p, q, w)
    factor, reg = _gauge_factor(moments)
    Bx, By, C = moments[:, 2, 1], moments[:, 2, 2], moments[:2, 2, 3]
    one = jnp.ones((1,), p.dtype)

    def step(_, z):
        h = jnp.concatenate([z, one])
        g, r2 = _normal_product(p, q, w, h)
        return z - _gauge_solve(factor, g[:8] - safe_divide(r2, jnp.sum(h * h)) * z)

    # A loop, not unrolled: its body compiles once.
    z = jax.lax.fori_loop(0, DLT_REFINEMENT_STEPS, step, _gauge_solve(factor, jnp.concatenate([Bx, By, -C])))
    return jnp.concatenate([z, one]), factor, reg


@jax.custom_jvp
def _weighted_null_vector(p, q, w):
    """The unit h minimizing `Σ_k w_k (A_k h)²` (A's rows from the normalized
    points p → q), with h₉ > 0: M's eigenvector for its smallest eigenvalue.
    """
    h = _gauge_null_vector(p, q, w)[0]
    return h / jnp.sqrt(jnp.sum(h * h))


@_weighted_null_vector.defjvp
def _weighted_null_vector_jvp(primals, tangents):
    # The eigenvector derivative of the symmetric M (Magnus & Neudecker,
    # *Matrix Differential Calculus*, ch. 8), in the gauge u = h / h₉:
    # (M₁₁ − λ) du = dλ u − (dM u)₁..₈ with du₉ = 0 and dλ = hᵀ dM h, then
    # dh = h₉ (du − h (hᵀ du)). The solve is by K = M₁₁ + reg: du ← K⁻¹ (rhs + (λ + reg) du),
    # whose fixed point solves with M₁₁ − λ. dM h is the derivative of `_normal_product`
    # at fixed h: written in the weights themselves, finite at a zero weight.
    # Undefined where the null space has dimension > 1, as h is.
    p, q, w = primals
    u, factor, reg = _gauge_null_vector(p, q, w)
    norm = jnp.sqrt(jnp.sum(u * u))
    h = u / norm
    (_, lam), (dg, _) = jax.jvp(lambda p, q, w: _normal_product(p, q, w, h), primals, tangents)
    rhs = jnp.sum(h * dg) * u[:8] - norm * dg[:8]
    shift = lam + reg
    du = jax.lax.fori_loop(0, DLT_REFINEMENT_STEPS, lambda _, du: _gauge_solve(factor, rhs + shift * du),
                           _gauge_solve(factor, rhs))  # fmt: skip
    du = jnp.concatenate([du, jnp.zeros((1,), du.dtype)])
    return h, (du - h * jnp.sum(h * du)) / norm


def check_correspondences(src, dst) -> tuple[Array, Array]:
    """`src`, `dst` as `(N, 2)` floating-point arrays with N ≥ 4, or a trace-time error saying what came.

    An integer `src` or `dst` is refused with a message for points (the cast,
    not the image's `/ 255`), naming the argument.
    """
    src = as_shaped("src", src, (None, 2))
    dst = as_shaped("dst", dst, (src.shape[0], 2))
    if src.shape[0] < 4:
        raise ValueError(f"a homography needs N >= 4 correspondences, got N = {src.shape[0]}.")
    float_dtype(src=src, dst=dst)
    return src, dst


def _four_point_homography(src, dst):
    """`homography_from_points` of four correspondences: `quad_to_quad`'s closed form, oriented.

    Four points in general position determine H, so the DLT's least squares
    has nothing to average; the closed form is its exact solution, 100× faster
    batched (docs/performance.md, "Batched DLT"), and as accurate in float32.
    The orientation vote of `orient_homography` is taken on the rows of
    scalars, before the one normalization (a stacked H cost 3× the closed form).
    """
    H = _matmul(_heckbert(dst), _oriented_adjugate(_heckbert(src)))
    votes = sum(jnp.sign(H[2][0] * x + H[2][1] * y + H[2][2]) for x, y in _rows_of_quad(src))
    return _normalized(_scaled(H, jnp.where(votes < 0, -1, 1).astype(src.dtype)))


@compile_once()
def homography_from_points(
    src: Float[ArrayLike, "n 2"],
    dst: Float[ArrayLike, "n 2"],
    *,
    weights: Float[ArrayLike, " n"] | None = None,
) -> Float[Array, "3 3"]:
    """The normalized direct linear transform (DLT): `dst_from_src` from N ≥ 4 correspondences.

    Hartley's normalized algorithm (Hartley & Zisserman, *Multiple View
    Geometry*, 2nd ed., Alg. 4.2): both point sets are moved to centroid 0
    and RMS radius √2 by similarities T, T′; each correspondence gives two
    rows of A h = 0,

        [ 0ᵀ      −w′ pᵀ   y′ pᵀ ]
        [ w′ pᵀ    0ᵀ     −x′ pᵀ ] h = 0,   p = (x, y, 1), p′ = (x′, y′, w′ = 1),

    weighted by `weights`; h minimizes Σ weight (A h)² over unit vectors —
    the last right singular vector of √weight · A, the eigenvector of
    M = Aᵀ W A for its smallest eigenvalue — and H = T′⁻¹ Ĥ T. It is computed
    without an SVD: from M's 24 distinct moments, a solve in the gauge
    Ĥ[2, 2] = 1 (M's leading 8 × 8 block, by a Cholesky factor), then three
    refinement steps whose residuals come from the points, not from M, so
    that float32 keeps the SVD's accuracy where an eigensolver of M would
    square A's condition number (docs/performance.md, "Batched DLT"). The
    result is oriented so that the source points map in front (w > 0) and
    normalized to `H[2, 2] = ±1`. Differentiable in `src`, `dst` and
    `weights`, also at a zero weight.

    Without `weights`, four points are solved by `quad_to_quad`'s closed
    form (the same unique homography; `orient_homography`'s vote on the four
    points): four points with three collinear then give the zero matrix,
    which maps nothing. With `weights` (at any N) the general path runs, so
    that a zero weight drops its point: four points with one zero weight
    leave a null space of dimension 3, of which some member is returned —
    finite, mapping the three remaining points exactly.

    Degenerate input for the general path (fewer than four points in general
    position, e.g. three collinear among four) makes the null space more than
    one-dimensional; the result is then one finite member of it (its
    derivative is undefined). The gauge Ĥ[2, 2] = 1 is w at the weighted source centroid
    (normalized), positive when the points lie in front; point sets whose
    centroid maps near the horizon are ill-conditioned for it. Use
    `jaxtex.fit_homography` for a fit with a result code.

    **Arguments:**
    - `src`, `dst`: `(N, 2)` points, N ≥ 4 (checked at trace time).
    - `weights`: optional `(N,)` non-negative weights (0 drops a point).
    """
    src, dst, given = _dlt_inputs(src, dst, weights)
    if given is None and src.shape[0] == 4:
        return _four_point_homography(src, dst)
    weights = jnp.ones(src.shape[:1], src.dtype) if given is None else given
    T_src = hartley_normalization(src, weights)
    T_dst = hartley_normalization(dst, weights)
    h = _weighted_null_vector(apply_homography(T_src, src), apply_homography(T_dst, dst), weights)
    H = _matmul(_matmul(_oriented_adjugate(_rows(T_dst)), _rows(h.reshape(3, 3))), _rows(T_src))
    H = _flat(H).reshape(3, 3)
    return orient_homography(H, src, weights=weights)


def _dlt_inputs(src, dst, weights):
    """`src`, `dst` and `weights` (or None) checked and in their common float dtype."""
    src, dst = check_correspondences(src, dst)
    dtype = float_dtype(src=src, dst=dst, **({} if weights is None else {"weights": weights}))
    if weights is not None:
        weights = jnp.asarray(weights, dtype)
        check_shape("weights", weights, (src.shape[0],))
    return src.astype(dtype), dst.astype(dtype), weights


def homography_jacobian(
    H: Float[ArrayLike, "3 3"], points: Float[ArrayLike, "*batch 2"]
) -> Float[Array, "*batch 2 2"]:
    """The Jacobian `J[..., i, j] = ∂x_i/∂u_j` of the map `u ↦ H u` at `points`, in closed form.

    With (x, y) = (X/w, Y/w): `J = (A − x ⊗ (h₂₀, h₂₁)) / w`, A the upper-left 2×2 of H.
    Zero where w = 0.
    """
    H = as_shaped("H", H, (3, 3))
    points = as_shaped("points", points, (2,), leading=True)
    dtype = float_dtype(H=H, points=points)
    H, points = H.astype(dtype), points.astype(dtype)

    def one(point):
        w = H[2, 0] * point[0] + H[2, 1] * point[1] + H[2, 2]
        mapped = apply_homography(H, point)
        return safe_divide(H[:2, :2] - jnp.outer(mapped, H[2, :2]), w)

    return over_points(one, points)


def _smallest_singular(rows, weights):
    """SVD of `√weights · rows`, padded with zero rows to at least as many rows as columns.

    A zero row changes neither AᵀA nor the right singular vectors, and lets
    `full_matrices=False` (which has a derivative rule) return all of them,
    the null vector of the 8 × 9 system of N = 4 included.
    """
    A = jnp.sqrt(weights)[:, None] * rows
    if A.shape[0] < A.shape[1]:
        A = jnp.concatenate([A, jnp.zeros((A.shape[1] - A.shape[0], A.shape[1]), A.dtype)])
    _, s, vt = jnp.linalg.svd(A, full_matrices=False)
    return s, vt


@jax.custom_jvp
def _svd_null_vector(rows, weights):
    """The unit h minimizing `Σ_k weights_k (rows_k · h)²`, up to sign: the
    eigenvector of `M = rowsᵀ diag(weights) rows` for its smallest eigenvalue.

    Computed as the last right singular vector of `√weights · rows`: the
    SVD's error grows with cond(A), `eigh(M)`'s with cond(A)². In float32
    at pixel coordinates of 10⁴ that halves the reprojection error (about
    0.005 px where `eigh` gave up to 0.012 px, past the 0.01 px asked for;
    tests/test_projective.py checks `homography_by_svd` at 10⁴ px).
    """
    return _smallest_singular(rows, weights)[1][-1]


@_svd_null_vector.defjvp
def _svd_null_vector_jvp(primals, tangents):
    # The eigenvector derivative of the symmetric M (Magnus & Neudecker,
    # *Matrix Differential Calculus*, ch. 8): dh = Σ_{j≠min} v_j (v_jᵀ dM h) / (λ_min − λ_j),
    # λ = s², with dM written in the weights themselves rather than in
    # √weights, whose derivative is infinite at a zero weight. Undefined (a
    # division by zero) where the null space has dimension > 1, as h is.
    rows, weights = primals
    drows, dweights = tangents
    s, vt = _smallest_singular(rows, weights)
    h = vt[-1]
    r, dr = rows @ h, drows @ h
    dM_h = drows.T @ (weights * r) + rows.T @ (weights * dr) + rows.T @ (dweights * r)
    lam = s * s
    others = vt[:-1]
    return h, others.T @ ((others @ dM_h) / (lam[-1] - lam[:-1]))


def homography_by_svd(
    src: Float[ArrayLike, "n 2"],
    dst: Float[ArrayLike, "n 2"],
    *,
    weights: Float[ArrayLike, " n"] | None = None,
) -> Float[Array, "3 3"]:
    """The normalized DLT of `homography_from_points`, its null vector by an SVD: the fits' start.

    Hartley's normalized points and the rows of A h = 0 as in
    `homography_from_points`; h is the last right singular vector of
    √weights · A (zero-padded to 9 rows), with the eigenvector derivative of
    AᵀA as its JVP. Same result to rounding; it runs slower batched (the
    LAPACK SVD per problem) but compiles in a quarter of the time (0.7 s
    against 2.6 s at XLA's optimization level 0), and a fit, which refines
    its start by Gauss–Newton, compiles its start once per program
    (docs/performance.md, "Batched DLT").
    """
    src, dst, weights = _dlt_inputs(src, dst, weights)
    n, dtype = src.shape[0], src.dtype
    weights = jnp.ones((n,), dtype) if weights is None else weights
    T_src = hartley_normalization(src, weights)
    T_dst = hartley_normalization(dst, weights)
    p = apply_homography(T_src, src)
    q = apply_homography(T_dst, dst)
    ph = jnp.concatenate([p, jnp.ones((n, 1), dtype)], axis=1)
    zeros = jnp.zeros_like(ph)
    rows_x = jnp.concatenate([zeros, -ph, q[:, 1:2] * ph], axis=1)
    rows_y = jnp.concatenate([ph, zeros, -q[:, 0:1] * ph], axis=1)
    rows = jnp.concatenate([rows_x, rows_y], axis=0)
    h = _svd_null_vector(rows, jnp.concatenate([weights, weights]))
    H_normalized = h.reshape(3, 3)
    H = invert_homography(T_dst) @ H_normalized @ T_src
    return orient_homography(H, src, weights=weights)
