"""Fitting mapping parameters by nonlinear least squares (optimistix).

Two fits of a homography, both through the same 8-parameter chart:

- `fit_homography`: from point correspondences, minimizing the geometric
  (transfer or symmetric) error, optionally with a robust loss and a
  RANSAC-style robust start;
- `align_images`: direct photometric alignment of two images through
  `jaxtex.warp_backward`, coarse to fine on the MIP pyramid.

**The chart.** A homography has 8 degrees of freedom but 9 entries. Both fits
work in Hartley-normalized coordinates (each point set moved by a similarity
T to centroid 0 and RMS radius √2, Hartley 1997), where the normalized map
Ĝ = T_dst H T_src⁻¹ has entries of order one whatever the pixel scale, and
parametrize Ĝ by 8 numbers δ in the tangent space of the unit sphere at the
starting point Ĝ₀ (‖Ĝ₀‖_F = 1):

    vec(Ĝ(δ)) = vec(Ĝ₀) + B δ,    B = the last 8 columns of the Householder
    reflector Q = I − 2 u uᵀ/‖u‖²,  u = vec(Ĝ₀) + sign(Ĝ₀[2,2]) e₉,

so Bᵀ vec(Ĝ₀) = 0 and BᵀB = I (a Householder chart of a homogeneous vector,
as in Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §A6.9). Why this
chart:

- In pixel coordinates the columns of the Jacobian with respect to H's
  entries differ by the square of the coordinate scale (∂r/∂h₁₃ ~ 1,
  ∂r/∂h₃₁ ~ x² ~ 10⁸ at 10⁴ px), so JᵀJ has a condition number of order 10¹⁶:
  hopeless in float32, and Levenberg–Marquardt's isotropic damping λI treats
  directions that differ by 10⁸ alike. Normalized, every column is O(1) and
  the conditioning is that of the point layout alone, for coordinates from
  10⁻³ to 10⁴ px alike.
- Fixing Ĝ[2,2] = 1 instead would break down where Ĝ[2,2] is small (strong
  perspective); the tangent chart is uniform (‖u‖² = 2 + 2|Ĝ₀[2,2]| ≥ 2 keeps
  the reflector exact) and keeps the orientation: the component along Ĝ₀
  stays 1, so Ĝ(δ) never reaches −Ĝ₀.

Each fit re-bases the chart at its start (per pyramid level for alignment).

**The end of a fit.** After optimistix's solver, one truncated Gauss–Newton
step (`_polish`) finishes directions that Levenberg–Marquardt's damping left
unconverged, and the singular values of the Jacobian there say whether the
data determine H at all; an undetermined fit returns `RESULTS.singular` and
the zero matrix, never a plausible-looking H.
"""

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, ArrayLike, Float, Int, PRNGKeyArray

from ._checks import check_option, check_shape, float_dtype
from ._coords import pixel_to_uv, uv_to_pixel
from ._mipmap import build_mipmap
from ._numerics import safe_divide, safe_sqrt
from ._projective import (
    check_correspondences,
    _hartley_normalization,
    apply_homography,
    homography_from_points,
    invert_homography,
    normalize_homography,
    orient_homography,
    quad_to_quad,
)
from ._sampling import check_image
from ._warp import warp_backward

RESULTS = optx.RESULTS


# --------------------------------------------------------------------- the chart


def _tangent_basis(G0: Array) -> Array:
    """`(9, 8)` orthonormal basis B of the tangent space of the unit sphere at vec(G0), ‖G0‖ = 1.

    The Householder reflector Q with Q vec(G0) = −σ e₉ (σ = sign G0[2,2], +1 at
    0) is symmetric and orthogonal, so its first eight columns are orthonormal
    and orthogonal to vec(G0): (Q e_j)·g = e_j·(Q g) = 0 for j < 9.
    """
    g = G0.reshape(9)
    sigma = jnp.where(g[8] < 0, -1.0, 1.0).astype(g.dtype)
    u = g.at[8].add(sigma)
    # ‖u‖² = 2 + 2|g₈| ∈ [2, 4]: never small, no cancellation.
    Q = jnp.eye(9, dtype=g.dtype) - 2 * jnp.outer(u, u) / jnp.sum(u * u)
    return Q[:, :8]


