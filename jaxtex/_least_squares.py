"""What the nonlinear least-squares fits share: solver set-up, robust losses, the polish, result codes.

`jaxtex.fit_homography`, `jaxtex.align_images`, `jaxtex.fit_camera_pose`,
`jaxtex.fit_cylinder` and `jaxtex.fit_sphere` all run the same five steps
(an internal module, as optimistix's `optimistix/internal`; plain names, not
re-exported by `jaxtex`):

1. `check_fit_options`: the options, at trace time;
2. residuals in a chart centred on a start, weighted and robustified by
   `robust_weighted`;
3. `solve`: `optimistix.least_squares` with the solver of `prepare_solver`;
4. `polish`: one truncated Gauss–Newton step, and whether the data determine
   the fit at all;
5. `result_code` and `report`: the outcome (a `jaxtex.FitResult`), zeros
   where nothing was determined, and with `throw=True` the error of each
   failure; `inlier_statistics`: the inlier mask, count and RMS.

The solver fix `StopWhenStalled` reads optimistix's Gauss–Newton state
(`y_eval`, `num_steps_since_acceptance`), which optimistix does not document:
`pyproject.toml` pins optimistix to the minor version this was tested with.
"""

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array

from ._checks import check_option, check_positive_int
from ._fit_result import FitResult
from ._numerics import safe_divide, safe_sqrt

# Below t = s/c² = 10⁻³ the Cauchy factor log(1 + t)/t is its Taylor series
# 1 − t/2 + t²/3, whose truncation error t³/4 < 3·10⁻¹⁰ is below float32's ε
# and whose value has no 0/0 at t = 0.
CAUCHY_SERIES_BELOW = 1e-3

# The inlier threshold, in units of `scale`: τ = 3c, both the MSAC threshold
# of `fit_homography`'s robust start and the bound of every fit's `inliers`.
# With c about twice the inlier noise σ, τ ≈ 6σ lies well beyond the 95 %
# bound of an inlier's error (√5.99 σ ≈ 2.45σ for 2-D Gaussian noise,
# Hartley & Zisserman §4.7.1), so inliers are scored by their error and
# outliers by τ² alone.
INLIER_THRESHOLD_IN_SCALES = 3.0


# ------------------------------------------------------------ solver set-up


def default_tolerance(dtype) -> float:
    """Default rtol = atol of the solver: √ε (3e-4 in float32, 1.5e-8 in float64).

    In a fit's chart the parameters are O(1), so the solver stops once a step
    moves the fit by about √ε relative; the Gauss–Newton step of `polish`
    then finishes the job (quadratically, on small residuals). Tighter
    tolerances only add steps that float32 rounding rejects:
    Levenberg–Marquardt then shrinks its trust region until the step
    vanishes — and under `vmap` every problem waits for the slowest.
    """
    return float(jnp.finfo(dtype).eps) ** 0.5


def default_rcond(dtype, rcond: float | None = None) -> float:
    """`rcond` if given, else the default degeneracy threshold √ε on σ_min/σ_max of a fit's Jacobian.

    Beyond √ε half the digits of the fitted value are noise.
    """
    return float(jnp.finfo(dtype).eps) ** 0.5 if rcond is None else rcond


class TypedTrustRegion(optx.AbstractSearch):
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


