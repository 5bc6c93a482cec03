"""Warping whole images through a homography: backward (pull) and forward (push).

Both take `H = dst_from_src`, as OpenCV's `warpPerspective` does without
`WARP_INVERSE_MAP`. Output shapes are `(height, width)` — not OpenCV's
`(width, height)`.
"""

import functools
import itertools
import operator

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ._checks import as_shaped, check_option, float_dtype
from ._mipmap import MipMap, build_mipmap, check_mip_options, check_mipmap, filtered_lookup
from ._numerics import safe_divide
from ._projective import invert_homography
from ._sampling import FILTERS, border_vector, check_image, remap_with_coverage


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
    per pixel: XLA fuses the broadcast sums into one loop.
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

    XLA:CPU fuses this arithmetic into the lookup's gather loop unless a
    division ends it, so `own_kernels` says where it runs:
    - `True`: the double-`where` with its selects *before* the divisions
      (W = −1 and X, Y = 0 behind the camera, 1/W < 0 marking them), so each
      quotient is computed once per pixel in a kernel of its own. For
      lookups whose loop runs once per output value, which is once per
      channel, and for the MIP filters, which read x, y and 1/W in several
      kernels. Fused, the three-channel trilinear warp of
      benchmarks/aa_cost.py took 1.1× as long;
    - `False`: `safe_divide`'s select after the division, so that it all
      fuses into the loop, for a one-channel level-0 lookup (kernels of
      their own cost its bilinear warp 1.06×). No 1/W, and a finite X/W
      that overflows to ±inf is left to `interpolate`, which treats it as
      invalid.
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


def warp_backward(
    image: Float[ArrayLike, "H W C"],
    H: Float[ArrayLike, "3 3"],
    out_shape: tuple[int, int],
    *,
    filter: str = "bilinear",
    wrap: str = "border",
    border: float | Float[ArrayLike, " C"] = 0.0,
    return_mask: bool = False,
    supersample: int = 1,
    max_anisotropy: int = 16,
    lod_bias: float | Float[ArrayLike, ""] = 0.0,
    measure: str = "gl",
    axes: str = "columns",
    mipmap: MipMap | None = None,
    block_size: int | None = None,
) -> Float[Array, "h w C"] | tuple[Float[Array, "h w C"], Float[Array, "h w"]]:
    """Backward ("pull") warp: each destination pixel p samples the source at H⁻¹ p.

    `H` is `dst_from_src` and is used with its sign: a destination pixel whose
    preimage under the true (oriented) inverse has w ≤ 0 lies beyond the
    source plane's horizon, or at infinity, and gets `border`, never NaN.
    (OpenCV and kornia ignore the sign and show mirrored content there.)
    A singular H gives `border` everywhere.

    With a MIP filter (`"nearest_mipmap"`, `"trilinear"`, `"anisotropic"`,
    `"ewa"`), each pixel's footprint is the exact Jacobian of p ↦ uv(H⁻¹ p)
    at that pixel (closed form, `jaxtex.homography_jacobian`), and the
    pyramid is built from `image` on each call unless `mipmap=` is given.
    `supersample=n` averages n×n sub-pixel samples at ((k + ½)/n − ½) offsets,
    each with the footprint J/n, with any filter.

    **Arguments:**
    - `image`: source `(H, W, C)`, floating point.
    - `H`: `(3, 3)` homography `dst_from_src`.
    - `out_shape`: `(height, width)` of the output (static).
    - `filter`: `"nearest"`, `"bilinear"`, `"bicubic"` or a MIP filter (see
      `jaxtex.sample_mipmap`); `wrap`, `border`: as in `jaxtex.remap`.
    - `return_mask`: also return the coverage mask `(height, width)`: the part
      of each pixel's (level-0) filter weight that fell inside the source
      image, in [0, 1] (1 inside, 0 where the pixel saw nothing of the
      source), zero where the preimage is invalid; averaged over
      sub-samples. Fitting multiplies residuals by it — with
      `wrap="clamp"`, since with `"border"` the values of partly covered
      pixels already include the border colour and would bias a fit.
    - `supersample`, `max_anisotropy`, `lod_bias`, `measure`, `axes`, `mipmap`:
      anti-aliasing options, as in `jaxtex.sample_mipmap`.
    - `block_size`: output pixels processed at a time on the
      filtered/supersampled path: blocks of whole rows, each one vectorized
      pass over all its pixels' samples, run one after another
      (`jax.lax.map`), which bounds peak memory to a few times the output's;
      sub-samples are one pass each, accumulated. Default: 2¹⁶ pixels for
      `"anisotropic"` and `"ewa"`, which skip the probes and scan lines that
      no pixel of a block needs (so smaller blocks skip more: ×8 anisotropic
      on the aa_cost checkerboard took 1.45× as long in blocks of 2¹⁸), and
      2¹⁸ for the others, whose cost per pixel is fixed and whose gathers ran
      about 10 % faster in the larger blocks (benchmarks/RESULTS.md).

    **Returns:** the warped `(height, width, C)` image, and the mask if asked.
    """
    # Jitted as one program: run op by op (a call outside the user's jit), the
    # MIP filters took 13–19 s of compiling primitives on their first call,
    # against 1.6–4.6 s for the whole program (64×96×3,
    # benchmarks/compile_times.py). `out_shape` and the options
    # are static, the arrays (and `border`, `lod_bias`) traced.
    return _warp_backward(
        image, H, _check_out_shape(out_shape), filter=filter, wrap=wrap, border=border, return_mask=return_mask,
        supersample=supersample, max_anisotropy=max_anisotropy, lod_bias=lod_bias, measure=measure, axes=axes,
        mipmap=mipmap, block_size=block_size,
    )  # fmt: skip


