"""Fitting poses to image points: a camera to 3-D/2-D correspondences, a cylinder or sphere to uv/2-D ones.

Three fits of the same shape: a known pinhole camera sees points whose
positions on an object are known (world points for `fit_camera_pose`;
texture coordinates uv on a surface for `fit_cylinder` and `fit_sphere`),
and the unknown pose (and radius) minimizes the reprojection error in pixels,

    min_θ Σᵢ wᵢ ρ(|π(Pᵢ(θ)) − xᵢ|²),    π = `camera.project`,

Pᵢ = Xᵢ (camera pose θ) or `surface.point(uvᵢ)` (surface pose θ), with the
machinery of `jaxtex.fit_homography`: `optimistix.least_squares`
(Levenberg–Marquardt by default), the same robust losses, a truncated
Gauss–Newton polish whose singular values tell an undetermined fit
(`FitResult.singular`), and a result of the same form (`PoseFit`: the fitted
value, RMS error in pixels, inliers, steps, result code).

**The chart.** Each fit works in a chart centred on its start, so that the
parameters δ are O(1) and zero at the start:

- rotations R(ω) = R₀ exp([ω]×), ω ∈ ℝ³ an increment on SO(3) (Rodrigues'
  formula, `jaxtex/_rotations.py`);
- positions c(t) = c₀ + s t, s a length of the problem (the surface's size,
  the camera's distance to the points), so that a unit of t moves the image
  about as much as a unit of ω;
- a radius r(ρ) = r₀ exp(ρ): positive whatever the step;

and the residuals are divided by the focal length (normalized image
coordinates), so every Jacobian column is of the same order whatever the
pixel scale, and Levenberg–Marquardt's isotropic damping treats them alike.
The steps around the solver are those of every fit (`jaxtex/_least_squares.py`).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, ArrayLike, Bool, Float, Int

from ._camera import PinholeCamera
from ._checks import as_shaped, check_shape, float_dtype
from ._compile import compile_once
from ._fit_result import FitResult, summary
from ._least_squares import (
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
from ._projective import homography_by_svd
from ._rotations import nearest_rotation, rotation_exp
from ._surfaces import Cylinder, Sphere

# The closed-form starts are scored by Σ wᵢ min(eᵢ², cap) in normalized image
# coordinates (MSAC): a cap of 1 is an error of a whole focal length, about
# the field of view, so a point that far (or behind) counts as lost and no
# more.
START_ERROR_CAP = 1.0


# ------------------------------------------------------------------ the result


class PoseFit(eqx.Module):
    """The result of `jaxtex.fit_camera_pose`, `jaxtex.fit_cylinder` and `jaxtex.fit_sphere`.

    **Attributes:**
    - `value`: the fitted object — a `PinholeCamera` (the given intrinsics,
      the fitted `world_from_camera`), a `Cylinder` or a `Sphere`. Where the
      data determine no fit (`result` is `singular` or `nonfinite_input`)
      its pose and radius (`world_from_camera`; `center`, `radius`,
      `world_from_local`) are zeros — a pose that maps nothing, never a
      plausible-looking one.
    - `rms_error`: weighted RMS reprojection error in pixels over **all**
      points, √(Σ wᵢ eᵢ² / Σ wᵢ), eᵢ = |π(Pᵢ) − xᵢ| (outliers included, no
      robust ρ); `inf` for non-finite input or zero total weight.
    - `inliers`: `(N,)` boolean mask, wᵢ > 0 and eᵢ ≤ τ = 3·`scale` pixels
      (3 px at the default `scale=1`, robust loss or not); all `False` where
      nothing was fitted.
    - `num_inliers`: how many; `inlier_rms_error`: the RMS of eᵢ over the
      inliers only (inf if none), where `rms_error` also counts outliers.
    - `num_steps`: solver steps taken.
    - `result`: a `jaxtex.FitResult`; `fit.result == jaxtex.FitResult.successful`
      when the fit converged to a well-determined pose.

    Printed, a fit is one line: `PoseFit(Cylinder, successful, 9 steps, rms 0.5 px,
    40/40 inliers (rms 0.5 px))` (a batch or a traced fit: its result's shape).
    """

    value: PinholeCamera | Cylinder | Sphere
    rms_error: Float[Array, ""]
    num_steps: Int[Array, ""]
    result: FitResult
    inliers: Bool[Array, " n"]
    num_inliers: Int[Array, ""]
    inlier_rms_error: Float[Array, ""]

    def __repr__(self):
        return summary(
            "PoseFit", self.result, self.num_steps, "px", self.rms_error, self.inliers,
            self.inlier_rms_error, what=type(self.value).__name__,
        )  # fmt: skip


# ------------------------------------------------------------- the shared fit


def _check_points(name, points, pixels, weights, *, dim, minimum, why):
    """Shapes (trace time) and the per-point finiteness mask; returns arrays (not yet cast)."""
    points, pixels = jnp.asarray(points), jnp.asarray(pixels)
    check_shape(name, points, (None, dim))
    n = points.shape[0]
    check_shape("pixels", pixels, (n, 2))
    if n < minimum:
        raise ValueError(f"`{name}` must have at least {minimum} points ({why}), got {n}.")
    if weights is not None:
        weights = as_shaped("weights", weights, (n,))
    return points, pixels, weights


def _finite(tree) -> Array:
    """Whether every entry of every leaf is finite (True for no leaves)."""
    ok = jnp.array(True)
    for x in jax.tree_util.tree_leaves(tree):
        ok = ok & jnp.all(jnp.isfinite(x))
    return ok


def _zero_nonfinite(tree):
    return jax.tree_util.tree_map(lambda x: jnp.where(jnp.isfinite(x), x, 0.0), tree)


def _prepare(points, pixels, weights, camera, init, dtype):
    """Cast to `dtype`; mask non-finite points (zeroed, weight 0); the finiteness and negative-weight flags.

    A negative weight (the caller's mistake) is a returned status, not
    `eqx.error_if` (see `report`): all weights become 0, a harmless problem.
    """
    points, pixels = points.astype(dtype), pixels.astype(dtype)
    n = points.shape[0]
    weights = jnp.ones((n,), dtype) if weights is None else weights.astype(dtype)
    negative = jnp.any(weights < 0)
    weights = jnp.where(negative, 0.0, weights)
    camera = jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), camera)
    init = jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), init)
    point_ok = jnp.all(jnp.isfinite(points), axis=1) & jnp.all(jnp.isfinite(pixels), axis=1)
    point_ok = point_ok & jnp.isfinite(weights)
    finite = jnp.all(point_ok) & _finite(camera) & _finite(init)
    # Non-finite input: run on a harmless problem (everything finite, all
    # weights zero, so the residuals vanish and the solver stops at once) and
    # report it; nothing downstream sees NaN.
    points = jnp.where(point_ok[:, None], points, 0.0)
    pixels = jnp.where(point_ok[:, None], pixels, 0.0)
    weights = jnp.where(point_ok & finite, weights, 0.0)
    return points, pixels, weights, _zero_nonfinite(camera), _zero_nonfinite(init), finite, negative


def _project(camera: PinholeCamera, points):
    """Pixels of `(n, 3)` world points; a point behind the camera lands on the principal point (finite)."""
    pixels, _ = jax.vmap(camera.project)(points)
    return pixels


def _fit_pixels(
    model_pixels, num_params, pixels, weights, focal, *, robust, scale, solver, max_steps, rcond, dtype,
    progress,
):  # fmt: skip
    """Least squares in δ of the residuals (model_pixels(δ) − pixels)/f: (δ, eᵢ², solution, degenerate).

    `progress`: the label of each step's printed line (`verbose=True`), or `None`.
    """
    f = jax.lax.stop_gradient(safe_sqrt(jnp.abs(focal[0] * focal[1])))
    f = jnp.where(f > 0, f, 1.0)
    c2 = (jnp.asarray(scale, dtype) / f) ** 2
    root_w = safe_sqrt(weights)[:, None]

    def residuals(delta, args):
        return robust_weighted((model_pixels(delta) - pixels) / f, root_w, robust, c2)

    solver = prepare_solver(solver, dtype, progress=progress)
    solution = solve(residuals, solver, num_params, max_steps=max_steps, dtype=dtype)
    rcond = default_rcond(dtype, rcond)
    delta, degenerate = polish(residuals, solution.value, rcond)

    e2 = jnp.sum((model_pixels(delta) - pixels) ** 2, axis=1)
    return delta, e2, solution, degenerate


def _finish(
    fn, value, fitted, rebuild, e2, solution, degenerate, finite, weights, *, scale, throw, max_steps,
    undetermined, invalid,
):  # fmt: skip
    """Result code, zeros where undetermined, `throw`, inliers; the `PoseFit`.

    `invalid`: `(negative weight, bad init)` flags, reported as `invalid_weights` / `invalid_init`.
    """
    has_weight = jnp.sum(weights) > 0
    rms = safe_sqrt(safe_divide(jnp.sum(weights * e2), jnp.sum(weights)))
    rms = jnp.where(finite & has_weight, rms, jnp.inf)
    negative, bad_init = invalid
    flags = ((negative, FitResult.invalid_weights), (bad_init, FitResult.invalid_init))
    result = result_code(_finite(fitted), solution.result, degenerate, finite, flags)
    fitted = report(
        fitted,
        result,
        finite,
        degenerate,
        throw=throw,
        nonfinite=f"`{fn}(...)` got non-finite (NaN or inf) input.",
        undetermined=f"`{fn}(...)`: {undetermined}",
        not_converged=f"`{fn}(..., max_steps={max_steps})` did not converge; increase `max_steps`.",
        failed=f"`{fn}(...)`: the solver failed.",
        invalid=dict(
            invalid_weights=f"`{fn}(..., weights=...)` must be non-negative.",
            invalid_init=f"`{fn}(..., init={type(value).__name__}(radius=...))` must be positive.",
        ),
    )
    inliers = inlier_statistics(e2, weights, scale, result)
    return PoseFit(rebuild(value, fitted), rms, solution.stats["num_steps"], result, *inliers)


_OUTCOMES_DOC = """Outcomes (`result`, all under jit and vmap):

    | case                                   | `result`                      | fitted fields |
    | -------------------------------------- | ----------------------------- | ------------- |
    | converged, well determined             | `successful`                  | the fit       |
    | not converged in `max_steps`           | `nonlinear_max_steps_reached` | last step     |
    | NaN/inf in any input                   | `nonfinite_input`             | zeros         |
    | undetermined (above), no total weight  | `singular`                    | zeros         |
    | a negative weight                      | `invalid_weights`             | zeros         |
    | `init` of radius ≤ 0 (surface fits)    | `invalid_init`                | zeros         |

    `result` is a `jaxtex.FitResult` (`fit.result.message` explains).
    "Undetermined" is measured on the fit itself: the Jacobian of the
    residuals in the chart at the solution has σ_min ≤ `rcond`·σ_max.
    Points behind the camera (Z ≤ 0) are projected onto the principal point
    (finite values, zero gradient), so they never give NaN; a start with
    the points behind the camera is a bad start, not an error. Gradients
    of the fitted value with respect to the points, pixels, weights and
    camera come from optimistix's implicit adjoint at the solution (the
    start is held constant).

    The invalid values are the caller's mistakes, returned as a status (not
    raised: inside the compiled fit they are never concrete, and a run-time
    check is a host callback, which keeps the program out of JAX's
    persistent compilation cache); `throw=True` raises every outcome other
    than `successful`, these included, via `eqx.error_if`."""


def _document(fn):
    """The shared fragments of a pose fit's docstring: outcomes, options, and how to jit `fn`."""
    jit = jit_doc(fn.__name__, 'robust="huber"', ("robust", "max_steps", "throw", "verbose"))
    return fill_docstring(outcomes=_OUTCOMES_DOC + "\n\n    " + jit, options=OPTIONS_DOC)(fn)


