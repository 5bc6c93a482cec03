"""The outcome of a fit, `jaxtex.FitResult`, and the one-line summary a fit prints.

`FitResult` is an enumeration in the manner of `equinox.Enumeration` (an
integer array leaf, so it passes through `jit` and `vmap`, compared with
`==`), owned by jaxtex: its items print their names (`FitResult.successful`)
and carry messages written for fits. The names are optimistix's where the
meaning is the same, so `optx.RESULTS.x` migrates to `jaxtex.FitResult.x`.

**Migration.** For one release `fit.result == optx.RESULTS.x` still works
(compared by name) and warns (`DeprecationWarning`); optimistix items
without a fit counterpart compare unequal. The reversed order,
`optx.RESULTS.x == fit.result`, raises optimistix's `ValueError`.
"""

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, Bool, Int

# name → message, in code order. The names are optimistix's where the meaning is.
MESSAGES = {
    "successful": "the fit converged to a well-determined value.",
    "nonlinear_max_steps_reached": "the solver reached `max_steps` before converging; "
    "increase `max_steps` or start nearer (`init`).",
    "singular": "the data do not determine the fit: too few points with nonzero weight, or degenerate "
    "ones (collinear, repeated); for `align_images`, textureless images or too little overlap.",
    "nonfinite_input": "the input holds NaN or inf.",
    "nonfinite": "the fit diverged to a non-finite value.",
    "failed": "the solver failed.",
    "invalid_weights": "some `weights` are negative; weights must be non-negative (0 drops a point).",
    "invalid_init": "the start `init` is invalid: its radius must be positive.",
}
NAMES = tuple(MESSAGES)

# optimistix's result → ours; every other optimistix result is `failed`.
_FROM_OPTIMISTIX = {
    "successful": "successful",
    "nonlinear_max_steps_reached": "nonlinear_max_steps_reached",
    "max_steps_reached": "nonlinear_max_steps_reached",
    "singular": "singular",
    "nonfinite_input": "nonfinite_input",
    "nonfinite": "nonfinite",
}

# Shown when printing a batch, before eliding.
_SHOWN = 8


class FitResult(eqx.Module):
    """How a fit ended: `jaxtex.FitResult.successful`, `.nonlinear_max_steps_reached`, `.singular`,
    `.nonfinite_input`, `.nonfinite`, `.failed`, `.invalid_weights` or `.invalid_init` (the messages:
    `FitResult.MESSAGES`).

    `invalid_weights` (a negative weight) and `invalid_init` (a surface fit's
    start with radius ≤ 0) are the caller's mistakes, reported as a status
    rather than raised, so that a fit's program holds no host callback (see
    `report` in `jaxtex/_least_squares.py`); `throw=True` raises them.

    Compare with `==` (an array of booleans, also under `jit` and `vmap`):
    `fit.result == jaxtex.FitResult.successful`. `name` and `message` give
    the text of a concrete result (an array of them for a batch). It is an
    array leaf of the fit, `code` (an index into `FitResult.MESSAGES`).

    The names are optimistix's, so code comparing with `optx.RESULTS.x`
    migrates to `jaxtex.FitResult.x`. For one release `fit.result ==
    optx.RESULTS.x` still works (by name) with a `DeprecationWarning`; the
    reversed order `optx.RESULTS.x == fit.result` raises optimistix's error.
    """

    code: Int[Array | np.ndarray, "*batch"]

    def _other_code(self, other):
        if isinstance(other, FitResult):
            return other.code
        if isinstance(other, optx.RESULTS):
            warnings.warn(
                "comparing a fit's `result` with `optx.RESULTS` is deprecated and will be removed in the "
                "next release; use `jaxtex.FitResult`.",
                DeprecationWarning,
                stacklevel=3,
            )
            for theirs, name in _FROM_OPTIMISTIX.items():
                if theirs == name and bool(other == getattr(optx.RESULTS, theirs)):
                    return NAMES.index(name)
            return -1  # an optimistix result no fit returns
        raise TypeError(f"a `FitResult` compares with a `FitResult`, got {type(other).__name__}.")

    def __eq__(self, other) -> Bool[Array, "*batch"]:
        code = self._other_code(other)
        with jax.ensure_compile_time_eval():
            return jnp.asarray(self.code == code)

    def __ne__(self, other) -> Bool[Array, "*batch"]:
        code = self._other_code(other)
        with jax.ensure_compile_time_eval():
            return jnp.asarray(self.code != code)

    __hash__ = None

    @classmethod
    def where(cls, pred, a: "FitResult", b: "FitResult") -> "FitResult":
        """`a` where `pred`, else `b` (as `jnp.where`)."""
        return FitResult(jnp.where(pred, a.code, b.code))

    @classmethod
    def from_optimistix(cls, result: optx.RESULTS) -> "FitResult":
        """The fit's counterpart of an optimistix result; `failed` for those without one."""
        ours = cls.failed
        for theirs, name in _FROM_OPTIMISTIX.items():
            ours = cls.where(result == getattr(optx.RESULTS, theirs), getattr(cls, name), ours)
        return ours

    def is_concrete(self) -> bool:
        """Whether the code is a value (not a tracer), so that it can be printed."""
        return not isinstance(self.code, jax.core.Tracer)

    @property
    def name(self):
        """The item's name (`"successful"`, ...), an array of them for a batch, `"traced"` under a trace."""
        return _lookup(self.code, NAMES)

    @property
    def message(self):
        """The item's message, as `name`."""
        return _lookup(self.code, tuple(MESSAGES.values()))

    def __repr__(self):
        if not self.is_concrete():
            return f"FitResult(traced, shape={tuple(self.code.shape)})"
        if np.ndim(self.code) == 0:
            return f"FitResult.{self.name}"
        names = np.ravel(self.name).tolist()
        shown = ", ".join(names[:_SHOWN]) + (", ..." if len(names) > _SHOWN else "")
        return f"FitResult([{shown}], shape={tuple(np.shape(self.code))})"


