"""`compile_once`: a public function compiles once per shape and static options, whoever calls it.

The rule, for every function that opts in:

- static (a new value compiles a new program): strings, bools, `None`, other
  non-array objects (a solver, a Python function), the static fields of a
  pytree argument (a filter's `max_anisotropy`, a material's `wrap`), and
  the arguments named in `static=` — the ints that fix a shape or a loop
  count (`max_steps`, `levels`, an output `shape`);
- traced (a new value reuses the program): arrays, and every Python float,
  at the top level or as a pytree leaf (`scale=2.0`, `Trilinear(lod_bias=0.5)`),
  converted to a weakly typed array before the jit boundary, as is a Python
  int that is not named static.

`equinox.filter_jit` alone would make a Python float static (one program
per value); converting the numbers first leaves it only strings and
configuration to hash. Under the caller's own `jax.jit`, `vmap` or `grad`
the arguments are tracers already: the inner jit is traced inline into the
caller's program.
"""

import functools
import inspect
from collections.abc import Callable, Collection
from typing import TypeVar

import equinox as eqx
import jax
import jax.numpy as jnp

F = TypeVar("F", bound=Callable)


def _traced_number(leaf):
    """A Python float (or non-bool int) as a weakly typed array; anything else unchanged."""
    if isinstance(leaf, (float, int)) and not isinstance(leaf, bool):
        return jnp.asarray(leaf)
    return leaf


def traced_numbers(tree):
    """`tree` with each Python number leaf made an array (static pytree fields are not leaves)."""
    return jax.tree_util.tree_map(_traced_number, tree)


def compile_once(*, static: Collection[str] = ()) -> Callable[[F], F]:
    """Decorate a public function so that it runs as one jitted program (see the module docstring).

    `static` names the arguments kept as Python values although they may be
    ints (shapes, counts); they must be hashable. The decorated function keeps
    the signature and docstring (`functools.wraps`).
    """
    static = frozenset(static)

    def decorate(fn: F) -> F:
        signature = inspect.signature(fn)
        unknown = static - set(signature.parameters)
        if unknown:
            names = sorted(unknown)
            raise TypeError(f"`compile_once(static=...)` names {names}, not arguments of `{fn.__name__}`")
        compiled = eqx.filter_jit(fn)

        @functools.wraps(fn)
        def call(*args, **kwargs):
            bound = signature.bind(*args, **kwargs)
            # Defaults passed too: `f(x)` and `f(x, scale=2.0)` are then one program.
            bound.apply_defaults()
            for name, value in bound.arguments.items():
                if name not in static:
                    bound.arguments[name] = traced_numbers(value)
            return compiled(*bound.args, **bound.kwargs)

        return call  # type: ignore[return-value]

    return decorate