# ---------------------------------------------------------------- camera pose


def _pose_from_dlt(points, normalized, weights):
    """A closed-form start: the calibrated DLT of [R | t] from ≥ 6 non-coplanar points, projected onto SO(3).

    With image points in normalized coordinates x̂ = K⁻¹ x, each
    correspondence gives two linear equations in the 12 entries of the 3×4
    P = [R | t] ~ camera_from_world (Hartley & Zisserman, *Multiple View
    Geometry*, 2nd ed., §7.1, eq. 7.2, on Hartley-normalized world points,
    §7.1 "Data normalization"): x̂ (p₃·X) − p₁·X = 0, ŷ (p₃·X) − p₂·X = 0.
    P is the singular vector of least singular value, up to scale and sign:
    the sign puts the (weighted) points in front, the scale is the mean
    singular value of its left 3×3 block M, and R is the rotation nearest
    to M, U diag(1, 1, det UVᵀ) Vᵀ from M's SVD (the orthogonal Procrustes
    solution, `nearest_rotation`).
    """
    dtype = points.dtype
    total = jnp.sum(weights)
    mean = safe_divide(weights @ points, total)
    d = points - mean[None]
    spread = safe_sqrt(safe_divide(weights @ jnp.sum(d * d, axis=1), total))
    s = safe_divide(jnp.sqrt(3.0).astype(dtype), spread, fallback=1.0)
    Y = jnp.concatenate([s * d, jnp.ones((points.shape[0], 1), dtype)], axis=1)  # (n, 4)
    zero = jnp.zeros_like(Y)
    x, y = normalized[:, :1], normalized[:, 1:]
    rows = jnp.concatenate(
        [
            jnp.concatenate([Y, zero, -x * Y], axis=1),
            jnp.concatenate([zero, Y, -y * Y], axis=1),
        ],
        axis=0,
    )
    root_w = safe_sqrt(jnp.concatenate([weights, weights]))[:, None]
    _, _, Vt = jnp.linalg.svd(root_w * rows, full_matrices=False)
    P_normalized = Vt[-1].reshape(3, 4)
    # Back to world coordinates: Y = T X, T = [[s I, −s mean], [0, 1]].
    T = jnp.concatenate(
        [
            jnp.concatenate([s * jnp.eye(3, dtype=dtype), -s * mean[:, None]], axis=1),
            jnp.eye(4, dtype=dtype)[3:],
        ]
    )
    P = P_normalized @ T
    depth = P[2, :3] @ points.T + P[2, 3]
    P = jnp.where(jnp.sum(weights * jnp.sign(depth)) < 0, -P, P)
    camera_from_world = nearest_rotation(P[:, :3])
    t = safe_divide(P[:, 3], jnp.mean(jnp.linalg.svd(P[:, :3], compute_uv=False)), fallback=0.0)
    R = camera_from_world.T
    return jnp.concatenate([R, -(R @ t)[:, None]], axis=1)