@functools.partial(
    jax.jit,
    static_argnames=(
        "out_shape", "filter", "wrap", "return_mask", "supersample", "max_anisotropy", "measure", "axes",
        "block_size",
    ),
)  # fmt: skip
def _warp_backward(
    image, H, out_shape, *, filter, wrap, border, return_mask, supersample, max_anisotropy, lod_bias, measure, axes,
    mipmap, block_size,
):  # fmt: skip
    """`warp_backward`'s program, `out_shape` already checked."""
    image = check_image("image", image)
    H = as_shaped("H", H, (3, 3))
    check_mip_options(filter, wrap, measure, axes, max_anisotropy)
    if not (isinstance(supersample, int) and supersample >= 1):
        raise ValueError(f"`supersample` must be a positive int, got {supersample!r}.")
    dtype = float_dtype(image, H)
    image, H = image.astype(dtype), H.astype(dtype)
    src_from_dst = invert_homography(H)
    channels = image.shape[2]
    if filter in FILTERS and supersample == 1:
        # The plain path: one fused pass over the output.
        xs, ys = _grid_axes(out_shape, dtype)
        x, y, _, valid = _preimages(src_from_dst, xs, ys, own_kernels=channels > 1)
        value, coverage = remap_with_coverage(
            image, jnp.stack([x, y], axis=-1), valid, filter=filter, wrap=wrap, border=border
        )
        return (value, coverage) if return_mask else value

    src_shape = image.shape[:2]
    if filter not in FILTERS:
        if mipmap is None:
            mipmap = build_mipmap(image)
        check_mipmap(mipmap, channels=channels)
        mipmap = mipmap.astype(dtype)
        mip_shape = mipmap.shapes[0]
    border_c = border_vector(border, channels, dtype)
    n = supersample
    offsets = (jnp.arange(n, dtype=dtype) + 0.5) / n - 0.5
    lod_bias = jnp.asarray(lod_bias, dtype)
    height, width = out_shape
    if block_size is None:
        block_size = 2**16 if filter in ("anisotropic", "ewa") else 2**18
    blocks, rows = _block_rows(height, width, block_size)
    xs, _ = _grid_axes(out_shape, dtype)

    def samples(ys, dx, dy):
        """Value and coverage of one sub-sample (offset dx, dy) of each pixel of the grid (xs, ys)."""
        if filter not in FILTERS:
            return mip_samples(ys, dx, dy)
        x, y, _, valid = _preimages(src_from_dst, xs + dx, ys + dy, own_kernels=channels > 1)
        q = jnp.stack([x, y], axis=-1)
        # Coverage: the level-0 bilinear taps' weight inside the source. For
        # another filter only its weights are used, so under jit the bilinear
        # value's gathers are dead code; without `return_mask`, all of it is.
        bilinear, coverage = remap_with_coverage(
            image, q, valid, filter="bilinear", wrap=wrap, border=border_c
        )
        if filter == "bilinear":
            return bilinear, coverage  # the mask's own lookup is the value: not a second one
        if not return_mask:
            coverage = jnp.zeros((), dtype)  # not carried through the sub-sample loop
        value, _ = remap_with_coverage(image, q, valid, filter=filter, wrap=wrap, border=border_c)
        return value, coverage

    def mip_samples(ys, dx, dy):
        """`samples` with a MIP filter: per-pixel x, y, 1/W and the footprint's entries, each unstacked.

        Not stacked into `(..., 2)` and `(..., 2, 2)` arrays: XLA:CPU writes
        a stacked array used by several kernels to memory and reads it back
        (see `jaxtex._footprint.entries`).
        """
        x, y, r, valid = _preimages(src_from_dst, xs + dx, ys + dy, own_kernels=True)
        if return_mask:
            q = jnp.stack([x, y], axis=-1)
            _, coverage = remap_with_coverage(image, q, valid, filter="bilinear", wrap=wrap, border=border_c)
        else:
            coverage = jnp.zeros((), dtype)  # not carried through the sub-sample loop
        # Footprint of one sub-sample: the exact Jacobian of H⁻¹ at it,
        # J_ij = (S_ij − q_i S_2j) / W (`homography_jacobian`), over n, in
        # source pixels (texels of level 0), scaled to the pyramid's level 0
        # if it is a user's of another size.
        r = r / n
        S = src_from_dst
        rx = r if mip_shape == src_shape else r * (mip_shape[1] / src_shape[1])
        ry = r if mip_shape == src_shape else r * (mip_shape[0] / src_shape[0])
        J = (
            (S[0, 0] - x * S[2, 0]) * rx,
            (S[0, 1] - x * S[2, 1]) * rx,
            (S[1, 0] - y * S[2, 0]) * ry,
            (S[1, 1] - y * S[2, 1]) * ry,
        )
        value = filtered_lookup(
            mipmap,
            (x + 0.5) / src_shape[1],
            (y + 0.5) / src_shape[0],
            J,
            filter=filter,
            max_anisotropy=max_anisotropy,
            lod_bias=lod_bias,
            measure=measure,
            axes=axes,
            wrap=wrap,
            border=border_c,
        )
        return jnp.where(valid[..., None], value, border_c), coverage

    def block(first_row):
        """Value and coverage of rows first_row … first_row + rows − 1: one vectorized pass per sub-sample."""
        ys = first_row.astype(dtype) + jnp.arange(rows, dtype=dtype)
        if n == 1:
            return samples(ys, 0, 0)

        # Sub-samples one after another, accumulated: reducing an array of
        # all of them per pixel (a mean over interleaved axes) ran several
        # times slower on XLA's CPU backend, and held n² times the memory.
        def add(k, total):
            value, coverage = samples(ys, offsets[k % n], offsets[k // n])
            return total[0] + value, total[1] + coverage

        zero = jax.tree_util.tree_map(jnp.zeros_like, jax.eval_shape(samples, ys, 0.0, 0.0))
        value, coverage = jax.lax.fori_loop(0, n * n, add, zero)
        return value / (n * n), coverage / (n * n)

    if blocks == 1:
        value, coverage = block(jnp.zeros((), jnp.int32))
    else:
        # Rows past the output in the last block are computed and dropped.
        value, coverage = jax.lax.map(block, jnp.arange(blocks, dtype=jnp.int32) * rows)
        value = value.reshape(blocks * rows, width, channels)[:height]
        if return_mask:
            coverage = coverage.reshape(blocks * rows, width)[:height]
    return (value, coverage) if return_mask else value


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
    # Jitted as one program, as `warp_backward` is (op by op, its first call
    # took 3.9 s of compiling primitives, against 1.2 s).
    return _warp_forward(image, H, _check_out_shape(out_shape), splat=splat, border=border)


@functools.partial(jax.jit, static_argnames=("out_shape", "splat"))
def _warp_forward(image, H, out_shape, *, splat, border):
    """`warp_forward`'s program, `out_shape` already checked."""
    image = check_image("image", image)
    H = as_shaped("H", H, (3, 3))
    check_option("splat", splat, _SPLATS)
    dtype = float_dtype(image, H)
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
