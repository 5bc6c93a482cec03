"""Fitting a homography to point correspondences by nonlinear least squares (optimistix).

`fit_homography` minimizes the geometric (transfer or symmetric) error,
optionally with a robust loss and a RANSAC-style robust start, in the
8-parameter normalized chart of `jaxtex/_homography_chart.py`, by the steps
shared with the other fits (`jaxtex/_least_squares.py`): check, start, solve,
polish, report.

**The end of a fit.** After optimistix's solver, one truncated Gauss–Newton
step (`polish`) finishes directions that Levenberg–Marquardt's damping left
unconverged, and the singular values of the Jacobian there say whether the
data determine H at all; an undetermined fit returns `FitResult.singular`
and the zero matrix, never a plausible-looking H.
"""

import itertools
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, ArrayLike, Bool, Float, Int, PRNGKeyArray

from ._checks import check_option, check_positive_int, check_shape, float_dtype
from ._compile import compile_once
from ._fit_result import FitResult, summary
from ._homography_chart import HomographyChart
from ._least_squares import (
    INLIER_THRESHOLD_IN_SCALES,
    OPTIONS_DOC,
    check_fit_options,
    default_rcond,
    fill_docstring,
    inlier_statistics,
    jit_doc,
    polish,
    prepare_solver,
    report,
    result_code,
    robust_weighted,
    solve,
)
from ._numerics import safe_divide, safe_sqrt
from ._projective import (
    apply_homography,
    check_correspondences,
    hartley_normalization,
    homography_by_svd,
    invert_homography,
    orient_homography,
    quad_to_quad,
)

LOSSES = ("transfer", "symmetric")

# Up to this many points, whether the data determine H is decided exactly:
# some 4 of them with positive weight and no three collinear (in src and in
# dst, to `quad_is_valid`'s tolerance of 64 ε) — C(8, 4) = 70 closed forms,
# less work than the Jacobian's SVD. Beyond it, by the Jacobian's rcond.
SUBSET_RULE_UP_TO = 8

# The robust start draws its hypotheses in chunks of this many (one vmapped
# batch per round of its while loop): enough that a typical inlier ratio
# (k ≈ 10 at w = 0.8, 19 at w = 0.7, for confidence 0.995) needs one round,
# few enough that a round is cheap when k is small.
HYPOTHESIS_CHUNK = 64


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


def _msac_score(G, p, q, weights, threshold2):
    """MSAC's truncated loss Σ wᵢ min(eᵢ², τ²) of one hypothesis (inf if unusable), and its inlier count."""
    mapped, valid = apply_homography(G, p, return_valid=True)
    e2 = jnp.sum((mapped - q) ** 2, axis=1)
    ok = valid & jnp.isfinite(e2)
    usable = jnp.all(jnp.isfinite(G)) & jnp.any(G != 0)
    loss = jnp.sum(weights * jnp.where(ok, jnp.minimum(e2, threshold2), threshold2))
    inliers = jnp.sum(ok & (e2 <= threshold2) & (weights > 0), dtype=jnp.int32)
    return jnp.where(usable, loss, jnp.inf), jnp.where(usable, inliers, 0)


def hypotheses_needed(num_inliers, num_points, confidence) -> Array:
    """The RANSAC bound k = log(1 − confidence) / log(1 − w⁴), w = num_inliers / num_points.

    The number of 4-point samples after which one free of outliers has been
    drawn with probability `confidence`, at inlier ratio w (Fischler &
    Bolles 1981; Hartley & Zisserman §4.7.1, eq. 4.18). inf for w = 0, 0 for
    w = 1. A documented internal, tested on its own.
    """
    w = safe_divide(num_inliers.astype(confidence.dtype), num_points, fallback=0.0)
    w4 = jnp.clip(w, 0.0, 1.0) ** 4
    all_in = w4 >= 1
    k = safe_divide(jnp.log1p(-confidence), jnp.log1p(-jnp.where(all_in, 0.5, w4)), fallback=jnp.inf)
    return jnp.where(all_in, 0.0, k)