def _pose_from_plane(points, normalized, weights):
    """A closed-form start for points on (or near) one plane: the homography from the plane, decomposed.

    The plane is the points' least-squares plane (centroid m and the right
    singular vectors e₁, e₂, n of the centred points); in its coordinates
    q = (e₁·(X − m), e₂·(X − m)) the normalized image points satisfy
    x̂ ~ [r₁ r₂ t] (q, 1) for the camera_from_plane pose [r₁ r₂ r₃ | t], so
    the homography H = `homography_by_svd(q, x̂)` (oriented: the points
    in front) gives r₁, r₂, t = the columns of H over λ = (|h₁| + |h₂|)/2,
    r₃ = r₁ × r₂, made a rotation (Zhang, "A flexible new technique for
    camera calibration", PAMI 2000, §3.1; then `nearest_rotation`).
    """
    total = jnp.sum(weights)
    mean = safe_divide(weights @ points, total)
    d = points - mean[None]
    _, _, E = jnp.linalg.svd(safe_sqrt(weights)[:, None] * d, full_matrices=False)
    E = E.at[2].multiply(jnp.where(jnp.linalg.det(E) < 0, -1.0, 1.0))  # e₁, e₂, n right-handed
    H = homography_by_svd(d @ E[:2].T, normalized, weights=weights)
    lam = (safe_sqrt(jnp.sum(H[:, 0] ** 2)) + safe_sqrt(jnp.sum(H[:, 1] ** 2))) / 2
    r1, r2 = safe_divide(H[:, 0], lam), safe_divide(H[:, 1], lam)
    camera_from_plane = nearest_rotation(jnp.stack([r1, r2, jnp.cross(r1, r2)], axis=1))
    camera_from_world = camera_from_plane @ E
    t = safe_divide(H[:, 2], lam) - camera_from_world @ mean
    R = camera_from_world.T
    return jnp.concatenate([R, -(R @ t)[:, None]], axis=1)


