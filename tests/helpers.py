"""Shared test helpers: finite-difference gradient checks, run-it-several-ways checks."""

import contextlib
import functools
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest


def assert_raises_wrong_shape(call, name, expected, actual):
    """`call()` raises `check_shape`'s error: "`name` must have shape expected, got shape actual"."""
    with pytest.raises(ValueError) as info:
        call()
    message = str(info.value)
    assert f"`{name}` must have shape {expected}, got shape {actual}" in message, message


def numerical_grad(f, x, *, step=1e-6):
    """Central differences of a scalar function `f` at float64 `x` (any shape)."""
    x = np.asarray(x, np.float64)
    grad = np.zeros_like(x)
    for index in np.ndindex(x.shape):
        e = np.zeros_like(x)
        e[index] = step
        grad[index] = (float(f(x + e)) - float(f(x - e))) / (2 * step)
    return grad


def assert_grad_matches_fd(f, x, *, step=1e-6, rtol=1e-5, atol=1e-7):
    """Autodiff gradient of scalar `f` at float64 `x` agrees with central differences."""
    x = jnp.asarray(x, jnp.float64)
    auto = np.asarray(jax.grad(f)(x))
    assert np.all(np.isfinite(auto)), "autodiff gradient is not finite"
    numeric = numerical_grad(f, x, step=step)
    np.testing.assert_allclose(auto, numeric, rtol=rtol, atol=atol)


def assert_grads_match_fd(f, *args, grad=None, directions=None, step=1e-6, rtol=1e-5, atol=1e-7):
    """Autodiff gradients of scalar `f(*args)` w.r.t. every argument agree with central differences.

    `grad`, if given, is `jax.grad(f, argnums=(0, …, n−1))`, already built
    (and jitted) so that tests sharing it compile it once; `f` itself should
    be jitted too, as the differences call it twice per input element. With
    `directions=k`, an argument of more than k elements (a texture) is checked
    along k random directions d instead, ⟨∇f, d⟩ against the difference
    quotient along d: a wrong entry shows up all the same, at 2k evaluations.
    """
    args = [jnp.asarray(a, jnp.float64) for a in args]
    grad = jax.grad(f, argnums=tuple(range(len(args)))) if grad is None else grad
    rng = np.random.default_rng(0)
    for i, auto in enumerate(grad(*args)):
        auto = np.asarray(auto)
        assert np.all(np.isfinite(auto)), f"autodiff gradient w.r.t. argument {i} is not finite"

        def f_i(x):
            return f(*args[:i], x, *args[i + 1 :])

        if directions is None or auto.size <= directions:
            numeric = numerical_grad(f_i, args[i], step=step)
            np.testing.assert_allclose(auto, numeric, rtol=rtol, atol=atol, err_msg=f"w.r.t. argument {i}")
            continue
        for _ in range(directions):
            d = rng.normal(size=auto.shape)
            numeric = numerical_grad(lambda t: f_i(np.asarray(args[i]) + t[0] * d), np.zeros(1), step=step)[0]
            message = f"w.r.t. argument {i}, along a direction"
            np.testing.assert_allclose(np.sum(auto * d), numeric, rtol=rtol, atol=atol, err_msg=message)


def assert_eager_matches_jit(f, *args, rtol=1e-6, atol=1e-6):
    """`f(*args)` gives the same result eagerly (op by op) and under `jax.jit`.

    An `f` that is already jitted (a module-level `jax.jit(...)` shared by
    several tests, or a `functools.partial` of one) is used as is for the
    jitted run, so it compiles once; under `jax.disable_jit()` it still runs
    op by op.
    """
    with jax.disable_jit():
        eager = f(*args)
    inner = f.func if isinstance(f, functools.partial) else f
    jitted = (f if hasattr(inner, "lower") else jax.jit(f))(*args)
    jax.tree_util.tree_map(lambda a, b: np.testing.assert_allclose(a, b, rtol=rtol, atol=atol), eager, jitted)


def assert_vmap_matches_loop(f, *batched_args, rtol=1e-6, atol=1e-6):
    """`jax.vmap(f)` over a leading batch axis equals stacking `f` of each element."""
    batched = jax.vmap(f)(*batched_args)
    n = jax.tree_util.tree_leaves(batched_args)[0].shape[0]
    looped = [f(*(jax.tree_util.tree_map(lambda a: a[i], batched_args))) for i in range(n)]
    looped = jax.tree_util.tree_map(lambda *xs: np.stack(xs), *looped)
    jax.tree_util.tree_map(
        lambda a, b: np.testing.assert_allclose(a, b, rtol=rtol, atol=atol), batched, looped
    )


def assert_dtype(x, dtype):
    """Every leaf of `x` has exactly `dtype` (float32 in stays float32 under x64)."""
    for leaf in jax.tree_util.tree_leaves(x):
        assert leaf.dtype == dtype, f"expected {dtype}, got {leaf.dtype}"


