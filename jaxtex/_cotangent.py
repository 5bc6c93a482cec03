"""The image side of a bilinear lookup's derivative, written so that its transpose is a chosen scatter.

A bilinear lookup is linear in the image: with the 2×2 window of texels at
(row, col) … (row + 1, col + 1) around each point and its weights w_ab,

    t(p) = Σ_ab w_ab(p) · E[row(p) + a, col(p) + b],

where E is the image (or its tangent) extended past its edges by the wrap
mode. Reverse mode transposes this map into the image cotangent
ct_E[k] = Σ_{p, ab : window(p) + ab = k} w_ab(p) · ct(p): a scatter-add. The
two formulations here compute the same t and differ in what that transpose
is (docs/performance.md, "The image gradient"):

- `"scatter"`: one gather of (2, 2, C) windows, whose transpose is one
  scatter-add of 2×2×C windows — the fastest on XLA:CPU, whose scatter is a
  serial loop that contention does not slow;
- `"sorted"`: the windows sorted by texel, each run of equal windows read
  once, so that the transpose sums each run (a segmented scan) and scatters
  the sums at unique indices, with no two updates to one element: safe from
  the compare-and-swap loop that an XLA:GPU f32 scatter-add becomes, 450–2000×
  slower where many points tap one texel (jax-ml/jax#38806,
  openxla/xla#46225).

`"auto"` picks `"scatter"` on CPU and `"sorted"` elsewhere, when the program
is lowered (`jax.lax.platform_dependent`).
"""

import jax.numpy as jnp
from jax import lax
from jaxtyping import Array, Float, Int

# The image-gradient formulations, by option name; "auto" picks one per platform.
IMAGE_GRADIENTS = ("auto", "scatter", "sorted")

# How a wrap mode extends an image past its edges, as `jnp.pad` modes. "border"
# pads zeros: the border value is not the image's, its derivative is taken apart.
_PAD_MODES = {"clamp": "edge", "border": "constant", "repeat": "wrap", "mirror": "symmetric"}

# Texels of extension before the first: the clamps' reduced coordinates reach −2.
LOW = 2


def _high(n: int, wrap: str) -> int:
    """Texels of extension after the last: windows up to n + 2, or 2n + 1 for the mirror's period of 2n."""
    return n + 2 if wrap == "mirror" else 3


def extended(image: Float[Array, "H W C"], wrap: str) -> Float[Array, "He We C"]:
    """`image` extended past its edges as `wrap` reads it: E[LOW + i, LOW + j] = image[fix(i), fix(j)]."""
    height, width = image.shape[:2]
    pads = ((LOW, _high(height, wrap)), (LOW, _high(width, wrap)), (0, 0))
    return jnp.pad(image, pads, mode=_PAD_MODES[wrap])


def gather_windows(
    table: Float[Array, "He We C"], index: Int[Array, "*batch 2"]
) -> Float[Array, "*batch 2 2 C"]:
    """`table[i : i + 2, j : j + 2]` at each in-range `index = (i, j)`: one gather of (2, 2, C) slices."""
    batch = index.ndim - 1
    dims = lax.GatherDimensionNumbers(
        offset_dims=(batch, batch + 1, batch + 2), collapsed_slice_dims=(), start_index_map=(0, 1)
    )
    mode = lax.GatherScatterMode.PROMISE_IN_BOUNDS
    return lax.gather(table, index, dims, (2, 2, table.shape[2]), mode=mode)


def _scatter_form(table, index, weights):
    """The windows gathered at once (`gather_windows`); transposed, one scatter-add of 2×2×C windows."""
    return jnp.sum(weights[..., None] * gather_windows(table, index), axis=(-3, -2))


def _segmented_copy(values, head):
    """Each row of `values` replaced by the row at the head of its run (`head` marks run starts; rows
    off the heads are zero). Linear in `values`: the transpose sums each run into its head."""

    def combine(a, b):
        (value_a, head_a), (value_b, head_b) = a, b
        return jnp.where(head_b[:, None], value_b, value_a + value_b), head_a | head_b

    return lax.associative_scan(combine, (values, head))[0]


def sorted_rows(table: Float[Array, "N K"], key: Int[Array, "*batch"]) -> Float[Array, "*batch K"]:
    """`table[key]` for keys in [0, N), read so that the transpose scatters at unique indices only.

    Forward: sort the keys; gather the row of each run's head (other points
    read an index past the end, distinct, filled with 0: every index is
    unique); copy it down its run (`_segmented_copy`); put the rows back in
    point order (a permutation). The transpose runs these backwards: a gather
    by the permutation, a segmented sum, a scatter-add at unique indices.
    """
    batch = key.shape
    key = key.reshape(-1)
    n = key.size
    order = jnp.argsort(key)
    sorted_key = key[order]
    head = jnp.concatenate([jnp.ones((1,), bool), sorted_key[1:] != sorted_key[:-1]])
    at = jnp.where(head, sorted_key, table.shape[0] + jnp.arange(n, dtype=key.dtype))
    read = table.at[at].get(mode="fill", fill_value=0, unique_indices=True)
    runs = _segmented_copy(read, head)
    rows = jnp.zeros_like(runs).at[order].add(runs, unique_indices=True)
    return rows.reshape(*batch, table.shape[1])


def shifted_rows(flat: Float[Array, "N C"], shifts: tuple[int, ...]) -> Float[Array, "N K"]:
    """Row k: rows k + s of `flat` for each s in `shifts`, side by side (zeros past the end)."""
    C = flat.shape[1]
    pieces = [
        flat[s:] if s == 0 else jnp.concatenate([flat[s:], jnp.zeros((s, C), flat.dtype)]) for s in shifts
    ]
    return jnp.concatenate(pieces, axis=-1)


def _sorted_form(table, index, weights):
    """The windows read once per distinct window, in texel order (`sorted_rows` of the windows' table)."""
    He, We, C = table.shape
    # Row k holds the window whose top-left texel is k: texels k, k + 1, k + We, k + We + 1.
    windows = shifted_rows(table.reshape(He * We, C), (0, 1, We, We + 1))
    rows = sorted_rows(windows, index[..., 0] * We + index[..., 1])
    rows = rows.reshape(*index.shape[:-1], 2, 2, C)
    return jnp.sum(weights[..., None] * rows, axis=(-3, -2))


def in_form(image_gradient: str, scatter_form, sorted_form, *args):
    """`scatter_form(*args)` or `sorted_form(*args)`, one value's two formulations, as `image_gradient` says.

    `"auto"`: the scatter form on CPU and the sorted one elsewhere, chosen when the program is lowered.
    """
    if image_gradient == "auto":
        return lax.platform_dependent(*args, cpu=scatter_form, default=sorted_form)
    return {"scatter": scatter_form, "sorted": sorted_form}[image_gradient](*args)


def window_tangent(
    image: Float[Array, "H W C"],
    row: Int[Array, "*batch"],
    col: Int[Array, "*batch"],
    weights: Float[Array, "*batch 2 2"],
    *,
    wrap: str,
    image_gradient: str,
) -> Float[Array, "*batch C"]:
    """t = Σ_ab weights[..., a, b] · E[row + a, col + b], E the `extended` image, in the chosen formulation.

    `row`, `col`: the window's top-left texel, in [−LOW, n + 1] for clamps and
    [0, period] for periodic wraps (reduced coordinates' floors).
    """
    table = extended(image, wrap)
    index = jnp.stack([row + LOW, col + LOW], axis=-1)
    return in_form(image_gradient, _scatter_form, _sorted_form, table, index, weights)