def msac_start(p, q, weights, key, max_hypotheses, threshold2, confidence):
    """The best by MSAC score of the DLT and up to `max_hypotheses` minimal homographies: `(G, drawn)`.

    Each hypothesis is the exact homography of 4 correspondences drawn
    without replacement with probability ∝ weight (Gumbel top-k, the
    Plackett–Luce sampler), by the closed form `quad_to_quad`, oriented so
    that its 4 source points lie in front, and scored by the truncated
    quadratic loss Σ wᵢ min(eᵢ², τ²) of MSAC (Torr & Zisserman 2000), points
    that map behind counting τ²; the lowest score wins. Adaptive, as
    RANSAC's count: chunks of `HYPOTHESIS_CHUNK` (static shapes) are drawn
    in a `lax.while_loop` until `drawn` reaches the bound of
    `hypotheses_needed` at the best hypothesis's inlier ratio (inliers eᵢ ≤
    τ), or `max_hypotheses`. The inputs are held constant (the start has no
    derivative). A documented internal, tested on its own.
    """
    p, q, weights = jax.lax.stop_gradient((p, q, weights))
    n = p.shape[0]
    chunk = min(HYPOTHESIS_CHUNK, max_hypotheses)
    log_w = jnp.where(weights > 0, jnp.log(jnp.where(weights > 0, weights, 1.0)), -jnp.inf)
    num_points = jnp.sum(weights > 0)

    def minimal(idx):
        return orient_homography(quad_to_quad(p[idx], q[idx]), p[idx])

    def draw(state):
        round_, drawn, best, best_loss, best_inliers = state
        scores = jax.random.gumbel(jax.random.fold_in(key, round_), (chunk, n), p.dtype) + log_w[None, :]
        candidates = jax.vmap(minimal)(jax.lax.top_k(scores, 4)[1])
        loss, inliers = jax.vmap(lambda G: _msac_score(G, p, q, weights, threshold2))(candidates)
        loss = jnp.where(drawn + jnp.arange(chunk) < max_hypotheses, loss, jnp.inf)  # past the maximum
        i = jnp.argmin(loss)
        better = loss[i] < best_loss
        best = jnp.where(better, candidates[i], best)
        best_inliers = jnp.where(better, inliers[i], best_inliers)
        return round_ + 1, drawn + chunk, best, jnp.minimum(loss[i], best_loss), best_inliers

    def more(state):
        _, drawn, _, _, best_inliers = state
        return (drawn < max_hypotheses) & (drawn < hypotheses_needed(best_inliers, num_points, confidence))

    dlt = homography_by_svd(p, q, weights=weights)
    state = (jnp.int32(0), jnp.int32(0), dlt, *_msac_score(dlt, p, q, weights, threshold2))
    _, drawn, best, _, _ = jax.lax.while_loop(more, draw, state)
    return best, jnp.minimum(drawn, max_hypotheses)


class HomographyFit(eqx.Module):
    """The result of `jaxtex.fit_homography`.

    **Attributes:**
    - `H`: `(3, 3)` homography `dst_from_src`, oriented (the source points in
      front) and normalized to `H[2, 2] = ±1`; the zero matrix (which maps
      nothing) where no homography was determined (see `result`).
    - `rms_error`: weighted RMS geometric error of the fit in dst pixels over
      **all** points, √(Σ wᵢ eᵢ² / Σ wᵢ) (outliers included, no robust ρ),
      eᵢ the transfer error (`loss="transfer"`) or √((e_fwd² + e_bwd²)/2)
      (`loss="symmetric"`); `inf` for non-finite input or zero total weight.
    - `inliers`: `(N,)` boolean mask, wᵢ > 0 and eᵢ ≤ τ = 3·`scale` (the
      robust start's threshold; 3 px at the default `scale=1`, robust loss
      or not); all `False` where nothing was fitted.
    - `num_inliers`: how many; `inlier_rms_error`: the RMS of eᵢ over the
      inliers only (inf if none) — on data with outliers the error of the
      model, where `rms_error` also counts the outliers.
    - `num_steps`: solver steps taken.
    - `result`: a `jaxtex.FitResult`; `fit.result == jaxtex.FitResult.successful`
      when the fit converged to a well-determined homography.

    Printed, a fit is one line: `HomographyFit(successful, 12 steps, rms 0.41 px,
    14/20 inliers (rms 0.38 px))` (a batch or a traced fit: its result's shape).
    """

    H: Float[Array, "3 3"]
    rms_error: Float[Array, ""]
    num_steps: Int[Array, ""]
    result: FitResult
    inliers: Bool[Array, " n"]
    num_inliers: Int[Array, ""]
    inlier_rms_error: Float[Array, ""]

    def __repr__(self):
        return summary(
            "HomographyFit", self.result, self.num_steps, "px", self.rms_error, self.inliers,
            self.inlier_rms_error,
        )  # fmt: skip


