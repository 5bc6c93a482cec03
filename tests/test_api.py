"""Rules for the public API, enforced by walking `jaxtex`'s exports (dm-pix style).

Every public function: a docstring; jaxtyping-annotated array arguments;
options (arguments with defaults) keyword-only, except the few positional
shape arguments listed below.
"""

import inspect

import jaxtex

# Arguments with defaults that are positional by design (none so far).
POSITIONAL_DEFAULTS: set[tuple[str, str]] = set()


def public_functions():
    names = [n for n in dir(jaxtex) if not n.startswith("_")]
    return {n: getattr(jaxtex, n) for n in names if inspect.isfunction(getattr(jaxtex, n))}


def test_there_is_a_public_api():
    assert {"square_to_quad", "warp_backward", "sample", "homography_from_points"} <= set(public_functions())


def test_every_public_function_is_documented():
    for name, fn in public_functions().items():
        doc = inspect.getdoc(fn)
        assert doc and len(doc.splitlines()[0]) > 10, f"jaxtex.{name} needs a docstring"


def test_options_are_keyword_only():
    for name, fn in public_functions().items():
        for p in inspect.signature(fn).parameters.values():
            if p.default is not inspect.Parameter.empty and (name, p.name) not in POSITIONAL_DEFAULTS:
                assert p.kind is inspect.Parameter.KEYWORD_ONLY, (
                    f"jaxtex.{name}: option `{p.name}` must be keyword-only"
                )


def test_arguments_are_annotated():
    for name, fn in public_functions().items():
        for p in inspect.signature(fn).parameters.values():
            assert p.annotation is not inspect.Parameter.empty, f"jaxtex.{name}: `{p.name}` is not annotated"


def test_exports_are_reexported_explicitly():
    # `from ._x import f as f` makes `f` public for type checkers; every public
    # function must come from a private module.
    for name, fn in public_functions().items():
        assert fn.__module__.startswith("jaxtex._"), f"jaxtex.{name} is defined in {fn.__module__}"
