"""Warping whole images through a homography: backward (pull) and forward (push).

Both take `H = dst_from_src`, as OpenCV's `warpPerspective` does without
`WARP_INVERSE_MAP`. Output shapes are `(height, width)` — not OpenCV's
`(width, height)`.
"""

import functools
import itertools
import operator
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ._checks import as_shaped, check_option, check_positive_int, float_dtype
from ._coords import to_uv
from ._cotangent import IMAGE_GRADIENTS
from ._filters import EWA, AbstractFilter, Anisotropic, resolve_filter
from ._mipmap import MipMap, build_mipmap, check_mipmap
from ._numerics import safe_divide
from ._projective import invert_homography
from ._sampling import FILTERS, WRAPS, border_vector, check_image, lookup_with_coverage


def _check_out_shape(out_shape) -> tuple[int, int]:
    # Any integer type is accepted (numpy's too: `tuple(np.array(shape) * 2)`),
    # and returned as Python ints; floats and bools are not sizes.
    try:
        items = tuple(out_shape)
        shape = tuple(operator.index(s) for s in items)
        ok = len(shape) == 2 and all(s > 0 and not isinstance(s, bool) for s in items)
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(f"`out_shape` must be (height, width) of positive ints, got {out_shape!r}.")
    return shape  # type: ignore[return-value]


def _projective_grid(H, xs, ys):
    """Homogeneous images `H · (x, y, 1)` of the grid of points `(xs[j], ys[i])`, each `(len(ys), len(xs))`.

    Computed as sums of a per-row and a per-column term, not as a 3×3 product
    per pixel (docs/performance.md, "The projective grid").
    """
    xs, ys = xs[None, :], ys[:, None]
    return [H[k, 0] * xs + (H[k, 1] * ys + H[k, 2]) for k in range(3)]


def _grid_axes(shape, dtype):
    """Pixel-centre coordinates `(xs, ys)` of a `(height, width)` grid."""
    height, width = shape
    return jnp.arange(width, dtype=dtype), jnp.arange(height, dtype=dtype)


def _preimages(src_from_dst, xs, ys, *, own_kernels):
    """Source points x = X/W, y = Y/W of the grid `(xs, ys)` under `src_from_dst`, 1/W, and their validity.

    Valid: in front (W > 0) with finite x, y; invalid points are at 0, with
    1/W = 0. Each of x, y, 1/W is `(len(ys), len(xs))`.

    `own_kernels` says where the arithmetic runs (docs/performance.md,
    "Preimages in kernels of their own"):
    - `True`: the double-`where` with its selects *before* the divisions
      (W = −1 and X, Y = 0 behind the camera, 1/W < 0 marking them), so each
      quotient is computed once per pixel in a kernel of its own: for
      several channels and for the MIP filters;
    - `False`: `safe_divide`'s select after the division, so that it all
      fuses into the lookup's loop, for a one-channel level-0 lookup. No
      1/W, and a finite X/W that overflows to ±inf is left to
      `interpolate`, which treats it as invalid.
    """
    X, Y, W = _projective_grid(src_from_dst, xs, ys)
    if own_kernels:
        front = W > 0
        W = jnp.where(front, W, -1)
        r, x, y = 1 / W, jnp.where(front, X, 0) / W, jnp.where(front, Y, 0) / W
        valid = (r > 0) & jnp.isfinite(x) & jnp.isfinite(y)
        return jnp.where(valid, x, 0), jnp.where(valid, y, 0), jnp.where(valid, r, 0), valid
    # Only for `interpolate`, whose own validity covers an overflowed X/W.
    valid = (W > 0) & jnp.isfinite(X) & jnp.isfinite(Y)
    return safe_divide(X, W, where=valid), safe_divide(Y, W, where=valid), None, valid