def _lookup(code, texts):
    if isinstance(code, jax.core.Tracer):
        return "traced"
    code = np.asarray(code)
    if code.ndim == 0:
        return texts[int(code)]
    return np.vectorize(lambda c: texts[c], otypes=[object])(code)


for _code, _name in enumerate(NAMES):
    setattr(FitResult, _name, FitResult(np.int32(_code)))
FitResult.MESSAGES = MESSAGES


# ------------------------------------------------------------- printing fits


def _concrete(*arrays) -> bool:
    return not any(isinstance(a, jax.core.Tracer) for a in arrays)


def summary(
    kind: str, result: FitResult, num_steps, unit: str, rms, inliers=None, inlier_rms=None, *, what=""
) -> str:
    """`Kind(successful, 12 steps, rms 0.41 px, 14/20 inliers (rms 0.38 px))`; shapes for a batch or a trace.

    `num_steps` may have a per-level axis (`align_images`): summed. `unit`:
    the errors' unit (`"px"`, or `""`); `what`: a first item (`"Cylinder"`).
    """
    kind = f"{kind}({what}, " if what else f"{kind}("
    unit = f" {unit}" if unit else ""
    arrays = [result.code, num_steps, rms] + ([] if inliers is None else [inliers, inlier_rms])
    if not _concrete(*arrays) or np.ndim(result.code) > 0:
        if not _concrete(*arrays):
            return f"{kind}traced, result shape {tuple(jnp.shape(result.code))})"
        names, counts = np.unique(np.ravel(result.name).astype(str), return_counts=True)
        tally = ", ".join(f"{c} {n}" for n, c in zip(names, counts))
        return f"{kind}batch of shape {tuple(np.shape(result.code))}: {tally})"
    steps = int(np.sum(num_steps))
    levels = f" over {np.size(num_steps)} levels" if np.ndim(num_steps) > 0 else ""
    text = f"{kind}{result.name}, {steps} step{'s' if steps != 1 else ''}{levels}, rms {float(rms):.3g}{unit}"
    if inliers is not None:
        count, total = int(np.sum(inliers)), int(np.size(inliers))
        text += f", {count}/{total} inliers (rms {float(inlier_rms):.3g}{unit})"
    return text + ")"
