"""Work classes (`jaxtex._buckets.by_cost`): points run in chunks of like cost, results in the points' order.

The function is internal, kept for filters whose per-point work varies
(the anisotropic filter's probe loop, run by it here, is checked against
one batch, bitwise; derivatives are the whole batch's by construction,
checked on `by_cost` itself). Shapes are small and the chunks tiny
(a few points), so that the sorting, padding and chunking all happen.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_eager_matches_jit, assert_vmap_matches_loop

import jaxtex
from jaxtex import _buckets
from jaxtex._anisotropic import major_axis, probe_count, probes_along_axis
from jaxtex._footprint import entries, log2_clamped

_rng = np.random.default_rng(19)
# 5 × 7 = 35 points: 9 groups of 4 (one point of padding), 3 chunks of 12
# (one group of padding in front).
COST = jnp.asarray(_rng.integers(0, 5, size=(5, 7)), jnp.int32)
X = jnp.asarray(_rng.normal(size=(5, 7)))
Y = jnp.asarray(_rng.normal(size=(5, 7, 3)))
SHARED = {"scale": jnp.asarray([0.5, -2.0, 3.0]), "shift": jnp.asarray(0.25)}  # a pytree, as a pyramid is
CHUNK, GROUP = 12, 4


def work(shared, x, y):
    """A per-point function of both operands and the shared array: (chunk,), (chunk, 3) → pytree."""
    scale = jnp.broadcast_to(shared["scale"], y.shape)
    return {"a": jnp.sin(x) * y[..., 0] + shared["shift"], "b": y * scale + x[..., None]}


def chunked(x, y, cost=COST, shared=SHARED):
    return _buckets.by_cost(work, cost, (x, y), shared, chunk_size=CHUNK, group_size=GROUP)


CHUNKED = jax.jit(chunked)


def test_results_come_back_in_the_points_order_eager_and_jitted():
    got = CHUNKED(X, Y)
    expected = work(SHARED, X, Y)
    for key in expected:
        assert got[key].shape == expected[key].shape
        np.testing.assert_array_equal(got[key], expected[key], err_msg=key)
    # Op by op: one operand and the simplest work, as each primitive compiles on its own.
    def double(x):
        return _buckets.by_cost(lambda _, x: 2 * x, COST, (x,), chunk_size=CHUNK, group_size=GROUP)

    assert_eager_matches_jit(double, X, rtol=0, atol=0)


def test_chunks_hold_points_of_like_cost():
    # With groups of one point, the costs seen by the chunks are the sorted
    # costs: each point's chunk's largest cost exceeds its own by at most the
    # costs' range in all (the bound the module states), padding included.
    def chunk_max(_, cost):
        return jnp.broadcast_to(jnp.max(cost), cost.shape)

    cost = COST.reshape(-1)
    seen = jax.jit(lambda c: _buckets.by_cost(chunk_max, c, (c,), chunk_size=4, group_size=1))(cost)
    assert np.all(seen >= cost)
    assert int(jnp.sum(seen - cost)) <= 4 * int(cost.max() - cost.min())
    order, where = jax.jit(_buckets.sort_by, static_argnums=1)(cost, 4)
    assert order.shape == (36,) and np.all(np.diff(np.asarray(cost)[order]) >= 0)
    np.testing.assert_array_equal(np.asarray(order)[np.asarray(where)], np.arange(35))


def test_gradients_are_those_of_the_whole_batch():
    def loss(f, x, y, shared):
        out = f(x, y, shared)
        return jnp.sum(out["a"] ** 2) + jnp.sum(jnp.cos(out["b"]))

    whole = functools.partial(loss, lambda x, y, s: work(s, x, y))
    in_chunks = functools.partial(loss, lambda x, y, s: chunked(x, y, shared=s))
    grads = jax.jit(jax.grad(in_chunks, (0, 1, 2)))(X, Y, SHARED)
    expected = jax.jit(jax.grad(whole, (0, 1, 2)))(X, Y, SHARED)
    close = functools.partial(np.testing.assert_allclose, rtol=1e-13, atol=1e-13)
    jax.tree_util.tree_map(close, grads, expected)
    tangents = (jnp.ones_like(X), jnp.ones_like(Y))
    _, got = jax.jvp(lambda x, y: chunked(x, y)["a"], (X, Y), tangents)
    _, expected = jax.jvp(lambda x, y: work(SHARED, x, y)["a"], (X, Y), tangents)
    np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-13)


def test_vmap_matches_a_loop():
    costs = jnp.stack([COST, 4 - COST])
    f = functools.partial(CHUNKED, shared=SHARED)
    assert_vmap_matches_loop(f, jnp.stack([X, -X]), jnp.stack([Y, Y]), costs, rtol=0, atol=0)


def test_a_small_batch_runs_whole_and_a_chunk_must_hold_whole_groups():
    # At most one chunk of points: `fn` sees them all at once, unsorted.
    seen = _buckets.by_cost(lambda _, x: x, COST, (X,), chunk_size=35, group_size=5)
    np.testing.assert_array_equal(seen, X)
    with pytest.raises(ValueError, match="multiple of `group_size` 4, got 10"):
        _buckets.by_cost(work, COST, (X, Y), SHARED, chunk_size=10, group_size=4)


# --- the anisotropic filter in chunks -------------------------------------------

# One channel: its texels are stored with an apron (`MipMap`).
MIPMAP = jaxtex.build_mipmap(jnp.asarray(_rng.uniform(size=(16, 24, 1))))
# 203 points with footprints of 0.3 to 12 texels and axis ratios 1 to 6, so
# that max_anisotropy 3 gives every probe count 1 … 3.
N_POINTS = 203
UV_POINTS = jnp.asarray(_rng.uniform(-0.2, 1.2, size=(N_POINTS, 2)))
_scale = _rng.uniform(0.3, 12.0, size=(N_POINTS, 1, 1))
_ratio = _rng.uniform(1.0, 6.0, size=(N_POINTS, 1, 1))
_angle = _rng.uniform(0, np.pi, size=N_POINTS)
_cos, _sin = np.cos(_angle), np.sin(_angle)
_rot = np.stack([np.stack([_cos, -_sin], -1), np.stack([_sin, _cos], -1)], -2)
J_TEXELS = jnp.asarray(_rot @ (np.diag([1.0, 0.0]) * _ratio + np.diag([0.0, 1.0])) * _scale / _ratio)


def probes_in_chunks(mipmap, uv, J, *, chunk_size):
    """The anisotropic filter's probes on the points, by `by_cost` in chunks of `chunk_size`.

    The filter itself runs its probes in one batch (docs/performance.md,
    "Work classes"); this checks that its probe loop, the work EWA's probes
    will share, gives the same values in chunks of like probe count.
    """
    p_max, p_min, (ax, ay) = major_axis(entries(J), "singular")
    count = probe_count(p_max, p_min, 3)
    lam = log2_clamped(p_max / count, 0.25, MIPMAP.num_levels)
    height, width = MIPMAP.shapes[0]
    operands = (uv[..., 0], uv[..., 1], ax / width, ay / height, count, lam)
    probes = functools.partial(probes_along_axis, wrap="repeat", max_anisotropy=3)
    shared = (mipmap, jnp.zeros((1,), uv.dtype))
    cost = count.astype(jnp.int32)
    return _buckets.by_cost(probes, cost, operands, shared, chunk_size=chunk_size, group_size=4)


def test_anisotropic_probes_in_chunks_are_the_whole_batch_bitwise():
    whole = jax.jit(functools.partial(probes_in_chunks, chunk_size=10**6))
    chunked = jax.jit(functools.partial(probes_in_chunks, chunk_size=32))
    np.testing.assert_array_equal(chunked(MIPMAP, UV_POINTS, J_TEXELS), whole(MIPMAP, UV_POINTS, J_TEXELS))
    p_max, p_min, _ = major_axis(entries(J_TEXELS), "singular")
    counts = probe_count(p_max, p_min, 3)
    assert set(np.asarray(counts).astype(int)) == {1, 2, 3}