def _block_rows(height: int, width: int, block_size: int) -> tuple[int, int]:
    """(blocks, rows per block) splitting `height` rows into about `block_size`-pixel blocks."""
    blocks = max(1, min(height, -(-height * width // block_size)))
    return blocks, -(-height // blocks)


class _WarpPlan(NamedTuple):
    """The static options of a backward warp: a new value compiles a new program."""

    out_shape: tuple[int, int]
    wrap: str
    return_mask: bool
    supersample: int
    block_size: int
    image_gradient: str

    @staticmethod
    def of(spec, out_shape, wrap, return_mask, supersample, block_size, image_gradient) -> "_WarpPlan":
        """The options checked, `block_size` defaulted by the filter."""
        check_option("wrap", wrap, WRAPS)
        check_option("image_gradient", image_gradient, IMAGE_GRADIENTS)
        if block_size is None:
            block_size = SKIPPING_BLOCK_SIZE if isinstance(spec, (Anisotropic, EWA)) else BLOCK_SIZE
        supersample = check_positive_int("supersample", supersample)
        block_size = check_positive_int("block_size", block_size)
        return _WarpPlan(_check_out_shape(out_shape), wrap, bool(return_mask), supersample, block_size,
                         image_gradient)


def warp_backward(
    image: Float[ArrayLike, "H W C"],
    H: Float[ArrayLike, "3 3"],
    out_shape: tuple[int, int],
    *,
    filter: AbstractFilter | str = "bilinear",
    wrap: str = "border",
    border: float | Float[ArrayLike, " C"] = 0.0,
    return_mask: bool = False,
    supersample: int = 1,
    max_anisotropy: int | None = None,
    lod_bias: float | Float[ArrayLike, ""] | None = None,
    measure: str | None = None,
    axes: str | None = None,
    mipmap: MipMap | None = None,
    block_size: int | None = None,
    image_gradient: str = "auto",
) -> Float[Array, "h w C"] | tuple[Float[Array, "h w C"], Float[Array, "h w"]]:
    """Backward ("pull") warp: each destination pixel p samples the source at H⁻¹ p.

    `H` is `dst_from_src` and is used with its sign: a destination pixel whose
    preimage under the true (oriented) inverse has w ≤ 0 lies beyond the
    source plane's horizon, or at infinity, and gets `border`, never NaN.
    (OpenCV and kornia ignore the sign and show mirrored content there.)
    A singular H gives `border` everywhere.

    With a MIP filter (`jaxtex.NearestMipmap`, `Trilinear`, `Anisotropic`,
    `EWA`), each pixel's footprint is the exact Jacobian of p ↦ uv(H⁻¹ p)
    at that pixel (closed form, `jaxtex.homography_jacobian`), and the
    pyramid is built from `image` on each call unless `mipmap=` is given.
    `supersample=n` averages n×n sub-pixel samples at ((k + ½)/n − ½) offsets,
    each with the footprint J/n, with any filter.

    **Arguments:**
    - `image`: source `(H, W, C)`, floating point.
    - `H`: `(3, 3)` homography `dst_from_src`.
    - `out_shape`: `(height, width)` of the output (static).
    - `filter`: a filter spec or name, with `max_anisotropy`, `lod_bias`,
      `measure`, `axes` as in `jaxtex.sample_mipmap`; `wrap`, `border`: as
      in `jaxtex.remap`.
    - `return_mask`: also return the coverage mask `(height, width)`: the part
      of each pixel's (level-0 bilinear) weight that fell inside the source,
      in [0, 1], zero where the preimage is invalid; averaged over
      sub-samples. Fitting multiplies residuals by it — with `wrap="clamp"`,
      since with `"border"` partly covered pixels include the border colour.
    - `supersample`, `mipmap`: anti-aliasing options (see above).
    - `block_size`: output pixels processed at a time on the
      filtered/supersampled path: blocks of whole rows, each one vectorized
      pass over all its pixels' samples, run one after another
      (`jax.lax.map`), which bounds peak memory to a few times the output's;
      sub-samples are one pass each, accumulated. Default: 2¹⁶ pixels for
      `"anisotropic"` and `"ewa"`, 2¹⁸ for the others (docs/performance.md,
      "Block sizes").
    - `image_gradient`: how reverse mode forms the gradient with respect to
      `image` (or `mipmap`) of the lookups: `"scatter"`, one scatter-add of
      each pixel's taps (the 2×2 window of a bilinear lookup, the texels of
      each level a MIP filter reads); `"sorted"`, the taps sorted by texel
      and summed per texel first, then scattered at unique indices, which
      stays fast where many pixels tap one texel on GPUs, whose f32
      scatter-add serializes there; `"auto"` (default), `"scatter"` on CPU and
      `"sorted"` elsewhere (docs/performance.md, "The image gradient"). It
      replaces a given `mipmap`'s own `image_gradient`. Values and other
      derivatives are the same.

    **Returns:** the warped `(height, width, C)` image, and the mask if asked.
    """
    options = {"max_anisotropy": max_anisotropy, "lod_bias": lod_bias, "measure": measure, "axes": axes}
    spec = resolve_filter(filter, **options)
    plan = _WarpPlan.of(spec, out_shape, wrap, return_mask, supersample, block_size, image_gradient)
    # One jitted program (docs/performance.md, "Jitted programs").
    return _warp_backward(image, H, border, mipmap, spec, plan)


# Pixels per block of a warp's filtered path (docs/performance.md, "Block sizes"):
# filters that skip the work no pixel of a block needs take smaller blocks.
BLOCK_SIZE = 2**18
SKIPPING_BLOCK_SIZE = 2**16


@functools.partial(jax.jit, static_argnames="plan")
def _warp_backward(image, H, border, mipmap, spec, plan: _WarpPlan):
    """`warp_backward`'s program: the plain path, or the filtered one in blocks of rows."""
    image = check_image("image", image)
    H = as_shaped("H", H, (3, 3))
    dtype = float_dtype(image=image, H=H)
    image, H = image.astype(dtype), H.astype(dtype)
    src_from_dst = invert_homography(H)
    if not spec.uses_footprint and plan.supersample == 1:
        return _plain_warp(image, src_from_dst, border, spec.name, plan)
    if spec.uses_footprint:
        mipmap = build_mipmap(image) if mipmap is None else mipmap
        check_mipmap(mipmap, channels=image.shape[2])
        mipmap = mipmap.astype(dtype).with_image_gradient(plan.image_gradient)
    pull = _Pull(image, mipmap, src_from_dst, border_vector(border, image.shape[2], dtype), spec, plan)
    samples = _mip_samples if spec.uses_footprint else _level0_samples
    return _over_blocks(functools.partial(samples, pull), plan, image.shape[2], dtype)


def _plain_warp(image, src_from_dst, border, filter_name, plan):
    """A level-0 filter without sub-samples: one fused pass over the output."""
    xs, ys = _grid_axes(plan.out_shape, image.dtype)
    x, y, _, valid = _preimages(src_from_dst, xs, ys, own_kernels=image.shape[2] > 1)
    value, coverage = lookup_with_coverage(image, x, y, valid, filter=filter_name, wrap=plan.wrap,
                                           border=border, image_gradient=plan.image_gradient)  # fmt: skip
    return (value, coverage) if plan.return_mask else value


class _Pull(NamedTuple):
    """What every sub-sample of a filtered backward warp reads."""

    image: Array
    mipmap: MipMap | None
    src_from_dst: Array
    border: Array  # (C,)
    spec: AbstractFilter
    plan: _WarpPlan


def _coverage(pull, x, y, valid):
    """The level-0 bilinear taps' weight inside the source, or a zero scalar without `return_mask`.

    For another filter only its weights are used, so under jit the bilinear
    value's gathers are dead code; without `return_mask`, all of it is (and
    the zero is not carried through the sub-sample loop).
    """
    if not pull.plan.return_mask:
        return jnp.zeros((), pull.image.dtype)
    _, coverage = lookup_with_coverage(pull.image, x, y, valid, filter="bilinear",
                                       wrap=pull.plan.wrap, border=pull.border)  # fmt: skip
    return coverage


def _level0_samples(pull, ys, dx, dy):
    """Value and coverage of one sub-sample (offset dx, dy) of each pixel of rows `ys`, level-0 filter."""
    xs, _ = _grid_axes(pull.plan.out_shape, pull.image.dtype)
    x, y, _, valid = _preimages(pull.src_from_dst, xs + dx, ys + dy, own_kernels=pull.image.shape[2] > 1)
    value, coverage = lookup_with_coverage(pull.image, x, y, valid, filter=pull.spec.name,
                                           wrap=pull.plan.wrap, border=pull.border,
                                           image_gradient=pull.plan.image_gradient)  # fmt: skip
    if pull.spec.name != "bilinear":
        coverage = _coverage(pull, x, y, valid)  # the mask is bilinear's, whatever the filter
    elif not pull.plan.return_mask:
        coverage = jnp.zeros((), pull.image.dtype)
    return value, coverage


def _footprint_at(pull, x, y, r):
    """The `entries` of one sub-sample's footprint in texels of the pyramid's level 0.

    The exact Jacobian of H⁻¹ at the preimage q = (x, y), J_ij = (S_ij − q_i S_2j) / W
    (`homography_jacobian`, r = 1/W), over n for n×n sub-samples, in source
    pixels, scaled to the pyramid's level 0 if it is a user's of another size.
    """
    src_shape, mip_shape = pull.image.shape[:2], pull.mipmap.shapes[0]
    S = pull.src_from_dst
    r = r / pull.plan.supersample
    rx = r if mip_shape == src_shape else r * (mip_shape[1] / src_shape[1])
    ry = r if mip_shape == src_shape else r * (mip_shape[0] / src_shape[0])
    return (
        (S[0, 0] - x * S[2, 0]) * rx,
        (S[0, 1] - x * S[2, 1]) * rx,
        (S[1, 0] - y * S[2, 0]) * ry,
        (S[1, 1] - y * S[2, 1]) * ry,
    )


def _mip_samples(pull, ys, dx, dy):
    """Value and coverage of one sub-sample with a MIP filter: x, y, 1/W and the footprint unstacked.

    Not stacked into `(..., 2)` and `(..., 2, 2)` arrays (docs/performance.md,
    "Unstacked footprints").
    """
    xs, _ = _grid_axes(pull.plan.out_shape, pull.image.dtype)
    x, y, r, valid = _preimages(pull.src_from_dst, xs + dx, ys + dy, own_kernels=True)
    coverage = _coverage(pull, x, y, valid)
    height, width = pull.image.shape[:2]
    value = pull.spec.lookup(pull.mipmap, to_uv(x, width), to_uv(y, height), _footprint_at(pull, x, y, r),
                             wrap=pull.plan.wrap, border=pull.border)  # fmt: skip
    return jnp.where(valid[..., None], value, pull.border), coverage


def _pixel_block(samples, first_row, rows, n, dtype):
    """Value and coverage of rows first_row … first_row + rows − 1: one vectorized pass per sub-sample.

    Sub-samples run one after another, accumulated (docs/performance.md,
    "Sub-samples accumulated").
    """
    ys = first_row.astype(dtype) + jnp.arange(rows, dtype=dtype)
    if n == 1:
        return samples(ys, 0, 0)
    offsets = (jnp.arange(n, dtype=dtype) + 0.5) / n - 0.5

    def add(k, total):
        value, coverage = samples(ys, offsets[k % n], offsets[k // n])
        return total[0] + value, total[1] + coverage

    zero = jax.tree_util.tree_map(jnp.zeros_like, jax.eval_shape(samples, ys, 0.0, 0.0))
    value, coverage = jax.lax.fori_loop(0, n * n, add, zero)
    return value / (n * n), coverage / (n * n)


def _over_blocks(samples, plan, channels, dtype):
    """The whole output, block of rows after block of rows (`jax.lax.map`), as `warp_backward` returns it."""
    height, width = plan.out_shape
    blocks, rows = _block_rows(height, width, plan.block_size)
    block = functools.partial(_pixel_block, samples, rows=rows, n=plan.supersample, dtype=dtype)
    if blocks == 1:
        value, coverage = block(jnp.zeros((), jnp.int32))
    else:
        # Rows past the output in the last block are computed and dropped.
        value, coverage = jax.lax.map(block, jnp.arange(blocks, dtype=jnp.int32) * rows)
        value = value.reshape(blocks * rows, width, channels)[:height]
        if plan.return_mask:
            coverage = coverage.reshape(blocks * rows, width)[:height]
    return (value, coverage) if plan.return_mask else value


# A splat spreads a point over the destination pixels with the same taps an
# interpolating filter gathers them with.
_SPLATS = ("nearest", "bilinear")


def warp_forward(
    image: Float[ArrayLike, "H W C"],
    H: Float[ArrayLike, "3 3"],
    out_shape: tuple[int, int],
    *,
    splat: str = "nearest",
    border: float | Float[ArrayLike, " C"] = 0.0,
) -> tuple[Float[Array, "h w C"], Float[Array, "h w"]]:
    """Forward ("push") warp: each source pixel q is splatted at H q.

    The lecture's forward mapping: easy, but it leaves holes wherever the map
    magnifies. Each source pixel adds `weight · value` and `weight` into the
    destination pixels it lands on — one (`splat="nearest"`) or the four
    around it with bilinear (tent) weights (`splat="bilinear"`) — and the
    result is their ratio. Source pixels that map behind (w ≤ 0) or off the
    output are dropped.

    **Returns:** `(warped, weight)`: the splatted image, already divided by the
    weight where weight > 0 and `border` elsewhere, and the per-pixel weight
    `(height, width)` — zero in the holes, so they are visible.
    """
    # Jitted as one program (docs/performance.md, "Jitted programs").
    return _warp_forward(image, H, _check_out_shape(out_shape), splat=splat, border=border)


@functools.partial(jax.jit, static_argnames=("out_shape", "splat"))
def _warp_forward(image, H, out_shape, *, splat, border):
    """`warp_forward`'s program, `out_shape` already checked."""
    image = check_image("image", image)
    H = as_shaped("H", H, (3, 3))
    check_option("splat", splat, _SPLATS)
    dtype = float_dtype(image=image, H=H)
    image, H = image.astype(dtype), H.astype(dtype)
    out_h, out_w = out_shape
    channels = image.shape[2]
    X, Y, W = _projective_grid(H, *_grid_axes(image.shape[:2], dtype))
    valid = (W > 0) & jnp.isfinite(X) & jnp.isfinite(Y)
    # Clip far targets (the clip keeps the int conversion in range; they are
    # dropped as off-output below either way).
    x = jnp.clip(safe_divide(X, W, where=valid), -2, out_w + 1)
    y = jnp.clip(safe_divide(Y, W, where=valid), -2, out_h + 1)
    values = image.reshape(-1, channels)
    total = jnp.zeros((out_h * out_w, channels), dtype)
    weight = jnp.zeros((out_h * out_w,), dtype)
    taps_of = FILTERS[splat][0]
    for (iy, wy), (ix, wx) in itertools.product(taps_of(y), taps_of(x)):
        iy, ix = iy.astype(jnp.int32), ix.astype(jnp.int32)
        hit = valid & (iy >= 0) & (iy < out_h) & (ix >= 0) & (ix < out_w)
        # Index out_h·out_w is out of range: mode="drop" discards those.
        index = jnp.where(hit, iy * out_w + ix, out_h * out_w).reshape(-1)
        w = jnp.where(hit, wy * wx, 0).reshape(-1)
        total = total.at[index].add(w[:, None] * values, mode="drop")
        weight = weight.at[index].add(w, mode="drop")
    border = jnp.broadcast_to(border_vector(border, channels, dtype), total.shape)
    covered = weight > 0
    warped = jnp.where(covered[:, None], safe_divide(total, weight[:, None], where=covered[:, None]), border)
    return warped.reshape(out_h, out_w, channels), weight.reshape(out_h, out_w)
