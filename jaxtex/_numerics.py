"""NaN-safe elementary operations: the double-`where` pattern, written once.

`jnp.where(ok, a / b, fallback)` is not enough under autodiff: the gradient of
the branch not taken is still evaluated and multiplied by zero, and
`0 * inf = nan`. The double-`where` first replaces the singular operand by a
harmless value, so both branches are finite, and then selects
(see the JAX FAQ, "Gradients contain NaN where using `where`").
"""

import math

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Bool, Float


def safe_divide(
    numerator: Float[ArrayLike, "..."],
    denominator: Float[ArrayLike, "..."],
    *,
    where: Bool[ArrayLike, "..."] | None = None,
    fallback: float | Float[ArrayLike, "..."] = 0.0,
) -> Float[Array, "..."]:
    """`numerator / denominator` where `where` holds (default: denominator ≠ 0),
    `fallback` elsewhere; values and gradients finite on both sides."""
    numerator = jnp.asarray(numerator)
    denominator = jnp.asarray(denominator)
    ok = denominator != 0 if where is None else jnp.asarray(where)
    safe = jnp.where(ok, denominator, jnp.ones_like(denominator))
    return jnp.where(ok, numerator / safe, fallback)


def safe_sqrt(x: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
    """`sqrt(max(x, 0))` with a zero (not infinite) gradient at x ≤ 0."""
    x = jnp.asarray(x)
    ok = x > 0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, x, jnp.ones_like(x))), 0.0)