# --- An independent numpy sampler, the oracle for `remap`/`sample`/warps -------
#
# Written from the definitions, not from jaxtex's code: the wrap modes are
# numpy.pad's own extensions of the texel grid, and the taps are the textbook
# formulas (the Catmull-Rom spline in its Hermite form, not Keys' kernel).

NUMPY_PAD_MODE = {"clamp": "edge", "repeat": "wrap", "mirror": "symmetric", "border": "constant"}


def catmull_rom_weights(t):
    """Weights of the taps at floor(x) + (−1, 0, 1, 2) for t = x − floor(x) (Keys a = −½)."""
    t = np.asarray(t, np.float64)[..., None]
    return np.concatenate(
        [
            (-(t**3) + 2 * t**2 - t) / 2,
            (3 * t**3 - 5 * t**2 + 2) / 2,
            (-3 * t**3 + 4 * t**2 + t) / 2,
            (t**3 - t**2) / 2,
        ],
        axis=-1,
    )


def reference_taps(x, filter):
    """(indices, weights), each `x.shape + (taps,)`, of one coordinate in pixels."""
    x = np.asarray(x, np.float64)
    if filter == "nearest":  # round half up: floor(x + ½)
        return np.floor(x + 0.5)[..., None], np.ones(x.shape + (1,))
    i = np.floor(x)
    t = x - i
    if filter == "bilinear":
        return i[..., None] + np.array([0.0, 1.0]), np.stack([1 - t, t], axis=-1)
    if filter == "bicubic":
        return i[..., None] + np.array([-1.0, 0.0, 1.0, 2.0]), catmull_rom_weights(t)
    raise ValueError(filter)


def reference_remap(image, xy, filter, wrap, border=0.0):
    """numpy `remap`: pad the texel grid as `wrap` extends it, then sum taps × weights.

    For finite coordinates within about twice the image size of it (the pad
    is three image sizes wide); returns float64 `xy.shape[:-1] + (C,)`.
    """
    image = np.asarray(image, np.float64)
    xy = np.asarray(xy, np.float64)
    h, w, c = image.shape
    pad = 3 * max(h, w)
    if wrap == "border":
        padded = np.empty((h + 2 * pad, w + 2 * pad, c))
        padded[...] = np.broadcast_to(np.asarray(border, np.float64), (c,))
        padded[pad : pad + h, pad : pad + w] = image
    else:
        padded = np.pad(image, ((pad, pad), (pad, pad), (0, 0)), mode=NUMPY_PAD_MODE[wrap])
    ix, wx = reference_taps(xy[..., 0], filter)
    iy, wy = reference_taps(xy[..., 1], filter)
    rows = iy.astype(np.int64)[..., :, None] + pad
    cols = ix.astype(np.int64)[..., None, :] + pad
    assert (
        rows.min() >= 0 and cols.min() >= 0 and rows.max() < padded.shape[0] and cols.max() < padded.shape[1]
    )
    texels = padded[rows, cols]  # (..., taps_y, taps_x, C)
    return np.einsum("...j,...k,...jkc->...c", wy, wx, texels)


def reference_coverage(xy, shape, filter):
    """numpy coverage: the part of the filter's weight on texels inside a `(height, width)` image."""
    xy = np.asarray(xy, np.float64)
    h, w = shape
    ix, wx = reference_taps(xy[..., 0], filter)
    iy, wy = reference_taps(xy[..., 1], filter)
    cx = np.sum(np.where((ix >= 0) & (ix < w), wx, 0), axis=-1)
    cy = np.sum(np.where((iy >= 0) & (iy < h), wy, 0), axis=-1)
    return np.clip(cx * cy, 0, 1)


def frame(a, b, c):
    """A rotation matrix, R_z(a) R_y(b) R_x(c): a `world_from_local` frame for surfaces under test."""
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return (
        np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
        @ np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
        @ np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    )


@contextlib.contextmanager
def count_compiles():
    """Count the XLA programs compiled inside the block, through `jax.monitoring` (a public API).

    Yields a list that holds one entry per backend compilation once the
    block ends; make the inputs before entering it, since creating an array
    eagerly compiles a program of its own.
    """
    compiled = []

    def listen(event, duration, **kwargs):
        if event == "/jax/core/compile/backend_compile_duration":
            compiled.append(duration)

    jax.monitoring.register_event_duration_secs_listener(listen)
    try:
        yield compiled
    finally:
        jax.monitoring.unregister_event_duration_listener(listen)



def host_callbacks(fn, *args) -> set[str]:
    """The host callbacks (`eqx.error_if`, `jax.debug.print`, ...) in the program of `jax.jit(fn)(*args)`.

    Read from the lowered StableHLO (lowered, not compiled: no XLA compile),
    which holds every loop body, where a jaxpr keeps optimistix's loops
    opaque. A program holding one is never written to JAX's persistent
    compilation cache.
    """
    return set(re.findall(r"\w*callback\w*", jax.jit(fn).lower(*args).as_text()))