def closed_form_pose(
    points: Float[Array, "n 3"], normalized: Float[Array, "n 2"], weights: Float[Array, " n"]
) -> Float[Array, "3 4"]:
    """`fit_camera_pose`'s start `world_from_camera`: the better of `_pose_from_dlt` and `_pose_from_plane`.

    `normalized` are the image points in normalized coordinates K⁻¹x. The
    DLT serves general points, the plane's homography a planar target. Each
    is scored MSAC-style (Torr & Zisserman 2000) by Σ wᵢ min(eᵢ², 1)
    (`START_ERROR_CAP`), eᵢ the reprojection error in normalized image
    coordinates, a point behind counting 1 (a whole field of view): on a
    plane the DLT is undetermined and scores badly, off a plane the plane's
    start does. A documented internal, tested on its own in
    `tests/test_surface_fit.py`.
    """

    def score(pose):
        R, c = pose[:, :3], pose[:, 3]
        p = (points - c[None]) @ R  # camera coordinates Rᵀ(X − c), per row
        front = p[:, 2] > 0
        e2 = jnp.sum((safe_divide(p[:, :2], p[:, 2:], where=front[:, None]) - normalized) ** 2, axis=1)
        e2 = jnp.where(front & jnp.isfinite(e2), jnp.minimum(e2, START_ERROR_CAP), START_ERROR_CAP)
        return jnp.where(jnp.all(jnp.isfinite(pose)), jnp.sum(weights * e2), jnp.inf)

    general = _pose_from_dlt(points, normalized, weights)
    planar = _pose_from_plane(points, normalized, weights)
    return jnp.where(score(planar) < score(general), planar, general)