def safe_norm(v: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """Euclidean norm over the last axis; zero (with zero gradient) for the zero vector."""
    v = jnp.asarray(v)
    return safe_sqrt(dot(v, v))


def safe_normalize(v: Float[ArrayLike, "... n"]) -> Float[Array, "... n"]:
    """`v / |v|` over the last axis; the zero vector stays zero, gradients finite."""
    v = jnp.asarray(v)
    n = safe_norm(v)
    return safe_divide(v, n[..., None])


def safe_arctan2(y: Float[ArrayLike, "..."], x: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
    """`arctan2(y, x)`, 0 with zero gradient at the origin (where arctan2's gradient is 0/0).

    Below float64 it is `arctan2_polynomial` (within 2.2 ulp of the true
    angle in float32), about 15× faster than XLA's `atan2` on the CPU, which
    calls a scalar routine per element and dominated the cost of rendering
    a sphere (docs/performance.md, "Renders"); float64 keeps `jnp.arctan2`.
    """
    y, x = jnp.asarray(y), jnp.asarray(x)
    origin = (x == 0) & (y == 0)
    y, x = jnp.where(origin, 0.0, y), jnp.where(origin, 1.0, x)
    exact = jnp.result_type(y, x) == jnp.float64
    return jnp.where(origin, 0.0, jnp.arctan2(y, x) if exact else arctan2_polynomial(y, x))


# atan(a)/a as a polynomial in s = a² on a ∈ [0, 1], lowest degree first: a
# least-squares fit at 4000 Chebyshev nodes, reweighted towards the minimax
# error (Lawson's iteration), degree 8; |error| of a·p(a²) ≤ 1.1e-7 on [0, 1],
# ≤ 1.9 ulp in float32 (tests/test_numerics.py re-checks the bound).
ARCTAN_COEFFICIENTS = (
    0.9999999864226105, -0.33333094235089067, 0.19993058087852125, -0.14207159102645045,
    0.10654763318167443, -0.07533840205549241, 0.04304115036294272, -0.016284033642516228,
    0.0029037952641316005,
)


def arctan2_polynomial(y: Float[ArrayLike, "..."], x: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
    """arctan2(y, x) by octant reduction and a polynomial: elementwise arithmetic that vectorizes.

    With a = min(|x|, |y|)/max(|x|, |y|) ∈ [0, 1], atan(a) = a · p(a²)
    (`ARCTAN_COEFFICIENTS`), then π/2 − · where |y| > |x|, π − · where x < 0,
    and the sign of y (Abramowitz & Stegun 4.4.3–4.4.8's identities). 0 at
    the origin; −0 for y is treated as +0.
    """
    y, x = jnp.asarray(y), jnp.asarray(x)
    ax, ay = jnp.abs(x), jnp.abs(y)
    big, small = jnp.maximum(ax, ay), jnp.minimum(ax, ay)
    a = safe_divide(small, big)
    s = a * a
    p = ARCTAN_COEFFICIENTS[-1]
    for c in ARCTAN_COEFFICIENTS[-2::-1]:
        p = p * s + c
    angle = a * p
    angle = jnp.where(ay > ax, math.pi / 2 - angle, angle)
    angle = jnp.where(x < 0, math.pi - angle, angle)
    return jnp.where(y < 0, -angle, angle)

def dot(a: Float[ArrayLike, "... n"], b: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """a · b over the last axis as a sum of products, which XLA fuses into the elementwise loop around it.

    A per-pixel `a @ b` of 3-vectors, once vmapped over an image, becomes a
    dot kernel of its own (docs/performance.md, "Small products in the loop").
    """
    a, b = jnp.asarray(a), jnp.asarray(b)
    return sum(a[..., k] * b[..., k] for k in range(a.shape[-1]))


def dot_kernel(a: Float[ArrayLike, "... n"], b: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """a · b over the last axis, as a product with a vector of ones: computed once for all its consumers.

    For a product that several consumers share, or that stands behind a
    costly chain (a hit, a normal): as a sum of products (`dot`) XLA:CPU
    fuses the chain into, and recomputes it in, each consumer, and as
    `jnp.sum(a * b, -1)` it runs the reduction in an XNNPACK kernel of its
    own, 0.3–0.6 ms for an image's 3-vectors. The product with ones is
    rewritten into a reduction that XLA:CPU keeps in a loop kernel of its
    own (docs/performance.md, "Reductions as kernels of their own").
    """
    return sum_kernel(jnp.asarray(a) * jnp.asarray(b))


def sum_kernel(x: Float[ArrayLike, "... n"]) -> Float[Array, "..."]:
    """The sum over the last axis as a product with a vector of ones, computed once (`dot_kernel`)."""
    x = jnp.asarray(x)
    # HIGHEST: a float32 dot may otherwise run in TF32 or bfloat16 passes on a GPU or TPU.
    return jnp.dot(x, jnp.ones(x.shape[-1], x.dtype), precision="highest")


def any_computed(*flags: Bool[ArrayLike, "..."]) -> Bool[Array, "..."]:
    """Whether any of the flags holds, computed once for all the mask's consumers.

    A mask behind a costly chain (a surface's roots, a homography's
    division), read by a lookup's kernel for its select: as `a | b` XLA:CPU
    fuses the whole chain into that kernel and runs it there again. As the
    flags' sum by `sum_kernel`, a reduction, it has a kernel of its own
    (docs/performance.md, "Renders"). Exact: a sum of a few ones.
    """
    return _flag_sum(flags) > 0


def all_computed(*flags: Bool[ArrayLike, "..."]) -> Bool[Array, "..."]:
    """Whether all of the flags hold, computed once for all the mask's consumers (`any_computed`)."""
    return _flag_sum(flags) >= len(flags)


def _flag_sum(flags):
    return sum_kernel(jnp.stack(jnp.broadcast_arrays(*flags), axis=-1).astype(jnp.result_type(float)))


def matvec(
    m: Float[ArrayLike, "... m n"],
    v: Float[ArrayLike, "... n"],
    offset: Float[ArrayLike, "... n"] | None = None,
) -> Float[Array, "... m"]:
    """m (v − offset), each entry a sum of scalar products: `dot`'s reason, for a small matrix.

    Written entry by entry, so that a per-pixel vector is a stack of scalars
    whose entries, sliced back out by a consumer, are those scalars again;
    a vector op on the stack (a sum of scaled columns, `v − offset`) made an
    `(N, 3)` array that XLA:CPU ran element by element (docs/performance.md,
    "Renders"). `offset` (`(..., n)` or None) is subtracted entrywise.
    """
    m, v = jnp.asarray(m), jnp.asarray(v)
    n = m.shape[-1]
    parts = [v[..., k] if offset is None else v[..., k] - jnp.asarray(offset)[..., k] for k in range(n)]
    return jnp.stack([sum(m[..., i, k] * parts[k] for k in range(n)) for i in range(m.shape[-2])], axis=-1)


def stack_computed(components) -> Array:
    """`jnp.stack(components)`, each component computed in an elementwise loop of its own first.

    XLA fuses a stack with the arithmetic producing its parts, and on the CPU
    a loop whose root is a concatenation runs element by element, not in
    vector lanes: a sphere's or cylinder's uv (an arctangent per entry) cost
    10–50× its own arithmetic so. An optimization barrier on the parts
    measured faster; it changes no value. Like `_scene._computed_once`'s, it
    acts before XLA:CPU's fusion pass, whose input holds no barrier
    (docs/performance.md, "Renders").
    """
    return jnp.stack(jax.lax.optimization_barrier(tuple(components)))
