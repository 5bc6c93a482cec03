"""Trace-time checks of structure: shapes, dtypes and option names.

These run in Python while JAX traces, so they cost nothing in the compiled
program, and their messages quote what was expected next to what came.
"""

import operator
from collections.abc import Collection, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from ._hints import hint


def check_shape(name: str, x, expected: Sequence[int | None], *, leading: bool = False) -> None:
    """Raise `ValueError` unless `x.shape` matches `expected` (`None` = any size).

    With `leading=True`, any number of leading axes may come before `expected`.
    """
    shape = tuple(np.shape(x))
    expected = tuple(expected)
    tail = shape[len(shape) - len(expected) :] if leading else shape
    ok = (len(shape) >= len(expected) if leading else len(shape) == len(expected)) and all(
        e is None or e == s for e, s in zip(expected, tail)
    )
    if not ok:
        pretty = ", ".join("n" if e is None else str(e) for e in expected)
        if len(expected) == 1 and not leading:
            pretty += ","  # a 1-tuple reads (6,), as Python prints shapes
        want = f"(..., {pretty})" if leading else f"({pretty})"
        message = f"`{name}` must have shape {want}, got shape {shape}."
        if expected == (3, 3) and shape[-2:] == (2, 3):
            # An affine matrix (OpenCV's warpAffine, scikit-image's AffineTransform rows).
            message += " For a 2×3 affine matrix A, pass `jnp.vstack([A, jnp.array([0., 0., 1.])])`."
        raise ValueError(message)


def as_shaped(name: str, x, expected: Sequence[int | None], *, leading: bool = False) -> jax.Array:
    """`x` as a JAX array of shape `expected` (`None` for any size; see `check_shape`), or an error."""
    x = jnp.asarray(x)
    check_shape(name, x, expected, leading=leading)
    return x


def check_option(name: str, value, supported: Collection) -> None:
    """Raise `ValueError` naming the supported values when `value` is not one.

    Where `value` is another library's word for the option (`wrap="constant"`,
    `filter="linear"`, an OpenCV constant), the message says what it is in
    jaxtex (`jaxtex._hints`).
    """
    if value not in supported:
        choices = ", ".join(repr(s) for s in supported)
        message = f"Unknown {name}={value!r}; supported: {choices}."
        if isinstance(value, str) and value.lower() in supported:
            message += f" (Names are lower case: {value.lower()!r}.)"
        elif (foreign := hint(name, value)) is not None:
            message += f" {foreign}."
        raise ValueError(message)


# Arguments that are images: an integer one is most likely 8-bit, so its
# message suggests the scale as well as the cast.
IMAGE_ARGUMENTS = frozenset({"image", "template", "texture", "env", "faces", "environment", "mipmap"})


def _cast_hint(name: str) -> str:
    if name in IMAGE_ARGUMENTS or name.startswith("levels[") or name.startswith("Material."):
        return f"`jaxtex.image_to_float({name})` for 8- or 16-bit images (k ↦ k / 255, k / 65535)"
    return f"`jnp.asarray({name}, jnp.float32)`"


def float_dtype(**named) -> jnp.dtype:
    """The floating dtype the inputs promote to; refuse integer, bool and half precision.

    The inputs go by argument name (`float_dtype(src=src, dst=dst)`), so that
    a refusal names the argument next to the dtype it got. Integer images are
    refused rather than silently promoted: their scale (0..255 or 0..65535) is
    a convention only the caller knows, so the message of an image argument
    (`IMAGE_ARGUMENTS`) suggests the scale, that of points or matrices the
    plain cast.
    """
    dtypes = []
    for name, a in named.items():
        d = jnp.result_type(a)
        prefix = f"`{name}`: "
        if not jnp.issubdtype(d, jnp.floating):
            raise TypeError(
                f"{prefix}expected floating-point arrays, got dtype {d}; convert first, e.g. "
                f"{_cast_hint(name)}."
            )
        if jnp.finfo(d).bits < 32:
            raise TypeError(
                f"{prefix}half precision ({d}) is not supported: coordinates of images wider "
                f"than 2048 px are not representable; convert with `{name}.astype(jnp.float32)`."
            )
        dtypes.append(d)
    return jnp.result_type(*dtypes)


def over_points(fn, points, *, point_ndim: int = 1):
    """Apply `fn`, written for one point, over any leading axes of `points` by `jax.vmap`."""
    batch = points.shape[: points.ndim - point_ndim]
    flat = points.reshape((-1,) + points.shape[points.ndim - point_ndim :])
    out = jax.vmap(fn)(flat)
    return jax.tree_util.tree_map(lambda o: o.reshape(batch + o.shape[1:]), out)


def as_float_array(x) -> jax.Array:
    """`x` as a JAX array, keeping a floating dtype and giving others the default float dtype."""
    x = jnp.asarray(x)
    return x if jnp.issubdtype(x.dtype, jnp.floating) else x.astype(jnp.result_type(float))


def check_positive_int(name: str, value) -> int:
    """`value` as a Python int if it is a positive integer (numpy's too, not bool), else `ValueError`.

    For the static counts of the API (`supersample`, `max_anisotropy`,
    `max_steps`, …): each fixes a shape or a loop, so it must be known at
    trace time, and a float or a traced value is a mistake worth naming.
    """
    try:
        number = operator.index(value)
    except TypeError:
        number = None
    if number is None or isinstance(value, bool) or number < 1:
        raise ValueError(f"`{name}` must be a positive int, got {value!r}.")
    return number