class _PoseChart(eqx.Module):
    """world_from_camera(δ) = [R₀ exp([ω]×) | c₀ + D t], δ = (ω, t): the camera's chart around a start.

    D is the weighted RMS distance of the points from c₀, so a unit of t
    moves the image about as much as a unit of ω.
    """

    R0: Array
    c0: Array
    D: Array

    def pose(self, delta) -> Array:
        R = self.R0 @ rotation_exp(delta[:3])
        return jnp.concatenate([R, (self.c0 + self.D * delta[3:])[:, None]], axis=1)

    def camera(self, delta, focal, principal) -> PinholeCamera:
        return PinholeCamera(focal, principal, self.pose(delta))


def _checked_pose_inputs(points, pixels, camera, weights, init):
    """Shapes, types, the dtype (trace time), then `_prepare`: `(points, ..., finite, negative, dtype)`."""
    minimum, why = (3, "a pose has 6 degrees of freedom") if init is not None else (
        6,
        "the closed-form start is a DLT; pass `init` for fewer",
    )
    points, pixels, weights = _check_points(
        "points", points, pixels, weights, dim=3, minimum=minimum, why=why
    )
    if not isinstance(camera, PinholeCamera):
        raise TypeError(f"`camera` must be a jaxtex.PinholeCamera, got {type(camera).__name__}.")
    arrays = {"points": points, "pixels": pixels, "weights": weights, "init": init}
    arrays = {name: a for name, a in arrays.items() if a is not None}
    dtype = float_dtype(**arrays, **{"camera.focal": camera.focal, "camera.principal": camera.principal})
    if init is not None:
        init = as_shaped("init", init, (3, 4))
    prepared = _prepare(points, pixels, weights, (camera.focal, camera.principal), init, dtype)
    return (*prepared, dtype)


def _pose_chart(points, pixels, weights, focal, principal, init) -> _PoseChart:
    """The chart centred on `init`, or on the closed-form start; held constant under autodiff."""
    if init is None:
        normalized = safe_divide(pixels - principal[None], focal[None])
        init = closed_form_pose(points, normalized, weights)
        finite_start = jnp.all(jnp.isfinite(init))
        init = jnp.where(finite_start, init, jnp.eye(3, 4, dtype=points.dtype))
    init = jax.lax.stop_gradient(init)
    R0, c0 = init[:, :3], init[:, 3]
    d2 = jnp.sum((points - c0[None]) ** 2, axis=1)
    D = jax.lax.stop_gradient(safe_sqrt(safe_divide(weights @ d2, jnp.sum(weights))))
    return _PoseChart(R0, c0, jnp.where(D > 0, D, 1.0))