# ------------------------------------------------------------ the fit's steps


class _Correspondences(NamedTuple):
    """The fit's data, cast to one float dtype; `finite`: whether all the input was finite."""

    src: Array
    dst: Array
    weights: Array
    init: Array | None
    finite: Array | bool = True
    invalid: Array | bool = False  # a negative weight

    @property
    def dtype(self):
        return self.src.dtype

    @staticmethod
    def checked(src, dst, weights, init) -> "_Correspondences":
        """Shapes and dtypes (trace time); weights default to ones."""
        src, dst = check_correspondences(src, dst)
        n = src.shape[0]
        arrays = {"src": src, "dst": dst, "weights": weights, "init": init}
        dtype = float_dtype(**{name: jnp.asarray(a) for name, a in arrays.items() if a is not None})
        src, dst = src.astype(dtype), dst.astype(dtype)
        weights = jnp.ones((n,), dtype) if weights is None else jnp.asarray(weights, dtype)
        check_shape("weights", weights, (n,))
        if init is not None:
            init = jnp.asarray(init, dtype)
            check_shape("init", init, (3, 3))
        return _Correspondences(src, dst, weights, init)

    def masked(self) -> "_Correspondences":
        """Non-finite points zeroed with weight 0, and flagged; a negative weight flagged, all weights 0.

        Bad input then runs on a harmless problem, so nothing downstream
        sees NaN, and `finite` and `invalid` report it (a returned status,
        not `eqx.error_if`: see `report`).
        """
        src, dst, weights, init = self.src, self.dst, self.weights, self.init
        invalid = jnp.any(weights < 0)
        weights = jnp.where(invalid, 0.0, weights)
        point_ok = jnp.all(jnp.isfinite(src), axis=1) & jnp.all(jnp.isfinite(dst), axis=1)
        point_ok = point_ok & jnp.isfinite(weights)
        finite = jnp.all(point_ok)
        if init is not None:
            finite = finite & jnp.all(jnp.isfinite(init))
            init = jnp.where(jnp.isfinite(init), init, 0.0)
        src = jnp.where(point_ok[:, None], src, 0.0)
        dst = jnp.where(point_ok[:, None], dst, 0.0)
        weights = jnp.where(point_ok, weights, 0.0)
        return _Correspondences(src, dst, weights, init, finite, invalid)


class _Normalized(NamedTuple):
    """The points in Hartley-normalized coordinates, with the similarities and scales that took them there."""

    p: Array  # T_src src
    q: Array  # T_dst dst
    T_src: Array
    T_dst: Array
    s_dst: Array  # T_dst's scale: normalized dst units per pixel
    ratio: Array  # s_dst / s_src, the backward error's rescaling
    c2: Array  # the robust scale², in normalized dst units

    @staticmethod
    def of(data: _Correspondences, scale) -> "_Normalized":
        """Hartley-normalize both point sets, held constant under autodiff.

        The minimizer in H does not depend on the normalization, so the
        derivative is all in the residuals, by optimistix's implicit adjoint
        at the solution.
        """
        T_src = jax.lax.stop_gradient(hartley_normalization(data.src, data.weights))
        T_dst = jax.lax.stop_gradient(hartley_normalization(data.dst, data.weights))
        p = apply_homography(T_src, data.src)
        q = apply_homography(T_dst, data.dst)
        s_dst = T_dst[0, 0]
        ratio = safe_divide(s_dst, T_src[0, 0], fallback=1.0)
        c2 = (jnp.asarray(scale, data.dtype) * s_dst) ** 2
        return _Normalized(p, q, T_src, T_dst, s_dst, ratio, c2)