class _Chart(eqx.Module):
    """H(δ) = T_dst⁻¹ (Ĝ₀ + reshape(B δ)) T_src: the 8-parameter chart around a start."""

    G0: Array  # (3, 3), unit Frobenius norm
    basis: Array  # (9, 8)
    T_src: Array
    dst_from_T: Array  # T_dst⁻¹

    @staticmethod
    def at(H0, T_src, T_dst) -> "_Chart":
        """The chart centred on the homography H0 (pixel coordinates)."""
        return _Chart.at_normalized(T_dst @ H0 @ invert_homography(T_src), T_src, T_dst)

    @staticmethod
    def at_normalized(G0, T_src, T_dst) -> "_Chart":
        """The chart centred on Ĝ₀ (normalized coordinates)."""
        G0 = safe_divide(G0, safe_sqrt(jnp.sum(G0 * G0)))
        return _Chart(G0, _tangent_basis(G0), T_src, invert_homography(T_dst))

    def normalized(self, delta) -> Array:
        return self.G0 + (self.basis @ delta).reshape(3, 3)

    def homography(self, delta) -> Array:
        return normalize_homography(self.dst_from_T @ self.normalized(delta) @ self.T_src)


def _tolerances(dtype) -> float:
    """Default rtol = atol of the solver: √ε (3e-4 in float32, 1.5e-8 in float64).

    In the chart δ is O(1), so the solver stops once a step moves H by about
    √ε relative; the Gauss–Newton step of `_polish` then finishes the job
    (quadratically, on small residuals). Tighter tolerances only add steps
    that float32 rounding rejects: Levenberg–Marquardt then shrinks its trust
    region until the step vanishes — and under `vmap` every problem waits for
    the slowest.
    """
    return float(jnp.finfo(dtype).eps) ** 0.5


class _TypedTrustRegion(optx.AbstractSearch):
    """`optx.ClassicalTrustRegion` with its step size in the dtype of y.

    Workaround: optimistix 0.1.0 starts the trust region at `jnp.array(1.0)`,
    float64 when x64 is on, so Levenberg–Marquardt on a float32 y builds a
    damped operator of mixed dtypes and lineax refuses it.
    """

    inner: optx.ClassicalTrustRegion

    def init(self, y, f_info_struct):
        state = self.inner.init(y, f_info_struct)
        return jax.tree_util.tree_map(lambda s: s.astype(y.dtype), state)

    def step(self, first_step, y, y_eval, f_info, f_eval_info, state):
        return self.inner.step(first_step, y, y_eval, f_info, f_eval_info, state)


class _StopWhenStalled(optx.AbstractLeastSquaresSolver):
    """A Gauss–Newton-family solver that also stops when a rejected step leaves a step below tolerance.

    optimistix tests convergence only on accepted steps. At the rounding
    floor of float32 the actual reduction of a tiny step is noise, steps get
    rejected, and the trust region shrinks until the step vanishes (about a
    dozen steps; under `vmap` every problem waits for it). The step proposed
    after a rejection is already below the Cauchy tolerance there
    (|Δy| < atol + rtol·|y| componentwise), so accepting it would have ended
    the solve: stop instead. Far from the solution rejected steps are large
    and the solver goes on as before.
    """

    inner: optx.AbstractGaussNewton

    @property
    def rtol(self):
        return self.inner.rtol

    @property
    def atol(self):
        return self.inner.atol

    @property
    def norm(self):
        return self.inner.norm

    def init(self, fn, y, args, options, f_struct, aux_struct, tags):
        return self.inner.init(fn, y, args, options, f_struct, aux_struct, tags)

    def step(self, fn, y, args, options, state, tags):
        return self.inner.step(fn, y, args, options, state, tags)

    def terminate(self, fn, y, args, options, state, tags):
        done, result = self.inner.terminate(fn, y, args, options, state, tags)
        proposed = state.y_eval - y
        small = jnp.all(jnp.abs(proposed) < self.atol + self.rtol * jnp.abs(y))
        return done | ((state.num_steps_since_acceptance > 0) & small), result

    def postprocess(self, fn, y, aux, args, options, state, tags, result):
        return self.inner.postprocess(fn, y, aux, args, options, state, tags, result)


def _solver(solver, dtype):
    """The solver to use: the default Levenberg–Marquardt, with the two fixes above for Gauss–Newton types."""
    if solver is None:
        tol = _tolerances(dtype)
        solver = optx.LevenbergMarquardt(rtol=tol, atol=tol)
    if isinstance(getattr(solver, "search", None), optx.ClassicalTrustRegion):
        solver = eqx.tree_at(lambda s: s.search, solver, _TypedTrustRegion(solver.search))
    if isinstance(solver, optx.AbstractGaussNewton):
        solver = _StopWhenStalled(solver)
    return solver


def _rcond(dtype) -> float:
    """Default degeneracy threshold √ε on σ_min/σ_max of the fit's Jacobian (half the digits lost)."""
    return float(jnp.finfo(dtype).eps) ** 0.5