@compile_once(static=("max_steps", "solver", "verbose"))
@_document
def fit_camera_pose(
    points: Float[ArrayLike, "n 3"],
    pixels: Float[ArrayLike, "n 2"],
    camera: PinholeCamera,
    *,
    weights: Float[ArrayLike, " n"] | None = None,
    init: Float[ArrayLike, "3 4"] | None = None,
    robust: str | None = None,
    scale: float | Float[ArrayLike, ""] = 1.0,
    solver: optx.AbstractLeastSquaresSolver | optx.AbstractMinimiser | None = None,
    max_steps: int = 64,
    rcond: float | None = None,
    throw: bool = False,
    verbose: bool = False,
) -> PoseFit:
    """Fit a camera's pose to 3-D/2-D correspondences (resection with known intrinsics).

    Minimizes the reprojection error over the pose `world_from_camera = [R | c]`
    (Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §7.2, the "gold
    standard" geometric error; OpenCV's `solvePnP` refines with the same
    Levenberg–Marquardt):

        min_{R, c} Σᵢ wᵢ ρ(|π(Rᵀ(Xᵢ − c)) − xᵢ|²),   π(X, Y, Z) = (f_x X/Z + c_x, f_y Y/Z + c_y),

    with the intrinsics of `camera` (its pose is ignored), in the chart
    R = R₀ exp([ω]×), c = c₀ + D t (D the RMS distance of the points from c₀).
    Start: `init`; else a closed form from N ≥ 6 points, the better of the calibrated DLT
    (general points) and the decomposed homography of the points' plane (Zhang 2000; a
    planar target such as a chessboard). ≥ 3 non-collinear points determine the pose (up
    to the finitely many P3P solutions: the fit is local, the start decides); collinear or
    repeated points are `singular`.

    {outcomes}

    **Arguments:**
    - `points`: `(N, 3)` world points, N ≥ 3 (N ≥ 6 without `init`; trace-time checks).
    - `pixels`: `(N, 2)` their observed pixels `(x, y)`; `camera`: a `jaxtex.PinholeCamera` (the intrinsics).
    - `init`: `(3, 4)` starting `world_from_camera` `[R | c]`, R a rotation.
    {options}

    **Returns:** a `jaxtex.PoseFit` whose `value` is `camera` with the fitted `world_from_camera`.
    """
    fn = "fit_camera_pose"
    max_steps = check_fit_options(robust, max_steps)
    points, pixels, weights, (focal, principal), init, finite, negative, dtype = _checked_pose_inputs(
        points, pixels, camera, weights, init
    )
    chart = _pose_chart(points, pixels, weights, focal, principal, init)
    delta, e2, solution, degenerate = _fit_pixels(
        lambda delta: _project(chart.camera(delta, focal, principal), points), 6, pixels, weights, focal,
        robust=robust, scale=scale, solver=solver, max_steps=max_steps, rcond=rcond, dtype=dtype,
        progress=fn if verbose else None,
    )  # fmt: skip
    value = chart.camera(delta, focal, principal)
    return _finish(
        fn, value, value.world_from_camera, lambda v, fitted: PinholeCamera(v.focal, v.principal, fitted),
        e2, solution, degenerate, finite, weights, scale=scale, throw=throw, max_steps=max_steps,
        undetermined="the correspondences do not determine a pose (fewer than three non-collinear points "
        "with positive weight).", invalid=(negative, False),
    )  # fmt: skip


# ------------------------------------------------------------------- surfaces