def _start(data: _Correspondences, frame: _Normalized, *, robust, key, num_hypotheses, confidence):
    """The chart centred on the start: `init`, the DLT (`robust=None`), or the MSAC winner.

    Held constant under autodiff, like the normalization (a start at a
    degenerate sample has no derivative to give).
    """
    if data.init is not None:
        chart = HomographyChart.at(data.init, frame.T_src, frame.T_dst)
    elif robust is None:
        G0 = homography_by_svd(frame.p, frame.q, weights=data.weights)
        chart = HomographyChart.at_normalized(G0, frame.T_src, frame.T_dst)
    else:
        key = jax.random.key(0) if key is None else key
        threshold2 = INLIER_THRESHOLD_IN_SCALES**2 * frame.c2
        confidence = jnp.asarray(confidence, data.dtype)
        G0, _ = msac_start(frame.p, frame.q, data.weights, key, num_hypotheses, threshold2, confidence)
        chart = HomographyChart.at_normalized(G0, frame.T_src, frame.T_dst)
    return jax.lax.stop_gradient(chart)


def _residuals(chart: HomographyChart, frame: _Normalized, weights, *, loss, robust):
    """δ ↦ the solver's residual vector: per-point errors in the chart, robustified, times √w."""
    root_w = safe_sqrt(weights)[:, None]

    def residuals(delta, args):
        r = _point_residuals(chart.normalized(delta), frame.p, frame.q, loss, frame.ratio)
        return robust_weighted(r, root_w, robust, frame.c2)

    return residuals


def _checked_options(loss, robust, max_steps, num_hypotheses) -> tuple[int, int]:
    """Trace-time checks of the options: `(max_steps, num_hypotheses)` as ints."""
    check_option("loss", loss, LOSSES)
    return check_fit_options(robust, max_steps), check_positive_int("num_hypotheses", num_hypotheses)


def _solve(chart, frame: _Normalized, data: _Correspondences, *, loss, robust, solver, max_steps, rcond,
           verbose):  # fmt: skip
    """Solve in the chart, then polish: `(solution, δ, degenerate)`; `verbose` prints each step.

    Degenerate: for N ≤ `SUBSET_RULE_UP_TO`, no 4 points determine H
    (`minimal_subset_determined`); beyond, the polish's σ_min ≤ rcond·σ_max.
    """
    residuals = _residuals(chart, frame, data.weights, loss=loss, robust=robust)
    solver = prepare_solver(solver, data.dtype, progress="fit_homography" if verbose else None)
    solution = solve(residuals, solver, 8, max_steps=max_steps, dtype=data.dtype)
    delta, degenerate = polish(residuals, solution.value, default_rcond(data.dtype, rcond))
    if frame.p.shape[0] <= SUBSET_RULE_UP_TO:
        degenerate = ~minimal_subset_determined(frame.p, frame.q, data.weights)
    return solution, delta, degenerate


def minimal_subset_determined(p, q, weights) -> Array:
    """Whether some 4 of the points, all of positive weight, determine a homography exactly.

    Four correspondences determine H iff no three of the four src points and
    no three of the dst points are collinear; `quad_to_quad` tests this, to
    `quad_is_valid`'s tolerance (the sine of a turn ≤ 64 ε), and returns
    the zero matrix otherwise. The test is relative (a sine), so it is the
    same in pixels and in the normalized frame, and it is independent of how
    well conditioned the solve is: a minimal problem in general position is
    determined however badly its Jacobian is conditioned. All C(N, 4)
    subsets in parallel (N ≤ `SUBSET_RULE_UP_TO`, static).
    """
    subsets = jnp.array(list(itertools.combinations(range(p.shape[0]), 4)))

    def determines(idx):
        G = quad_to_quad(p[idx], q[idx])
        return jnp.all(weights[idx] > 0) & jnp.all(jnp.isfinite(G)) & jnp.any(G != 0)

    return jnp.any(jax.vmap(determines)(subsets))


