"""A griffe extension: docstrings completed at import time are read from the imported function.

The API reference reads the sources (static analysis: the signatures as
written, `Float[ArrayLike, "H W C"]`). The fits' docstrings hold placeholders
(`{options}`, `{outcomes}`) that `fill_docstring` completes when jaxtex is
imported; for those functions alone, the docstring is taken from the
imported object.
"""

from __future__ import annotations

import inspect
import re

import griffe

_PLACEHOLDER = re.compile(r"\{[a-z_]+\}")


class RuntimeDocstrings(griffe.Extension):
    def on_function_instance(self, *, func: griffe.Function, **kwargs) -> None:
        if func.docstring is None or not _PLACEHOLDER.search(func.docstring.value):
            return
        runtime = inspect.getdoc(griffe.dynamic_import(func.path))
        # Braces that stay at import are the text itself (a docstring about a template).
        if runtime is not None and runtime != func.docstring.value:
            func.docstring = griffe.Docstring(runtime, lineno=func.docstring.lineno, parent=func)
