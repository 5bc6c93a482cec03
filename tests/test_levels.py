"""`jaxtex._levels.sum_while_needed`: the probe loop of the anisotropic and EWA filters."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxtex._levels import sum_while_needed

COUNT = jnp.asarray([0, 2, 5, 1, 2], jnp.int32)
X = jnp.asarray([0.3, -1.2, 0.7, 2.0, 0.1])
STEPS = 6


def _term(x):
    # Term k of point i: masked past its count, as the filters mask their probes.
    return lambda k: jnp.where(k < COUNT, jnp.sin((k + 1) * x), 0.0)


def _loop(x):
    return sum_while_needed(_term(x), COUNT, STEPS, jnp.zeros_like(x))


def _flat(x):
    return sum(_term(x)(k) for k in range(STEPS))


LOOP = jax.jit(_loop)


def test_the_nested_loop_is_the_masked_sum_in_order_of_k_eager_jit_and_vmap():
    expected = np.asarray(_flat(X))
    np.testing.assert_array_equal(np.asarray(LOOP(X)), expected)  # same order of additions: bitwise
    np.testing.assert_array_equal(np.asarray(_loop(X)), expected)
    def point(x, n):
        return sum_while_needed(lambda k: jnp.where(k < n, jnp.sin((k + 1) * x), 0.0), n, STEPS, 0 * x)

    one = jax.jit(jax.vmap(point))
    np.testing.assert_array_equal(np.asarray(one(X, COUNT)), expected)


def test_a_batch_that_needs_no_term_returns_zero_and_gradients_are_the_flat_sums():
    none = jax.jit(lambda x: sum_while_needed(lambda k: jnp.sin(k + x), jnp.zeros(5, jnp.int32), STEPS,
                                              jnp.full_like(x, 7.0)))  # fmt: skip
    np.testing.assert_array_equal(np.asarray(none(X)), 7.0)
    grad = jax.jit(jax.grad(lambda x: jnp.sum(_loop(x) ** 2)))(X)
    np.testing.assert_allclose(np.asarray(grad), np.asarray(jax.grad(lambda x: jnp.sum(_flat(x) ** 2))(X)),
                               rtol=1e-12)  # fmt: skip