class StopWhenStalled(optx.AbstractLeastSquaresSolver):
    """A Gauss–Newton-family solver that also stops when a rejected step leaves a step below tolerance.

    optimistix tests convergence only on accepted steps. At the rounding
    floor of float32 the actual reduction of a tiny step is noise, steps get
    rejected, and the trust region shrinks until the step vanishes (about a
    dozen steps; under `vmap` every problem waits for it). The step proposed
    after a rejection is already below the Cauchy tolerance there
    (|Δy| < atol + rtol·|y| componentwise), so accepting it would have ended
    the solve: stop instead. Far from the solution rejected steps are large
    and the solver goes on as before.

    Reads the Gauss–Newton state's `y_eval` and `num_steps_since_acceptance`
    (optimistix 0.1, pinned in `pyproject.toml`).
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


def progress_printer(label: str) -> Callable[..., None]:
    """An optimistix `verbose=` callable printing `label: step n, loss l` once per solver step.

    optimistix's Gauss–Newton family calls it once per step with its state
    as `name=(title, value)` keywords (`optimistix/_solver/gauss_newton.py`);
    l is the loss ½‖r‖² of the step's proposal, r the fit's residual vector
    (a rejected proposal prints a higher loss, and the next step retries).
    Printed by `jax.debug.print`, from the runtime, under jit and vmap too;
    a solver reporting other keywords prints those instead.
    """

    def verbose(**fields):
        values = {name: value for name, (_, value) in fields.items()}
        if "num_steps" in values and "loss_this_step" in values:
            jax.debug.print(label + ": step {}, loss {}", values["num_steps"], values["loss_this_step"])
        elif values:
            jax.debug.print(label + ": " + ", ".join(f"{name} {{}}" for name in values), *values.values())

    return verbose


def prepare_solver(solver, dtype, *, progress: str | None = None):
    """The solver to use: the default Levenberg–Marquardt, with the two fixes above for Gauss–Newton types.

    `progress`: a label, to print each step (`progress_printer`) — the
    `verbose=True` of every fit; `None` (the default) adds no operation.
    """
    if solver is None:
        tol = default_tolerance(dtype)
        solver = optx.LevenbergMarquardt(rtol=tol, atol=tol)
    if progress is not None:
        if not hasattr(solver, "verbose"):
            raise ValueError(
                "`verbose=True` needs a solver with optimistix's `verbose` field, "
                f"got {type(solver).__name__}."
            )
        solver = eqx.tree_at(lambda s: s.verbose, solver, progress_printer(progress))
    if isinstance(getattr(solver, "search", None), optx.ClassicalTrustRegion):
        solver = eqx.tree_at(lambda s: s.search, solver, TypedTrustRegion(solver.search))
    if isinstance(solver, optx.AbstractGaussNewton):
        solver = StopWhenStalled(solver)
    return solver


def check_fit_options(robust, max_steps) -> int:
    """Trace-time checks of the options every fit takes; returns `max_steps` as an int."""
    check_option("robust", robust, tuple(ROBUST_LOSSES))
    return check_positive_int("max_steps", max_steps)


def solve(residuals, solver, num_params, *, max_steps, dtype) -> optx.Solution:
    """`optimistix.least_squares` of `residuals(δ, args)` from δ = 0 (the chart's centre), never throwing."""
    delta0 = jnp.zeros((num_params,), dtype)
    return optx.least_squares(residuals, solver, delta0, max_steps=max_steps, throw=False)


# ------------------------------------------------------- robust losses as data


def huber_factor(s, c2):
    """√(ρ(s)/s) for Huber's ρ(s) = s (s ≤ c²), 2c√s − c² (s > c²); s the squared error."""
    far = s > c2
    e = jnp.sqrt(jnp.where(far, s, 1.0))
    c = jnp.sqrt(c2)
    return jnp.where(far, jnp.sqrt(jnp.where(far, 2 * c * e - c2, 1.0)) / e, 1.0)


def cauchy_factor(s, c2):
    """√(ρ(s)/s) for Cauchy's ρ(s) = c² log(1 + s/c²), with its Taylor series 1 − t/2 + t²/3 near 0."""
    t = s / c2
    small = t < CAUCHY_SERIES_BELOW
    t_safe = jnp.where(small, 1.0, t)
    ratio = jnp.where(small, 1 - t / 2 + t * t / 3, jnp.log1p(t_safe) / t_safe)
    return jnp.sqrt(ratio)


# robust name → √(ρ(s)/s): multiplying a residual vector of squared norm s by
# it makes its squared norm ρ(s) (Triggs et al. 2000, "Bundle adjustment — a
# modern synthesis", §4.3). The exact gradient of Σρ; the Gauss–Newton
# Hessian is that of the transformed residuals.
ROBUST_LOSSES: dict[str | None, Callable | None] = {
    None: None,
    "huber": huber_factor,
    "cauchy": cauchy_factor,
}


def robust_weighted(r, root_w, robust, c2):
    """The residual vector: per-point residuals `(n, k)` robustified by ρ (scale² `c2`), times √w, flat."""
    factor = ROBUST_LOSSES[robust]
    if factor is not None:
        r = r * factor(jnp.sum(r * r, axis=1), c2)[:, None]
    return (root_w * r).reshape(-1)


# ---------------------------------------------------------- the end of a fit


def polish(residuals, delta, rcond, floor=0.0):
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


def result_code(value_finite, solver_result, degenerate, finite, invalid=()) -> FitResult:
    """The `FitResult`: invalid values, bad input, an undetermined fit, a non-finite value, the solver's.

    `invalid`: pairs `(pred, FitResult.invalid_x)`, the caller's mistakes
    found in the values (a negative weight, a start of radius ≤ 0); the
    first that holds wins over every other outcome. The one place where
    optimistix's results become jaxtex's.
    """
    result = FitResult.where(value_finite, FitResult.from_optimistix(solver_result), FitResult.nonfinite)
    result = FitResult.where(degenerate, FitResult.singular, result)
    result = FitResult.where(finite, result, FitResult.nonfinite_input)
    for pred, item in reversed(tuple(invalid)):
        result = FitResult.where(pred, item, result)
    return result


# The outcomes whose value is zeros: the data or the options gave no fit.
NOTHING_FITTED = ("singular", "nonfinite_input", "invalid_weights", "invalid_init")


def nothing_fitted(result: FitResult) -> Array:
    """Whether the data gave no fit at all (`NOTHING_FITTED`: singular, non-finite input, invalid options)."""
    nothing = jnp.array(False)
    for name in NOTHING_FITTED:
        nothing = nothing | (result == getattr(FitResult, name))
    return nothing


def report(
    fitted, result, finite, degenerate, *, throw, nonfinite, undetermined, not_converged, failed, invalid=None
):
    """Zeros where the data gave no fit; with `throw`, the error for each failure.

    `fitted` is the fitted value: a homography, or any pytree of arrays (the
    fitted fields of a pose), every leaf of which becomes zeros. The four
    keyword messages are those of `eqx.error_if` for non-finite input, an
    undetermined fit, `max_steps` reached and any other solver failure;
    `invalid` maps `"invalid_weights"` / `"invalid_init"` to theirs.

    **Cacheable programs.** Without `throw` a fit's program holds no
    `eqx.error_if`: every failure, the caller's invalid values included, is
    a returned `FitResult`. `eqx.error_if` is a host callback, and XLA
    programs holding a host callback are never written to JAX's persistent
    compilation cache; so the default fits are cached and `throw=True`
    ones are not (measured on a warm cache: a first `fit_homography` took
    13.7 s with the callback, 3.4 s without; see docs/scaling.md).
    """
    nothing = nothing_fitted(result)
    fitted = jax.tree_util.tree_map(lambda x: jnp.where(nothing, jnp.zeros_like(x), x), fitted)
    if throw:
        for name, message in (invalid or {}).items():
            fitted = eqx.error_if(fitted, result == getattr(FitResult, name), message)
        fitted = eqx.error_if(fitted, ~finite, nonfinite)
        fitted = eqx.error_if(fitted, finite & degenerate, undetermined)
        fitted = eqx.error_if(fitted, result == FitResult.nonlinear_max_steps_reached, not_converged)
        fitted = eqx.error_if(fitted, result != FitResult.successful, failed)
    return fitted


def inlier_statistics(e2, weights, scale, result: FitResult):
    """`(inliers, num_inliers, inlier_rms_error)` from per-point squared pixel errors `e2`.

    Inlier: wᵢ > 0 and eᵢ ≤ τ = `INLIER_THRESHOLD_IN_SCALES`·`scale` (3 px
    at the default scale 1, with or without a robust loss); none where
    nothing was fitted. The RMS is √(Σ wᵢ eᵢ² / Σ wᵢ) over the inliers, inf
    when there are none.
    """
    tau = INLIER_THRESHOLD_IN_SCALES * jnp.asarray(scale, e2.dtype)
    inliers = (e2 <= tau * tau) & (weights > 0) & ~nothing_fitted(result)
    w = jnp.where(inliers, weights, 0.0)
    rms = safe_sqrt(safe_divide(jnp.sum(w * e2), jnp.sum(w), fallback=jnp.inf))
    return inliers, jnp.sum(inliers, dtype=jnp.int32), rms


# ------------------------------------------------------ shared documentation

OPTIONS_DOC = """- `weights`: `(N,)` non-negative weights (0 drops a point); default all 1.
    - `robust`: `None`, `"huber"` or `"cauchy"` (ρ as in `jaxtex.fit_homography`).
    - `scale`: the robust loss's scale c, in pixels (about twice the inlier noise); also
      sets the result's inlier threshold τ = 3c, robust loss or not.
    - `solver`: any optimistix least-squares solver (or minimiser); default
      `optx.LevenbergMarquardt(rtol=√ε, atol=√ε)` of the dtype.
    - `max_steps`: solver step limit.
    - `verbose`: print each solver step's number and loss ½‖r‖² (of the weighted,
      robustified residuals in the fit's chart), by `jax.debug.print`: under your own
      jit and vmap too, and in order of execution. Static; off by default, when the
      program holds no print at all. A printing program holds a host callback and is
      not written to JAX's persistent compilation cache.
    - `rcond`: the degeneracy threshold on σ_min/σ_max of the Jacobian (default √ε).
    - `throw`: raise (via `eqx.error_if`, under jit too) instead of returning a failure code
      (a program with `throw=True` holds a host callback and is not written to JAX's
      persistent compilation cache; the default one is)."""

JIT_DOC = """**Under your own `jax.jit`**, the string, int and bool options are static
    (they choose the program); numbers such as `scale` may be traced:

        fit = jax.jit(functools.partial(jaxtex.{name}, {example}))
        fit = jax.jit(jaxtex.{name}, static_argnames=({static}))
        fit(...)                                    # the options by keyword, as usual

    Pass a `solver` through `functools.partial` too."""


def jit_doc(name: str, example: str, static: tuple[str, ...]) -> str:
    """The `{jit}` fragment of a fit's docstring: how to jit `name` with its static options."""
    names = ", ".join(f'"{s}"' for s in static) + ("," if len(static) == 1 else "")
    return JIT_DOC.format(name=name, example=example, static=names)


def fill_docstring(**fragments):
    """A decorator putting shared fragments into a fit's docstring: `{name}` ↦ `fragments[name]`."""

    def fill(fn):
        doc = fn.__doc__
        for name, text in fragments.items():
            doc = doc.replace("{" + name + "}", text)
        fn.__doc__ = doc
        return fn

    return fill
