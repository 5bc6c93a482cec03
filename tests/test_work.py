"""`jaxtex._work.sum_over_counts`: the probe loop of the anisotropic and EWA filters."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxtex._work import TILE, sum_over_counts

STEPS = 8
# Six tiles (the last one padded) whose largest counts are 1, 7, 2, 0, 7, 3: the pairs
# (tile, k) are 5 + 4 + 3 + 2 · 4 = 20, four chunks of six against a loop's seven terms,
# and chunk 2 holds terms 3, 4 and 5 of the same two tiles (a tile added to three times
# in one scatter).
_MAXIMA = [1, 7, 2, 0, 7, 3]
_RNG = np.random.default_rng(7)


def _counts():
    tiles = [_RNG.integers(0, m + 1, TILE) for m in _MAXIMA]
    for tile, m in zip(tiles, _MAXIMA):
        tile[0] = m
    return np.concatenate(tiles)[:1500].reshape(5, 300)  # 1500 points: six tiles, the last padded


COUNT = jnp.asarray(_counts(), jnp.int32)
X = jnp.asarray(_RNG.normal(size=COUNT.shape))
Y = jnp.asarray(_RNG.normal(size=COUNT.shape))


def _term(k, xy):
    x, y = xy
    return jnp.stack([jnp.sin((k + 1) * x), k * y + x * x], axis=-1)


def _tiled(x, y, count):
    return sum_over_counts(_term, count, (x, y), STEPS)


def _flat(x, y, count):
    """The loop it stands for: every term for every point, masked past the point's count."""
    total = jnp.zeros(count.shape + (2,), x.dtype)
    for k in range(STEPS):
        total = total + jnp.where((k < count)[..., None], _term(jnp.full(count.shape, k), (x, y)), 0)
    return total


TILED = jax.jit(_tiled)


def test_the_tiled_sum_is_the_masked_loop_in_order_of_k_eager_jit_and_vmap():
    assert 5 * TILE < COUNT.size < 6 * TILE
    expected = np.asarray(_flat(X, Y, COUNT))
    np.testing.assert_array_equal(np.asarray(TILED(X, Y, COUNT)), expected)  # same additions: bitwise
    np.testing.assert_array_equal(np.asarray(_tiled(X, Y, COUNT)), expected)
    rows = jax.jit(jax.vmap(_tiled))(X, Y, COUNT)
    np.testing.assert_array_equal(np.asarray(rows), np.asarray(jax.vmap(_flat)(X, Y, COUNT)))


def test_only_the_chunks_that_hold_pairs_run():
    runs = []

    def term(k, xy):
        jax.debug.callback(lambda: runs.append(1))
        return _term(k, xy)

    counted = jax.jit(lambda x, y, count: sum_over_counts(term, count, (x, y), STEPS))
    jax.block_until_ready(counted(X, Y, COUNT))
    assert len(runs) == 4  # ⌈20 pairs / 6 tiles⌉, where a loop over k would run 7
    runs.clear()
    jax.block_until_ready(counted(X, Y, jnp.minimum(COUNT, 1)))
    assert len(runs) == 1
    runs.clear()
    none = counted(X, Y, jnp.zeros_like(COUNT))
    assert not runs
    np.testing.assert_array_equal(np.asarray(none), 0.0)


def test_counts_past_the_steps_are_clipped_and_gradients_are_the_loops():
    np.testing.assert_array_equal(np.asarray(TILED(X, Y, COUNT + 5)), np.asarray(_flat(X, Y, COUNT + 5)))

    def loss(f):
        return lambda x, y: jnp.sum(jnp.cos(f(x, y, COUNT)))

    tiled = jax.jit(jax.grad(loss(_tiled), argnums=(0, 1)))(X, Y)
    flat = jax.grad(loss(_flat), argnums=(0, 1))(X, Y)
    for a, b in zip(tiled, flat):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=1e-14)


def test_a_point_at_a_time_under_vmap_is_the_loop_too():
    # A vmapped render samples one point at a time: no tile of 256 around each point.
    points = jax.vmap(lambda x, y, n: sum_over_counts(_term, n, (x, y), STEPS))
    x, y, count = X.reshape(-1)[:700], Y.reshape(-1)[:700], COUNT.reshape(-1)[:700]
    np.testing.assert_array_equal(np.asarray(jax.jit(points)(x, y, count)), np.asarray(_flat(x, y, count)))
    jaxpr = str(jax.make_jaxpr(points)(x, y, count))
    assert "scatter" not in jaxpr and "sort" not in jaxpr
