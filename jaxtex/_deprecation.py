"""Deprecated aliases of renamed public names: each warns once per use and forwards to the new name.

An alias lives for one release after the rename, then goes (the release
notes list them). An internal module: plain names, not re-exported by `jaxtex`.
"""

import functools
import warnings


def warn_renamed(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Emit the `DeprecationWarning` of a renamed public name (`stacklevel` points at the caller's line)."""
    warnings.warn(
        f"`{old}` is deprecated and will be removed in the next release; use `{new}`.",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


def renamed_arguments(**new_from_old: str):
    """A decorator accepting each old keyword `old=new` as a deprecated alias of the argument `new`.

    The signature (and `inspect.signature`) shows only the new names; a call
    with the old keyword warns and is forwarded, one with both is a
    `TypeError`, as Python's own duplicate arguments are.
    """

    def decorate(fn):
        qualified = fn.__name__

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            for old, new in new_from_old.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{qualified}() got both `{new}` and its deprecated alias `{old}`.")
                    warn_renamed(f"{qualified}({old}=...)", f"{qualified}({new}=...)")
                    kwargs[new] = kwargs.pop(old)
            return fn(*args, **kwargs)

        return wrapper

    return decorate