def _fit_surface(
    fn, uv, pixels, camera, init, weights, *, kind, minimum, num_params, build, size, options, undetermined
):
    """The body of `fit_cylinder` and `fit_sphere`: the surface `build(init, δ, s)`, `point(uv)` projected.

    Checks first (trace time): the options, N ≥ `minimum` points, `init` a `kind`, the camera.
    """
    robust, scale, solver, max_steps, rcond, throw, verbose = options
    max_steps = check_fit_options(robust, max_steps)
    uv, pixels, weights = _check_points("uv", uv, pixels, weights, dim=2, minimum=minimum,
                                        why=f"{num_params} parameters")  # fmt: skip
    if not isinstance(init, kind):
        raise TypeError(f"`init` must be a jaxtex.{kind.__name__}, got {type(init).__name__}.")
    if not isinstance(camera, PinholeCamera):
        raise TypeError(f"`camera` must be a jaxtex.PinholeCamera, got {type(camera).__name__}.")
    arrays = {"uv": uv, "pixels": pixels, **({} if weights is None else {"weights": weights})}
    leaves = {f"camera[{k}]": a for k, a in enumerate(jax.tree_util.tree_leaves(camera))}
    leaves |= {f"init[{k}]": a for k, a in enumerate(jax.tree_util.tree_leaves(init))}
    dtype = float_dtype(**arrays, **leaves)
    uv, pixels, weights, camera, init, finite, negative = _prepare(uv, pixels, weights, camera, init, dtype)
    # A start of radius ≤ 0 is the caller's mistake: `invalid_init`, a status (see `report`).
    bad_init = finite & ~(init.radius > 0)
    # The harmless problem of non-finite input needs a usable start too.
    init = eqx.tree_at(lambda s: s.radius, init, jnp.where(init.radius > 0, init.radius, 1.0))
    init = jax.lax.stop_gradient(init)
    s = jax.lax.stop_gradient(size(init))

    def model_pixels(delta):
        surface = build(init, delta, s)
        return _project(camera, jax.vmap(surface.point)(uv))

    delta, e2, solution, degenerate = _fit_pixels(
        model_pixels, num_params, pixels, weights, camera.focal,
        robust=robust, scale=scale, solver=solver, max_steps=max_steps, rcond=rcond, dtype=dtype,
        progress=fn if verbose else None,
    )  # fmt: skip
    value = build(init, delta, s)
    fitted = (value.center, value.radius, value.world_from_local)

    def rebuild(v, fitted):
        center, radius, frame = fitted
        return eqx.tree_at(lambda t: (t.center, t.radius, t.world_from_local), v, (center, radius, frame))

    return _finish(
        fn, value, fitted, rebuild, e2, solution, degenerate, finite, weights,
        scale=scale, throw=throw, max_steps=max_steps, undetermined=undetermined,
        invalid=(negative, bad_init),
    )  # fmt: skip


def _build_cylinder(init, delta, s):
    return Cylinder(
        init.center + s * delta[3:6],
        init.radius * jnp.exp(delta[6]),
        init.height,
        init.world_from_local @ rotation_exp(delta[:3]),
    )


def _build_sphere(init, delta, s):
    return Sphere(init.center + s * delta[3:6], init.radius, init.world_from_local @ rotation_exp(delta[:3]))