def _polish(residuals, delta, rcond, floor=0.0):
    """One truncated Gauss–Newton step from the solver's end point, and whether J is rank deficient.

    Levenberg–Marquardt's damping λI suppresses steps along directions whose
    singular value is ≪ √λ, so on an ill-conditioned (nearly degenerate)
    problem its step-size test can stop early along them. The Gauss–Newton
    step δ ← δ − J⁺ r, with J⁺ from the SVD of J truncated at `rcond`, is
    zero at a true minimum (Jᵀ r = 0) and finishes those directions
    otherwise; it is kept only if it lowers the loss. Degenerate: σ_min ≤
    rcond · σ_max (also for J = 0), or σ_max ≤ `floor` (a Jacobian of
    rounding noise, e.g. the photometric one of a constant image). The SVD
    is outside autodiff (its derivative is undefined at repeated singular
    values): the step corrects a converged value, whose derivative
    optimistix's implicit adjoint already gives.
    """
    J = jax.lax.stop_gradient(jax.jacfwd(residuals)(delta, None))
    r = jax.lax.stop_gradient(residuals(delta, None))
    U, s, Vt = jnp.linalg.svd(J, full_matrices=False)
    degenerate = ~(s[-1] > rcond * s[0]) | ~(s[0] > floor)
    keep = s > rcond * s[0]
    coefficients = safe_divide(U.T @ r, s, where=keep)
    polished = delta - Vt.T @ coefficients
    better = jnp.sum(residuals(polished, None) ** 2) < jnp.sum(r * r)
    return jnp.where(better & jnp.all(jnp.isfinite(polished)), polished, delta), degenerate


# ------------------------------------------------------- robust losses as data


def _huber_factor(s, c2):
    """√(ρ(s)/s) for Huber's ρ(s) = s (s ≤ c²), 2c√s − c² (s > c²); s the squared error."""
    far = s > c2
    e = jnp.sqrt(jnp.where(far, s, 1.0))
    c = jnp.sqrt(c2)
    return jnp.where(far, jnp.sqrt(jnp.where(far, 2 * c * e - c2, 1.0)) / e, 1.0)


def _cauchy_factor(s, c2):
    """√(ρ(s)/s) for Cauchy's ρ(s) = c² log(1 + s/c²), with its Taylor series 1 − t/2 + t²/3 near 0."""
    t = s / c2
    small = t < 1e-3
    t_safe = jnp.where(small, 1.0, t)
    ratio = jnp.where(small, 1 - t / 2 + t * t / 3, jnp.log1p(t_safe) / t_safe)
    return jnp.sqrt(ratio)


# robust name → √(ρ(s)/s): multiplying a residual vector of squared norm s by
# it makes its squared norm ρ(s) (Triggs et al. 2000, "Bundle adjustment — a
# modern synthesis", §4.3). The exact gradient of Σρ; the Gauss–Newton
# Hessian is that of the transformed residuals.
ROBUST_LOSSES: dict[str | None, Callable | None] = {
    None: None,
    "huber": _huber_factor,
    "cauchy": _cauchy_factor,
}

LOSSES = ("transfer", "symmetric")


# ------------------------------------------------------------ point residuals


def _point_residuals(G, p, q, loss, ratio):
    """Per-point residual vectors in normalized dst units, `(n, 2)` or `(n, 4)`.

    transfer:  π(Ĝ p̂) − q̂;
    symmetric: that and (π(Ĝ⁻¹ q̂) − p̂)·(s_dst/s_src), the backward error
    rescaled so that both halves are pixel errors times the same s_dst.
    """
    forward = apply_homography(G, p) - q
    if loss == "transfer":
        return forward
    backward = (apply_homography(invert_homography(G), q) - p) * ratio
    return jnp.concatenate([forward, backward], axis=1)


def _hypotheses(p, q, weights, key, num_hypotheses, threshold2):
    """The best of `num_hypotheses` minimal 4-point homographies and the all-point DLT (MSAC).

    Each hypothesis is the exact homography of 4 correspondences drawn
    without replacement with probability ∝ weight (Gumbel top-k, the
    Plackett–Luce sampler), by the closed form `quad_to_quad`, oriented so
    that its 4 source points lie in front. Each is scored by the truncated
    quadratic loss Σ wᵢ min(eᵢ², τ²) of MSAC (Torr & Zisserman 2000), points
    that map behind counting τ²; the lowest score wins. All in parallel: a
    fixed amount of work, no data-dependent loop.
    """
    n = p.shape[0]
    log_w = jnp.where(weights > 0, jnp.log(jnp.where(weights > 0, weights, 1.0)), -jnp.inf)
    scores = jax.random.gumbel(key, (num_hypotheses, n), p.dtype) + log_w[None, :]
    _, index = jax.lax.top_k(scores, 4)

    def minimal(idx):
        G = quad_to_quad(p[idx], q[idx])
        return orient_homography(G, p[idx])

    candidates = jax.vmap(minimal)(index)
    dlt = homography_from_points(p, q, weights=weights)
    candidates = jnp.concatenate([dlt[None], candidates], axis=0)

    def score(G):
        mapped, valid = apply_homography(G, p, return_valid=True)
        e2 = jnp.sum((mapped - q) ** 2, axis=1)
        e2 = jnp.where(valid & jnp.isfinite(e2), jnp.minimum(e2, threshold2), threshold2)
        usable = jnp.all(jnp.isfinite(G)) & jnp.any(G != 0)
        return jnp.where(usable, jnp.sum(weights * e2), jnp.inf)

    return candidates[jnp.argmin(jax.vmap(score)(candidates))]


