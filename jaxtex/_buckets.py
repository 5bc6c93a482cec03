"""Work classes: a batch run in chunks of points of like cost, each skipping what none of its points needs.

A filter whose per-point work varies (anisotropic probes, Gaussian probes
along an ellipse) runs a static loop to the largest count and skips, at run
time, each step that no point of the batch needs (`_levels.where_needed`):
the batch pays for its worst point. `by_cost` sorts the points by their cost
(a small integer, such as a probe count), cuts the sorted order into chunks
of a static size, runs the filter on one chunk after another
(`jax.lax.map`), and puts the results back in the points' order. A chunk then
skips the steps none of ITS points needs, and the batch's cost follows
Σ cost rather than (points × max cost): with sorted costs, the chunks waste
at most (chunk size × the range of costs) of work in all
(docs/performance.md, "Work classes").

The points' values are moved by gathers only (a sort is a permutation), so
values are the same as without the classes; derivatives are the whole
batch's (`by_cost`). Under `jax.vmap` each chunk's skips become selects,
the same values at the full cost. `sum_while_needed` is the step loop such
a filter runs: the anisotropic filter runs it in one batch, where chunks
no longer paid once its probes gathered per tap; `by_cost` is for filters
whose steps stay dear.
"""

import functools

import jax
import jax.numpy as jnp

# Points per chunk and per group (docs/performance.md, "Work classes").
CHUNK_SIZE = 2**10
GROUP_SIZE = 16


def by_cost(fn, cost, operands, shared=(), *, chunk_size: int | None = None, group_size: int | None = None):
    """`fn(shared, *operands)` on a batch of points, run in chunks of points sorted by `cost`.

    `fn` is a function of `shared` (arrays every point reads, such as a
    MIP pyramid) and of arrays with one leading axis of points (a chunk),
    which returns a pytree of arrays with that leading axis; it must compute
    each point's result from that point's operands alone (the chunks group
    points anew). The result is `fn` applied to all points at once, in the
    points' order.

    Points are sorted in groups of `group_size` consecutive points (in the
    flattened order: along a row of a warp's block, where neighbours have
    like footprints), each group's cost the largest of its points'.

    Derivatives (forward and reverse) are `fn`'s on the whole batch at once,
    the same function: the chunks are for the undifferentiated call
    (docs/performance.md, "Work classes").

    **Arguments:**
    - `fn`: the per-point work, `fn(shared, *chunk_operands) -> pytree of (chunk, ...)`.
    - `cost`: integer, shape `(...)`: each point's cost (its points are sorted
      by it, cheapest first).
    - `operands`: a tuple of arrays of shape `(..., *rest)`, their leading
      axes `cost`'s.
    - `shared`: a pytree of arrays passed whole to every chunk.
    - `chunk_size`: points per chunk (static), a multiple of `group_size`. A
      batch of at most this many points runs as one call of `fn`, without
      sorting.
    - `group_size`: consecutive points sorted as one.

    Both default to the module's `CHUNK_SIZE` and `GROUP_SIZE`, read when
    `by_cost` is traced.

    **Returns:** `fn`'s pytree, each leaf `(..., *rest)` of the points' shape.
    """
    chunk_size = CHUNK_SIZE if chunk_size is None else chunk_size
    group_size = GROUP_SIZE if group_size is None else group_size
    if chunk_size % group_size:
        raise ValueError(f"`chunk_size` must be a multiple of `group_size` {group_size}, got {chunk_size}")
    batch = cost.shape
    points = cost.size
    flat = [x.reshape((points,) + x.shape[len(batch):]) for x in operands]
    if points <= chunk_size:
        return _unflatten(fn(shared, *flat), batch)
    run = jax.custom_jvp(functools.partial(_in_chunks, fn, chunk_size, group_size))

    @run.defjvp
    def _whole_batch(primals, tangents):
        # The transpose of each chunk's skipped probes would add a cotangent
        # of the whole of `shared` (the pyramid) per chunk and probe: the
        # gradient took 2.4× as long (docs/performance.md, "Work classes").
        _, shared, flat = primals
        return jax.jvp(lambda s, f: fn(s, *f), (shared, flat), tangents[1:])

    return _unflatten(run(cost.reshape(points), shared, flat), batch)