@compile_once(static=("max_steps", "solver", "verbose"))
@_document
def fit_cylinder(
    uv: Float[ArrayLike, "n 2"],
    pixels: Float[ArrayLike, "n 2"],
    camera: PinholeCamera,
    *,
    init: Cylinder,
    weights: Float[ArrayLike, " n"] | None = None,
    robust: str | None = None,
    scale: float | Float[ArrayLike, ""] = 1.0,
    solver: optx.AbstractLeastSquaresSolver | optx.AbstractMinimiser | None = None,
    max_steps: int = 64,
    rcond: float | None = None,
    throw: bool = False,
    verbose: bool = False,
) -> PoseFit:
    """Fit a cylinder's pose and radius to image points of known uv (a label on a can).

    Minimizes the reprojection error of the cylinder's S-map
    P(u, v) = c + R (r cos 2πu, r sin 2πu, h (½ − v)) (`jaxtex.Cylinder`)
    seen by the known `camera`:

        min_{R, c, r} Σᵢ wᵢ ρ(|π(P(uvᵢ)) − xᵢ|²),

    π = `camera.project`. 7 parameters: R = R₀ exp([ω]×) (the axis and the
    turn about it: u is known, so the seam's azimuth is fitted too), the
    centre c = c₀ + s t (s the start's half-diagonal √(r₀² + (h/2)²)), and
    r = r₀ exp(ρ) > 0. The height h is **kept** from `init`: it is the
    label's known length along the axis, and it fixes the scale — one
    camera sees a cylinder scaled by k about its centre of projection
    exactly like the original, so without a known length radius and
    distance could not both be found.

    Undetermined (`singular`): points all at one v (a ring: the scale
    returns), all at one u (a line on the surface), repeated points, fewer
    than 4 points with positive weight. The fit is local: `init` must be
    near enough for the points to be on the visible side of the start.

    {outcomes}

    **Arguments:**
    - `uv`: `(N, 2)` texture coordinates of the points on the cylinder, N ≥ 4 (trace-time check).
    - `pixels`: `(N, 2)` their observed pixels `(x, y)`.
    - `camera`: the `jaxtex.PinholeCamera` that sees them (intrinsics and pose known).
    - `init`: the starting `jaxtex.Cylinder` (radius > 0, else `invalid_init`); its height is kept.
    {options}

    **Returns:** a `jaxtex.PoseFit` whose `value` is the fitted `Cylinder`.
    """
    return _fit_surface(
        "fit_cylinder", uv, pixels, camera, init, weights,
        kind=Cylinder,
        minimum=4,
        num_params=7,
        build=_build_cylinder,
        size=lambda c: safe_sqrt(c.radius**2 + (c.height / 2) ** 2),
        options=(robust, scale, solver, max_steps, rcond, throw, verbose),
        undetermined="the points do not determine the cylinder (all at one u or one v, repeated, "
        "or fewer than four with positive weight).",
    )  # fmt: skip


@compile_once(static=("max_steps", "solver", "verbose"))
@_document
def fit_sphere(
    uv: Float[ArrayLike, "n 2"],
    pixels: Float[ArrayLike, "n 2"],
    camera: PinholeCamera,
    *,
    init: Sphere,
    weights: Float[ArrayLike, " n"] | None = None,
    robust: str | None = None,
    scale: float | Float[ArrayLike, ""] = 1.0,
    solver: optx.AbstractLeastSquaresSolver | optx.AbstractMinimiser | None = None,
    max_steps: int = 64,
    rcond: float | None = None,
    throw: bool = False,
    verbose: bool = False,
) -> PoseFit:
    """Fit a sphere's centre and orientation to image points of known uv (a globe, a ball).

    Minimizes the reprojection error of the sphere's S-map
    P(u, v) = c + r R (sin πv cos 2πu, sin πv sin 2πu, cos πv) (`jaxtex.Sphere`)
    seen by the known `camera`:

        min_{R, c} Σᵢ wᵢ ρ(|π(P(uvᵢ)) − xᵢ|²),

    π = `camera.project`. 6 parameters: R = R₀ exp([ω]×) and c = c₀ + r t.
    The orientation is fitted because known uv tie the points to the
    sphere's own frame (a wrong R₀ would bias the centre). The radius is
    **kept** from `init`: one camera sees a sphere of radius k·r at
    distance k·d exactly like the original, for every k (every point scales
    about the centre of projection), so the image determines only r/d; a
    ball of known size then has a determined centre. (For the apparent
    size alone, fix any radius and read the direction and r/d of the
    result.)

    Undetermined (`singular`): all points at one uv, or fewer than 3
    distinct ones with positive weight.

    {outcomes}

    **Arguments:**
    - `uv`: `(N, 2)` texture coordinates of the points on the sphere, N ≥ 3 (trace-time check).
    - `pixels`: `(N, 2)` their observed pixels `(x, y)`.
    - `camera`: the `jaxtex.PinholeCamera` that sees them (intrinsics and pose known).
    - `init`: the starting `jaxtex.Sphere` (radius > 0, else `invalid_init`); its radius is kept.
    {options}

    **Returns:** a `jaxtex.PoseFit` whose `value` is the fitted `Sphere`.
    """
    return _fit_surface(
        "fit_sphere", uv, pixels, camera, init, weights,
        kind=Sphere,
        minimum=3,
        num_params=6,
        build=_build_sphere,
        size=lambda s: s.radius,
        options=(robust, scale, solver, max_steps, rcond, throw, verbose),
        undetermined="the points do not determine the sphere's pose (fewer than three distinct points "
        "with positive weight).",
    )  # fmt: skip