class HomographyFit(eqx.Module):
    """The result of `jaxtex.fit_homography`.

    **Attributes:**
    - `H`: `(3, 3)` homography `dst_from_src`, oriented (the source points in
      front) and normalized to `H[2, 2] = ±1`; the zero matrix (which maps
      nothing) where no homography was determined (see `result`).
    - `rms_error`: weighted RMS geometric error of the fit in dst pixels,
      √(Σ wᵢ eᵢ² / Σ wᵢ) over all points (outliers included, no robust ρ),
      eᵢ the transfer error (`loss="transfer"`) or √((e_fwd² + e_bwd²)/2)
      (`loss="symmetric"`); `inf` for non-finite input or zero total weight.
    - `num_steps`: solver steps taken.
    - `result`: an `optimistix.RESULTS` item; `RESULTS.successful` when the fit
      converged to a well-determined homography.
    """

    H: Float[Array, "3 3"]
    rms_error: Float[Array, ""]
    num_steps: Int[Array, ""]
    result: optx.RESULTS


def _result_code(value_finite, solver_result, degenerate, finite):
    """The fit's code: bad input first, then an undetermined fit, then a non-finite value, else the solver's."""
    result = RESULTS.where(value_finite, solver_result, RESULTS.nonfinite)
    result = RESULTS.where(degenerate, RESULTS.singular, result)
    return RESULTS.where(finite, result, RESULTS.nonfinite_input)


def _report(H, result, finite, degenerate, *, throw, nonfinite, undetermined, not_converged, failed):
    """Zeros where the data gave no fit; with `throw`, the error for each failure.

    `H` is the fitted value: a homography, or any pytree of arrays (the
    fitted fields of a pose), every leaf of which becomes zeros.
    """
    nothing = (result == RESULTS.singular) | (result == RESULTS.nonfinite_input)
    H = jax.tree_util.tree_map(lambda x: jnp.where(nothing, jnp.zeros_like(x), x), H)
    if throw:
        H = eqx.error_if(H, ~finite, nonfinite)
        H = eqx.error_if(H, finite & degenerate, undetermined)
        H = eqx.error_if(H, result == RESULTS.nonlinear_max_steps_reached, not_converged)
        H = eqx.error_if(H, result != RESULTS.successful, failed)
    return H


