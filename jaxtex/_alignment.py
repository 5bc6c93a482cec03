"""Direct photometric alignment of two images: `align_images`, coarse to fine on their MIP pyramids.

The homography is solved for in the 8-parameter chart of
`jaxtex/_homography_chart.py`, by the steps shared with the other fits
(`jaxtex/_least_squares.py`), once per pyramid level from the coarsest:
each level's residuals are those of `jaxtex.warp_backward` between the two
level images, and each level starts from the previous level's fit.
"""

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, ArrayLike, Float, Int

from ._checks import check_positive_int, check_shape, float_dtype
from ._compile import compile_once
from ._coords import pixel_to_uv, uv_to_pixel
from ._fit_result import FitResult, summary
from ._homography_chart import HomographyChart
from ._least_squares import default_rcond, polish, prepare_solver, report, result_code, solve
from ._mipmap import build_mipmap
from ._numerics import safe_divide, safe_sqrt
from ._projective import invert_homography
from ._sampling import check_image
from ._warp import warp_backward

# The default pyramid stops before a level's shorter side drops below 16 px:
# smaller images have too few pixels for 8 parameters to be well determined
# by texture, and the warp's border reaches a large part of them.
COARSEST_SIDE = 16


def base_from_level(base_shape: tuple[int, int], level_shape: tuple[int, int]) -> Float[Array, "3 3"]:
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
    `inv(base_from_level(a)) @ H₀ @ base_from_level(b)`. A documented
    internal (not re-exported by `jaxtex`), tested on its own in `tests/test_fit.py`.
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
    """Levels down to a coarsest side of at least `COARSEST_SIDE` px (at least one level)."""
    levels = 1
    while min(shape) // 2**levels >= COARSEST_SIDE:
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
    - `result`: a `jaxtex.FitResult`: the finest level's outcome, or
      `nonfinite_input` / `singular` (textureless images, no overlap) /
      `nonfinite`.

    No `inliers`: the fit has pixels, not points, and no robust loss or
    `scale` to set a threshold τ; the coverage mask of `jaxtex.warp_backward`
    (`return_mask=True`) says which template pixels the fit saw.

    Printed, a fit is one line: `AlignmentFit(successful, 14 steps over 3
    levels, rms 0.0123)` (the error in the images' units; a batch or a traced
    fit: its result's shape).
    """

    H: Float[Array, "3 3"]
    rms_error: Float[Array, ""]
    num_steps: Int[Array, " levels"]
    result: FitResult

    def __repr__(self):
        return summary("AlignmentFit", self.result, self.num_steps, "", self.rms_error)


def _zero_nonfinite(x):
    return jnp.where(jnp.isfinite(x), x, 0.0)


def _checked_images(template, image, init, levels, max_steps):
    """Shapes, dtypes and counts (trace time): `(template, image, H₀, levels, max_steps)`."""
    template = check_image("template", template)
    image = check_image("image", image)
    if template.shape[2] != image.shape[2]:
        raise ValueError(
            "`template` and `image` must have the same channels, "
            f"got {template.shape[2]} and {image.shape[2]}."
        )
    max_steps = check_positive_int("max_steps", max_steps)
    arrays = {"template": template, "image": image}
    arrays.update({} if init is None else {"init": jnp.asarray(init)})
    dtype = float_dtype(**arrays)
    template, image = template.astype(dtype), image.astype(dtype)
    H = jnp.eye(3, dtype=dtype) if init is None else jnp.asarray(init, dtype)
    check_shape("init", H, (3, 3))
    if levels is None:
        levels = min(_default_levels(template.shape[:2]), _default_levels(image.shape[:2]))
    return template, image, H, check_positive_int("levels", levels), max_steps


class _Fitted(NamedTuple):
    """What the coarse-to-fine loop hands on: the level-0 fit, its solution and the per-level steps."""

    H: Array
    solution: optx.Solution
    degenerate: Array
    value_finite: Array  # whether every level's H was finite
    num_steps: Array  # (levels,), level 0 first


def _coarse_to_fine(H, template, image, levels, *, solver, filter, max_steps, rcond, verbose) -> _Fitted:
    """Fit each level from the coarsest, each starting from the last; polish and judge at level 0.

    The chart is the same at every level: it lives in the images' own
    normalized coordinates (`_image_normalization` of the full images).
    `verbose`: each level's solver prints its steps, labelled with the level.
    """
    pyramid_t, pyramid_i = build_mipmap(template, levels=levels), build_mipmap(image, levels=levels)
    T_t = _image_normalization(template.shape[:2], H.dtype)
    T_i = _image_normalization(image.shape[:2], H.dtype)
    steps = [None] * levels
    value_finite = jnp.array(True)
    for k in reversed(range(levels)):
        tmpl_k = _zero_nonfinite(pyramid_t.level(k))
        img_k = _zero_nonfinite(pyramid_i.level(k))
        to_level = invert_homography(base_from_level(template.shape[:2], tmpl_k.shape[:2]).astype(H.dtype))
        from_level = base_from_level(image.shape[:2], img_k.shape[:2]).astype(H.dtype)
        # The start is held constant under autodiff (see `fit_homography`).
        chart = jax.lax.stop_gradient(HomographyChart.at(H, T_i, T_t))
        residuals = _photometric_residuals(chart, tmpl_k, img_k, to_level, from_level, filter)
        label = f"align_images level {k}" if verbose else None
        level_solver = prepare_solver(solver, H.dtype, progress=label)
        solution = solve(residuals, level_solver, 8, max_steps=max_steps, dtype=H.dtype)
        delta = solution.value
        if k == 0:
            # The residuals' rounding is relative to the images' values.
            floor = rcond * jnp.maximum(jnp.max(jnp.abs(tmpl_k)), jnp.max(jnp.abs(img_k)))
            delta, degenerate = polish(residuals, delta, rcond, floor)
        H = chart.homography(delta)
        steps[k] = solution.stats["num_steps"]
        value_finite = value_finite & jnp.all(jnp.isfinite(H))
    return _Fitted(H, solution, degenerate, value_finite, jnp.stack(steps))


def _photometric_rms(template, image, H, filter, finite):
    """√(Σ m (warped − template)² / (C Σ m)) at full resolution; inf for bad input or no overlap."""
    warped, mask = warp_backward(image, H, template.shape[:2], filter=filter, wrap="clamp", return_mask=True)
    covered = jnp.sum(mask)
    sq = jnp.sum(mask[..., None] * (warped - template) ** 2)
    rms = safe_sqrt(safe_divide(sq, covered * template.shape[2]))
    return jnp.where(finite & (covered > 0), rms, jnp.inf)


def _messages(max_steps) -> dict[str, str]:
    """`report`'s messages for `align_images`."""
    return dict(
        nonfinite="`align_images(template, image, init=...)` got non-finite (NaN or inf) input.",
        undetermined="`align_images(template, image)`: the images do not determine a homography "
        "(textureless, or the warp covers too little of the template).",
        not_converged=f"`align_images(..., max_steps={max_steps})` did not converge at level 0; "
        "increase `max_steps`.",
        failed="`align_images(...)`: the solver failed.",
    )


@compile_once(static=("levels", "max_steps", "solver", "verbose"))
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
    verbose: bool = False,
) -> AlignmentFit:
    """Direct photometric alignment: the homography `template_from_image` warping `image` onto `template`.

    Minimizes the brightness-constancy error over the template's pixels p
    (Lucas & Kanade 1981; Baker & Matthews, "Lucas–Kanade 20 years on", IJCV
    2004, forwards-additive form):

        min_H Σ_p m_p(H) ‖I(H⁻¹ p) − T(p)‖²,

    with I(H⁻¹ p) and the coverage mask m from `jaxtex.warp_backward(image, H, template.shape[:2],
    filter=filter, return_mask=True)`: pixels whose preimage falls outside `image` (or behind)
    count for nothing, partially covered ones in part. The mask is held constant in the
    Jacobian (as in Lucas–Kanade), so the fit is not drawn to cover fewer pixels. Solved by
    `optimistix.least_squares` coarse to fine on both MIP pyramids (level k
    maps by `inv(base_from_level(template)) @ H₀ @ base_from_level(image)`,
    x₀ = (x_k + ½)·W₀/W_k − ½), each level starting from the previous fit;
    large displacements need an `init` within a few coarse-level pixels.
    `result` is the finest level's (a coarse level hitting `max_steps` only
    hands on a rougher start). A textureless image or no overlap gives
    `FitResult.singular` and H = 0 (σ_min ≤ `rcond`·σ_max, default √ε, or
    σ_max ≤ `rcond`·max|pixel value|: a Jacobian of rounding noise).

    **Arguments:**
    - `template`: `(h, w, C)` reference image; `image`: `(H, W, C)` image to warp onto it (same C).
    - `init`: `(3, 3)` starting `template_from_image` (default identity).
    - `levels`: pyramid levels to use (default: down to a coarsest side ≥ 16 px).
    - `filter`: the warp's filter (`"bilinear"`, `"bicubic"`, ...; see `warp_backward`).
    - `solver`, `max_steps` (per level), `rcond`, `throw`, `verbose` (lines name their level): as in
      `jaxtex.fit_homography`.

    **Under your own `jax.jit`**, the string, int and bool options are static:
    `jax.jit(functools.partial(jaxtex.align_images, filter="bicubic"))`, or
    `jax.jit(jaxtex.align_images, static_argnames=("levels", "filter", "max_steps", "throw", "verbose"))`
    (a `solver` through `functools.partial`).

    **Returns:** a `jaxtex.AlignmentFit(H, rms_error, num_steps, result)`.
    """
    template, image, H, levels, max_steps = _checked_images(template, image, init, levels, max_steps)
    finite = jnp.all(jnp.isfinite(template)) & jnp.all(jnp.isfinite(image)) & jnp.all(jnp.isfinite(H))
    H = jnp.where(finite, H, jnp.eye(3, dtype=H.dtype))
    rcond = default_rcond(H.dtype, rcond)
    options = dict(solver=solver, filter=filter, max_steps=max_steps, rcond=rcond, verbose=verbose)
    fitted = _coarse_to_fine(H, template, image, levels, **options)
    template, image = _zero_nonfinite(template), _zero_nonfinite(image)
    rms = _photometric_rms(template, image, fitted.H, filter, finite)
    result = result_code(fitted.value_finite, fitted.solution.result, fitted.degenerate, finite)
    H = report(fitted.H, result, finite, fitted.degenerate, throw=throw, **_messages(max_steps))
    return AlignmentFit(H, rms, fitted.num_steps, result)