def _pixel_errors(G, frame: _Normalized, loss) -> Array:
    """Per-point squared errors eᵢ² in dst pixels² (the normalized errors over s_dst; symmetric: the mean)."""
    r = _point_residuals(G, frame.p, frame.q, loss, frame.ratio) / frame.s_dst
    return jnp.sum(r * r, axis=1) / (r.shape[1] // 2)


def _rms_error(e2, data: _Correspondences) -> Array:
    """The weighted RMS error in dst pixels; inf for bad input."""
    rms = safe_sqrt(safe_divide(jnp.sum(data.weights * e2), jnp.sum(data.weights)))
    has_weight = jnp.sum(data.weights) > 0
    return jnp.where(data.finite & has_weight, rms, jnp.inf)


_OUTCOMES_DOC = """Outcomes (`result`, all under jit and vmap):

    | case                                                     | `result`                      | `H`       |
    | -------------------------------------------------------- | ----------------------------- | --------- |
    | converged, well determined                               | `successful`                  | the fit   |
    | not converged in `max_steps`                             | `nonlinear_max_steps_reached` | last step |
    | NaN/inf in `src`, `dst`, `weights` or `init`             | `nonfinite_input`             | zeros     |
    | undetermined: < 4 points in general position (collinear, | `singular`                    | zeros     |
    | nearly collinear, repeated), zero total weight           |                               |           |
    | a negative weight (the caller's mistake)                 | `invalid_weights`             | zeros     |

    `result` is a `jaxtex.FitResult` (compare `fit.result ==
    jaxtex.FitResult.successful`; `fit.result.message` explains). "Undetermined"
    is decided by one of two rules, by the (static) number of points N:

    - N ≤ 8 (`SUBSET_RULE_UP_TO`): exactly. H is determined iff some 4
      points of positive weight have no three collinear, in `src` and in
      `dst`, to `quad_is_valid`'s tolerance (the sine of a turn ≤ 64 ε): the
      closed form `quad_to_quad` of those four exists. So a minimal or
      near-minimal problem in general position gets its H however badly
      conditioned it is (its H is then sensitive to noise, as OpenCV's).
    - N > 8: on the fit itself. The Jacobian J (in the normalized chart,
      robust weights applied) at the solution has σ_min(J) ≤ `rcond` ·
      σ_max(J): the data cannot pin down some direction of H. `rcond`
      defaults to √ε (3e-4 in float32, 1.5e-8 in float64): beyond it half
      the digits of H are noise. So a configuration can be undetermined in
      float32 and fine in float64. (For N ≤ 8, `rcond` only truncates the
      polishing step.)

    Negative weights are a caller's mistake, and still a returned status
    (`invalid_weights`), not an exception: inside the compiled fit the
    weights are never concrete (eager calls compile too), and a run-time
    check would be a host callback, which keeps the program out of JAX's
    persistent compilation cache. With `throw=True`, any outcome other than
    `successful` raises (via `eqx.error_if`, under jit too) with a message
    saying which."""


def _messages(max_steps) -> dict[str, str]:
    """`report`'s messages for `fit_homography`."""
    return dict(
        nonfinite="`fit_homography(src, dst, weights=..., init=...)` got non-finite (NaN or inf) input.",
        undetermined="`fit_homography(src, dst, ...)`: the correspondences do not determine a homography "
        "(fewer than four points in general position with positive weight, e.g. (nearly) collinear).",
        not_converged=f"`fit_homography(..., max_steps={max_steps})` did not converge; increase `max_steps`.",
        failed="`fit_homography(...)`: the solver failed.",
        invalid=dict(invalid_weights="`fit_homography(..., weights=...)` must be non-negative."),
    )


_JIT_DOC = jit_doc(
    "fit_homography", 'robust="cauchy"', ("loss", "robust", "max_steps", "num_hypotheses", "throw", "verbose")
)
_OUTCOMES_DOC += "\n\n    " + _JIT_DOC


@compile_once(static=("max_steps", "num_hypotheses", "solver", "verbose"))
@fill_docstring(outcomes=_OUTCOMES_DOC, options=OPTIONS_DOC)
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
    num_hypotheses: int = 2000,
    confidence: float | Float[ArrayLike, ""] = 0.995,
    key: PRNGKeyArray | None = None,
    rcond: float | None = None,
    throw: bool = False,
    verbose: bool = False,
) -> HomographyFit:
    """Fit the homography `dst_from_src` to correspondences by minimizing the geometric error.

    The geometric errors of Hartley & Zisserman (*Multiple View Geometry*, 2nd ed., §4.2.2):
    "transfer", the maximum-likelihood H when only `dst` is noisy (Gaussian; the error OpenCV's
    `findHomography` refines), and "symmetric", a common choice when both are noisy:

        transfer:   min_H Σᵢ wᵢ ρ(|π(H pᵢ) − qᵢ|²),
        symmetric:  min_H Σᵢ wᵢ ρ(|π(H pᵢ) − qᵢ|² + |π(H⁻¹ qᵢ) − pᵢ|²),

    π the perspective division, ρ(s) = s or a robust loss with scale c: Huber ρ(s) = s for
    s ≤ c², 2c√s − c² beyond; Cauchy ρ(s) = c² log(1 + s/c²), entering as rᵢ ↦ rᵢ √(ρ(sᵢ)/sᵢ).
    Solved by `optimistix.least_squares` in the chart of `jaxtex/_homography_chart.py`, from
    `init`; else from the normalized DLT (`jaxtex.homography_from_points`) for `robust=None`;
    else from the best by MSAC score (threshold 3·`scale`) of the DLT and exact 4-point
    homographies of random subsets drawn with `key`, as many as RANSAC's bound
    log(1 − `confidence`)/log(1 − w⁴) at the best inlier ratio w seen so far, at most
    `num_hypotheses` (drawn 64 at a time).

    {outcomes}

    **Arguments:**
    - `src`, `dst`: `(N, 2)` pixel points, N ≥ 4 (trace-time check); `init`: `(3, 3)` start `dst_from_src`.
    - `loss`: `"transfer"` or `"symmetric"`.
    {options}
    - `num_hypotheses`, `confidence`, `key`: the robust start's maximum sample count (static), the
      probability of drawing an outlier-free sample (traced), its PRNG key (default `jax.random.key(0)`).

    **Returns:** a `jaxtex.HomographyFit` (H, errors, inliers, steps, result; printed as one line).
    """
    data = _Correspondences.checked(src, dst, weights, init).masked()
    max_steps, num_hypotheses = _checked_options(loss, robust, max_steps, num_hypotheses)
    frame = _Normalized.of(data, scale)
    chart = _start(data, frame, robust=robust, key=key, num_hypotheses=num_hypotheses, confidence=confidence)
    options = dict(loss=loss, robust=robust, solver=solver, max_steps=max_steps, rcond=rcond, verbose=verbose)
    solution, delta, degenerate = _solve(chart, frame, data, **options)
    H = chart.homography(delta)
    e2 = _pixel_errors(chart.normalized(delta), frame, loss)
    invalid = ((data.invalid, FitResult.invalid_weights),)
    result = result_code(jnp.all(jnp.isfinite(H)), solution.result, degenerate, data.finite, invalid)
    H = report(H, result, data.finite, degenerate, throw=throw, **_messages(max_steps))
    inliers = inlier_statistics(e2, data.weights, scale, result)
    return HomographyFit(H, _rms_error(e2, data), solution.stats["num_steps"], result, *inliers)