def fit_homography(
    src: Float[ArrayLike, "n 2"],
    dst: Float[ArrayLike, "n 2"],
    *,
    weights: Float[ArrayLike, " n"] | None = None,
    init: Float[ArrayLike, "3 3"] | None = None,
    loss: str = "transfer",
    robust: str | None = None,
    scale: float | Float[ArrayLike, ""] = 1.0,
    solver: optx.AbstractLeastSquaresSolver | optx.AbstractMinimiser | None = None,
    max_steps: int = 64,
    num_hypotheses: int = 128,
    key: PRNGKeyArray | None = None,
    rcond: float | None = None,
    throw: bool = False,
) -> HomographyFit:
    """Fit the homography `dst_from_src` to correspondences by minimizing the geometric error.

    The geometric errors of Hartley & Zisserman (*Multiple View Geometry*,
    2nd ed., §4.2.2): the transfer error, whose minimizer is the
    maximum-likelihood H when only `dst` is noisy (Gaussian), and the
    symmetric transfer error, a common choice when both are noisy:

        transfer:   min_H Σᵢ wᵢ ρ(|π(H pᵢ) − qᵢ|²),
        symmetric:  min_H Σᵢ wᵢ ρ(|π(H pᵢ) − qᵢ|² + |π(H⁻¹ qᵢ) − pᵢ|²),

    π the perspective division, ρ(s) = s or a robust loss with scale c:
    Huber ρ(s) = s for s ≤ c², 2c√s − c² beyond; Cauchy ρ(s) = c² log(1 + s/c²).
    "transfer" is the one-sided error OpenCV's `findHomography` refines with
    Levenberg–Marquardt. Solved by `optimistix.least_squares` in the
    8-parameter normalized chart described in this module's docstring; the
    robust ρ enters as a residual transform rᵢ ↦ rᵢ √(ρ(sᵢ)/sᵢ).

    Start: `init` if given; else the normalized DLT over all points
    (`jaxtex.homography_from_points`) for `robust=None`; else, for a robust
    fit, the best by MSAC score of the DLT and `num_hypotheses` exact
    4-point homographies of random subsets (RANSAC-style, fixed work, drawn
    with `key`), threshold 3·`scale`.

    Outcomes (`result`, all under jit and vmap):

    | case                                                     | `result`                      | `H`       |
    | -------------------------------------------------------- | ----------------------------- | --------- |
    | converged, well determined                               | `successful`                  | the fit   |
    | not converged in `max_steps`                             | `nonlinear_max_steps_reached` | last step |
    | NaN/inf in `src`, `dst`, `weights` or `init`             | `nonfinite_input`             | zeros     |
    | undetermined: < 4 points in general position (collinear, | `singular`                    | zeros     |
    | nearly collinear, repeated), zero total weight           |                               |           |

    (optimistix's message for `singular` speaks of a linear solver; here it
    means "the data do not determine H".) "Undetermined" is measured where it
    matters, on the fit itself: the
    Jacobian J (in the normalized chart, robust weights applied) at the
    solution has σ_min(J) ≤ `rcond` · σ_max(J) — the data cannot pin down
    some direction of H. `rcond` defaults to √ε (3e-4 in float32, 1.5e-8 in
    float64): beyond it half the digits of H are noise. So a configuration
    can be undetermined in float32 and fine in float64.

    Negative weights are a caller's mistake: `eqx.error_if`. With
    `throw=True`, any outcome other than `successful` raises (via
    `eqx.error_if`, under jit too) with a message saying which.

    **Arguments:**
    - `src`, `dst`: `(N, 2)` pixel points, N ≥ 4 (trace-time check).
    - `weights`: `(N,)` non-negative weights (0 drops a point); default all 1.
    - `init`: `(3, 3)` starting homography `dst_from_src`.
    - `loss`: `"transfer"` or `"symmetric"`.
    - `robust`: `None`, `"huber"` or `"cauchy"`.
    - `scale`: the robust loss's scale c, in dst pixels (about twice the inlier noise).
    - `solver`: any optimistix least-squares solver (or minimiser); default
      `optx.LevenbergMarquardt(rtol=√ε, atol=√ε)` of the dtype. Pass
      one with `verbose=True` to watch a long fit.
    - `max_steps`: solver step limit.
    - `num_hypotheses`, `key`: the robust start's sample count and PRNG key
      (default `jax.random.key(0)`: deterministic).
    - `rcond`: the degeneracy threshold above.
    - `throw`: raise instead of returning a failure code.

    **Returns:** a `jaxtex.HomographyFit(H, rms_error, num_steps, result)`.
    """
    src, dst = check_correspondences(src, dst)
    n = src.shape[0]
    check_option("loss", loss, LOSSES)
    check_option("robust", robust, tuple(ROBUST_LOSSES))
    if not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"`max_steps` must be a positive int, got {max_steps!r}.")
    if not (isinstance(num_hypotheses, int) and num_hypotheses >= 1):
        raise ValueError(f"`num_hypotheses` must be a positive int, got {num_hypotheses!r}.")
    arrays = [src, dst] + [jnp.asarray(a) for a in (weights, init) if a is not None]
    dtype = float_dtype(*arrays)
    src, dst = src.astype(dtype), dst.astype(dtype)
    weights = jnp.ones((n,), dtype) if weights is None else jnp.asarray(weights, dtype)
    check_shape("weights", weights, (n,))
    if init is not None:
        init = jnp.asarray(init, dtype)
        check_shape("init", init, (3, 3))
    solver = _solver(solver, dtype)
    rcond = _rcond(dtype) if rcond is None else rcond
    key = jax.random.key(0) if key is None else key
    scale = jnp.asarray(scale, dtype)

    weights = eqx.error_if(
        weights, jnp.any(weights < 0), "`fit_homography(..., weights=...)` must be non-negative."
    )
    # Non-finite input: run on a harmless problem (the bad points zeroed and
    # dropped) so nothing downstream sees NaN, and report it.
    point_ok = jnp.all(jnp.isfinite(src), axis=1) & jnp.all(jnp.isfinite(dst), axis=1) & jnp.isfinite(weights)
    finite = jnp.all(point_ok)
    if init is not None:
        finite = finite & jnp.all(jnp.isfinite(init))
        init = jnp.where(jnp.isfinite(init), init, 0.0)
    src = jnp.where(point_ok[:, None], src, 0.0)
    dst = jnp.where(point_ok[:, None], dst, 0.0)
    weights = jnp.where(point_ok, weights, 0.0)
    has_weight = jnp.sum(weights) > 0

    # The chart (normalizations and start) is held constant under autodiff: the
    # minimizer in H does not depend on it, so the derivative is all in the
    # residuals, by optimistix's implicit adjoint at the solution (and a start
    # at a degenerate sample has no derivative to give).
    T_src = jax.lax.stop_gradient(_hartley_normalization(src, weights))
    T_dst = jax.lax.stop_gradient(_hartley_normalization(dst, weights))
    p = apply_homography(T_src, src)
    q = apply_homography(T_dst, dst)
    s_dst = T_dst[0, 0]
    ratio = safe_divide(s_dst, T_src[0, 0], fallback=1.0)
    c2 = (scale * s_dst) ** 2

    if init is not None:
        chart = _Chart.at(init, T_src, T_dst)
    elif robust is None:
        chart = _Chart.at_normalized(homography_from_points(p, q, weights=weights), T_src, T_dst)
    else:
        G0 = _hypotheses(p, q, weights, key, num_hypotheses, 9 * c2)
        chart = _Chart.at_normalized(G0, T_src, T_dst)
    chart = jax.lax.stop_gradient(chart)

    factor = ROBUST_LOSSES[robust]
    root_w = safe_sqrt(weights)[:, None]

    def residuals(delta, args):
        r = _point_residuals(chart.normalized(delta), p, q, loss, ratio)
        if factor is not None:
            r = r * factor(jnp.sum(r * r, axis=1), c2)[:, None]
        return (root_w * r).reshape(-1)

    delta0 = jnp.zeros((8,), dtype)
    solution = optx.least_squares(residuals, solver, delta0, max_steps=max_steps, throw=False)
    delta, degenerate = _polish(residuals, solution.value, rcond)
    H = chart.homography(delta)

    # Error in pixels: the normalized errors over s_dst.
    r = _point_residuals(chart.normalized(delta), p, q, loss, ratio) / s_dst
    per_point = jnp.sum(r * r, axis=1) / (r.shape[1] // 2)
    rms = safe_sqrt(safe_divide(jnp.sum(weights * per_point), jnp.sum(weights)))
    rms = jnp.where(finite & has_weight, rms, jnp.inf)

    result = _result_code(jnp.all(jnp.isfinite(H)), solution.result, degenerate, finite)
    H = _report(
        H,
        result,
        finite,
        degenerate,
        throw=throw,
        nonfinite="`fit_homography(src, dst, weights=..., init=...)` got non-finite (NaN or inf) input.",
        undetermined="`fit_homography(src, dst, ...)`: the correspondences do not determine a homography "
        "(fewer than four points in general position with positive weight, e.g. (nearly) collinear).",
        not_converged=f"`fit_homography(..., max_steps={max_steps})` did not converge; increase `max_steps`.",
        failed="`fit_homography(...)`: the solver failed.",
    )
    return HomographyFit(H, rms, solution.stats["num_steps"], result)


# ----------------------------------------------------------- image alignment


def _base_from_level(base_shape: tuple[int, int], level_shape: tuple[int, int]) -> Float[Array, "3 3"]:
    """The affine map (as a 3×3 homography) from a pyramid level's pixels to the base level's.

    Pixels of every level tile the same uv square (`jaxtex.build_mipmap`
    halves sides, odd ones by an area-weighted box, never cropping), so a
    level pixel and a base pixel correspond when their uv agree:
    u = (x_k + ½)/W_k = (x₀ + ½)/W₀, i.e.

        x₀ = (x_k + ½)·W₀/W_k − ½,   y₀ = (y_k + ½)·H₀/H_k − ½,

    which for exact halving (W₀ = 2^k W_k) is x₀ = (x_k + ½)·2^k − ½: level-k
    pixel j covers base pixels j·2^k … (j + 1)·2^k − 1, centred at
    j·2^k + (2^k − 1)/2. Built from `pixel_to_uv` / `uv_to_pixel`, the one
    place where the pixel-centre convention is written.

    A homography `H₀` between base levels becomes, between level-k images,
    `inv(base_from_level(a)) @ H₀ @ base_from_level(b)`.
    """

    def to_base(xy):
        return uv_to_pixel(pixel_to_uv(xy, level_shape), base_shape)

    origin = to_base(jnp.zeros(2))
    sx = to_base(jnp.array([1.0, 0.0]))[0] - origin[0]
    sy = to_base(jnp.array([0.0, 1.0]))[1] - origin[1]
    return jnp.array([[sx, 0.0, origin[0]], [0.0, sy, origin[1]], [0.0, 0.0, 1.0]])


def _image_normalization(shape, dtype):
    """The similarity taking an image's pixels to centre 0, half-size 1 (a fixed Hartley T)."""
    height, width = shape
    s = 2.0 / max(height, width)
    return jnp.array(
        [[s, 0.0, -s * (width - 1) / 2], [0.0, s, -s * (height - 1) / 2], [0.0, 0.0, 1.0]], dtype
    )


def _default_levels(shape) -> int:
    """Levels down to a coarsest side of at least 16 px (at least one level)."""
    levels = 1
    while min(shape) // 2**levels >= 16:
        levels += 1
    return levels


def _photometric_residuals(chart, template, image, to_level, from_level, filter):
    """δ ↦ m ⊙ (I(H⁻¹p) − T(p)) / √(pixels) on one pyramid level, H the level's map from the chart."""
    norm = 1 / jnp.sqrt(jnp.asarray(template.size, template.dtype))

    def residuals(delta, args):
        H = to_level @ chart.homography(delta) @ from_level
        # "clamp", not "border": a pixel straddling the image's edge then sees
        # the edge texels instead of a blend with an arbitrary border colour,
        # which would pull the fit off the truth; the mask still drops what
        # lies outside.
        warped, mask = warp_backward(
            image, H, template.shape[:2], filter=filter, wrap="clamp", return_mask=True
        )
        # The mask weighs the residuals but is held constant in the Jacobian, as
        # in Lucas–Kanade/ECC: its own derivative would reward covering fewer
        # pixels, and a textureless image would look determined by the mask's
        # edge alone.
        mask = jax.lax.stop_gradient(mask)
        return (norm * mask[..., None] * (warped - template)).reshape(-1)

    return residuals


class AlignmentFit(eqx.Module):
    """The result of `jaxtex.align_images`.

    **Attributes:**
    - `H`: `(3, 3)` homography `template_from_image` at full resolution,
      normalized to `H[2, 2] = ±1`; zeros where it is not determined.
    - `rms_error`: RMS photometric error over the covered pixels at level 0,
      √(Σ m (warped − template)² / (C Σ m)), m the coverage mask.
    - `num_steps`: `(levels,)` solver steps per pyramid level, level 0 (the
      finest) first.
    - `result`: `optimistix.RESULTS` of the finest level, or `nonfinite_input`
      / `singular` (textureless images, no overlap) / `nonfinite`.
    """

    H: Float[Array, "3 3"]
    rms_error: Float[Array, ""]
    num_steps: Int[Array, " levels"]
    result: optx.RESULTS


def align_images(
    template: Float[ArrayLike, "h w C"],
    image: Float[ArrayLike, "H W C"],
    *,
    init: Float[ArrayLike, "3 3"] | None = None,
    levels: int | None = None,
    filter: str = "bilinear",
    solver: optx.AbstractLeastSquaresSolver | optx.AbstractMinimiser | None = None,
    max_steps: int = 32,
    rcond: float | None = None,
    throw: bool = False,
) -> AlignmentFit:
    """Direct photometric alignment: the homography `template_from_image` warping `image` onto `template`.

    Minimizes the brightness-constancy error over the pixels p of the
    template that the warp covers (Lucas & Kanade 1981; Baker & Matthews,
    "Lucas–Kanade 20 years on", IJCV 2004, forwards-additive form):

        min_H Σ_p m_p(H) ‖I(H⁻¹ p) − T(p)‖²,

    with I(H⁻¹ p) and the coverage mask m from `jaxtex.warp_backward(image, H,
    template.shape[:2], filter=filter, return_mask=True)` — the residuals
    are multiplied by m, so pixels whose preimage falls outside `image`
    (or behind) contribute nothing, and partially covered ones in part.
    Solved by `optimistix.least_squares` in the 8-parameter normalized chart
    of this module, coarse to fine: on each level k of both MIP pyramids
    (coarsest first) the level-0 homography H₀ acts as
    `inv(base_from_level(template)) @ H₀ @ base_from_level(image)`
    (`_base_from_level`: x₀ = (x_k + ½)·W₀/W_k − ½, the uv convention), and
    each level starts from the previous level's fit. Large displacements need a start (`init`) within a few
    coarse-level pixels.

    Convergence: `num_steps` per level and the finest level's `result`
    (coarse levels hitting `max_steps` only hand on a rougher start).
    Undetermined fits — a textureless image, no overlap — have a
    rank-deficient Jacobian (σ_min ≤ `rcond`·σ_max, default √ε, or σ_max ≤
    `rcond`·max|pixel value|: a Jacobian of rounding noise) and give
    `RESULTS.singular` with H = 0. The mask weighs the residuals but is held
    constant in the Jacobian (as in Lucas–Kanade), so the fit is not drawn to
    cover fewer pixels. For a progress display pass a solver with
    `verbose=True` (printed from inside the jitted loop by optimistix).

    **Arguments:**
    - `template`: `(h, w, C)` reference image; `image`: `(H, W, C)` image to
      warp onto it (same C).
    - `init`: `(3, 3)` starting `template_from_image` (default identity).
    - `levels`: pyramid levels to use (default: down to a coarsest side ≥ 16 px).
    - `filter`: the warp's filter (`"bilinear"`, `"bicubic"`, ...; see `warp_backward`).
    - `solver`, `max_steps` (per level), `rcond`, `throw`: as in `jaxtex.fit_homography`.

    **Returns:** a `jaxtex.AlignmentFit(H, rms_error, num_steps, result)`.
    """
    template = check_image("template", template)
    image = check_image("image", image)
    if template.shape[2] != image.shape[2]:
        raise ValueError(
            "`template` and `image` must have the same channels, "
            f"got {template.shape[2]} and {image.shape[2]}."
        )
    if not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"`max_steps` must be a positive int, got {max_steps!r}.")
    arrays = [template, image] + ([jnp.asarray(init)] if init is not None else [])
    dtype = float_dtype(*arrays)
    template, image = template.astype(dtype), image.astype(dtype)
    H = jnp.eye(3, dtype=dtype) if init is None else jnp.asarray(init, dtype)
    check_shape("init", H, (3, 3))
    if levels is None:
        levels = min(_default_levels(template.shape[:2]), _default_levels(image.shape[:2]))
    pyramid_t = build_mipmap(template, levels=levels)
    pyramid_i = build_mipmap(image, levels=levels)
    solver = _solver(solver, dtype)
    rcond = _rcond(dtype) if rcond is None else rcond

    finite = jnp.all(jnp.isfinite(template)) & jnp.all(jnp.isfinite(image)) & jnp.all(jnp.isfinite(H))
    template = jnp.where(jnp.isfinite(template), template, 0.0)
    image = jnp.where(jnp.isfinite(image), image, 0.0)
    H = jnp.where(finite, H, jnp.eye(3, dtype=dtype))
    T_t = _image_normalization(template.shape[:2], dtype)
    T_i = _image_normalization(image.shape[:2], dtype)

    steps = [None] * levels
    any_nonfinite = jnp.array(False)
    for k in reversed(range(levels)):
        tmpl_k, img_k = pyramid_t.level(k), pyramid_i.level(k)
        tmpl_k = jnp.where(jnp.isfinite(tmpl_k), tmpl_k, 0.0)
        img_k = jnp.where(jnp.isfinite(img_k), img_k, 0.0)
        to_level = invert_homography(_base_from_level(template.shape[:2], tmpl_k.shape[:2]).astype(dtype))
        from_level = _base_from_level(image.shape[:2], img_k.shape[:2]).astype(dtype)
        # The start is held constant under autodiff (see `fit_homography`).
        chart = jax.lax.stop_gradient(_Chart.at(H, T_i, T_t))
        residuals = _photometric_residuals(chart, tmpl_k, img_k, to_level, from_level, filter)
        delta0 = jnp.zeros((8,), dtype)
        solution = optx.least_squares(residuals, solver, delta0, max_steps=max_steps, throw=False)
        delta = solution.value
        if k == 0:
            # The residuals' rounding is relative to the images' values.
            floor = rcond * jnp.maximum(jnp.max(jnp.abs(tmpl_k)), jnp.max(jnp.abs(img_k)))
            delta, degenerate = _polish(residuals, delta, rcond, floor)
        H = chart.homography(delta)
        steps[k] = solution.stats["num_steps"]
        any_nonfinite = any_nonfinite | ~jnp.all(jnp.isfinite(H))

    warped, mask = warp_backward(image, H, template.shape[:2], filter=filter, wrap="clamp", return_mask=True)
    covered = jnp.sum(mask)
    sq = jnp.sum(mask[..., None] * (warped - template) ** 2)
    rms = safe_sqrt(safe_divide(sq, covered * template.shape[2]))

    result = _result_code(~any_nonfinite, solution.result, degenerate, finite)
    rms = jnp.where(finite & (covered > 0), rms, jnp.inf)
    H = _report(
        H,
        result,
        finite,
        degenerate,
        throw=throw,
        nonfinite="`align_images(template, image, init=...)` got non-finite (NaN or inf) input.",
        undetermined="`align_images(template, image)`: the images do not determine a homography "
        "(textureless, or the warp covers too little of the template).",
        not_converged=f"`align_images(..., max_steps={max_steps})` did not converge at level 0; increase `max_steps`.",
        failed="`align_images(...)`: the solver failed.",
    )
    return AlignmentFit(H, rms, jnp.stack(steps), result)