def _in_chunks(fn, chunk_size, group_size, cost, shared, flat):
    """`by_cost`'s chunked run on flattened points."""
    points = cost.shape[0]
    # Whole groups: the last point repeated (its cost does not raise its group's).
    tail = -points % group_size
    groups = (points + tail) // group_size
    order, where = sort_by(jnp.max(_pad_end(cost, tail).reshape(groups, group_size), axis=1),
                           chunk_size // group_size)
    chunks = order.shape[0] * group_size // chunk_size
    # Gathered in sorted order before the loop, not per chunk inside it: the
    # loop's inputs are then sliced.
    ordered = [_pad_end(x, tail).reshape((groups, group_size) + x.shape[1:])[order] for x in flat]
    ordered = [x.reshape((chunks, chunk_size) + x.shape[2:]) for x in ordered]
    values = jax.lax.map(lambda xs: fn(shared, *xs), ordered)

    def back(y):
        # Back to the points' order: group g sits at sorted position `where[g]`.
        y = y.reshape((chunks * chunk_size // group_size, group_size) + y.shape[2:])[where]
        return y.reshape((groups * group_size,) + y.shape[2:])[:points]

    return jax.tree_util.tree_map(back, values)


def sort_by(cost, chunk_size):
    """(order, where) of items sorted by cost, the order padded in front to a whole number of chunks.

    `order` (length a multiple of `chunk_size`) lists item indices cheapest
    first, its first entries repeating the cheapest item as padding, so that
    the padding joins the cheapest chunk and costs the least;
    `order[where[i]] == i`. Sorting keys k = cost·P + i (P items), all
    distinct, needs no index operand, which XLA:CPU sorts several times
    faster than (key, index) pairs; a batch too large for int32 keys sorts
    pairs.
    """
    items = cost.shape[0]
    pad = -items % chunk_size
    index = jnp.arange(items, dtype=jnp.int32)
    cost = cost.astype(jnp.int32)
    if int(jnp.iinfo(jnp.int32).max) // items > 2**12:
        # Costs below 2¹² fit such keys; clipped costs keep them in range and still sorted.
        order = jnp.sort(jnp.clip(cost, 0, 2**12 - 1) * items + index) % items
    else:
        order = jnp.argsort(cost, stable=True).astype(jnp.int32)
    where = jnp.zeros(items, jnp.int32).at[order].set(index + pad, unique_indices=True)
    order = jnp.concatenate([jnp.broadcast_to(order[:1], (pad,)), order])
    return order, where


def sum_while_needed(term, count, steps, zero):
    """Σ_k term(k) for k < `steps`, each term run only while some point has `count` > k.

    The points that need term k, those with count > k, shrink as k grows,
    so once no point needs term k none needs a later one: each term runs in
    a `lax.cond` nested in the previous one's, and a chunk whose largest
    count is n runs n terms and n + 1 conds, where a flat loop of
    `where_needed` would run `steps` conds (docs/performance.md, "Work
    classes"). The sum runs in the order of k, as that flat loop's does:
    the same values. Term 0 too runs in a cond (docs/performance.md, "Work
    in lax.cond").
    """

    def from_term(k, total):
        total = total + term(k)
        if k + 1 == steps:
            return total
        return jax.lax.cond(jnp.any(count > k + 1), functools.partial(from_term, k + 1), _same, total)

    return jax.lax.cond(jnp.any(count > 0), functools.partial(from_term, 0), _same, zero)


def _same(x):
    return x


def _pad_end(x, n):
    """`x` with its last entry (along axis 0) repeated `n` times."""
    return x if n == 0 else jnp.concatenate([x, jnp.broadcast_to(x[-1:], (n,) + x.shape[1:])])


def _unflatten(tree, batch):
    return jax.tree_util.tree_map(lambda y: y.reshape(batch + y.shape[1:]), tree)
