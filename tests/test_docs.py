"""The documentation runs, and its API reference names every public name.

- Every ```python block of every page under docs/ runs: each page's blocks in
  order, as one program in one namespace (the conventions page, the first
  and largest, has a test of its own). A block that reads `sys.argv` (a
  script measured in a process of its own, docs/scaling.md) runs with the
  arguments its page says turn the measured option off.
- Every `>>>` example in jaxtex's docstrings runs (doctest).
- The API pages (docs/api/*.md, `::: jaxtex.NAME`) hold every public name and
  nothing else, and the reference's index lists each; so a new public name
  without a page fails here, and `mkdocs build --strict` (.ci/run) fails on a
  name that no longer exists.
- The README's two commands appear verbatim on the getting-started page, and
  the site's benchmark tables resolve against today's benchmark files.
"""

import contextlib
import doctest
import importlib
import importlib.util
import inspect
import pathlib
import pkgutil
import re
import sys

import jax
import pytest

import jaxtex

ROOT = pathlib.Path(__file__).parent.parent
DOCS = ROOT / "docs"
DOC = DOCS / "conventions.md"
API = DOCS / "api"
BLOCK = re.compile(r"```python\n(.*?)```", flags=re.S)
# What a page's script reads from sys.argv, per page: docs/scaling.md's first_call.py takes the cache
# folder, "off" for none.
ARGV = {"scaling.md": ["first_call.py", "off"]}
# Settings a block may change for its reader's program, restored after it so the test process is unchanged.
SETTINGS = (
    "jax_compilation_cache_dir",
    "jax_persistent_cache_min_compile_time_secs",
    "jax_persistent_cache_min_entry_size_bytes",
)


def public_names() -> list[str]:
    names = getattr(jaxtex, "__all__", None) or [n for n in dir(jaxtex) if not n.startswith("_")]
    # A subpackage imported elsewhere (`jaxtex.cli`, the command line) is an attribute, not an API name.
    return sorted(n for n in set(names) - {"__version__"} if not inspect.ismodule(getattr(jaxtex, n)))


def pages_with_code() -> list[str]:
    pages = sorted(p for p in DOCS.rglob("*.md") if p != DOC and BLOCK.search(p.read_text()))
    return [str(p.relative_to(DOCS)) for p in pages]


@contextlib.contextmanager
def restored_settings(argv):
    saved = {name: getattr(jax.config, name) for name in SETTINGS}
    saved_argv = sys.argv
    sys.argv = argv
    try:
        yield
    finally:
        sys.argv = saved_argv
        for name, value in saved.items():
            jax.config.update(name, value)


def run_page(path: pathlib.Path, argv=("page",)) -> int:
    blocks = BLOCK.findall(path.read_text())
    namespace: dict = {"__name__": "__docs__"}
    for block in blocks:
        # Restored after each block: a block that turns the compilation cache on for its reader
        # (docs/scaling.md) must not send the next block's compiles to its example folder.
        with restored_settings(list(argv)):
            exec(compile(block, str(path), "exec"), namespace)
    return len(blocks)


def test_conventions_page_runs():
    assert run_page(DOC) >= 5, "the conventions page lost its runnable checks"


@pytest.mark.parametrize("page", pages_with_code())
def test_page_runs(page):
    run_page(DOCS / page, ARGV.get(page, ["page"]))


def test_docstring_examples_run():
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    finder = doctest.DocTestFinder()
    for info in pkgutil.walk_packages(jaxtex.__path__, "jaxtex."):
        if info.name.endswith("__main__"):  # importing it runs the command line
            continue
        module = importlib.import_module(info.name)
        for test in finder.find(module, globs={"jax": jax, "jaxtex": jaxtex, **vars(module)}):
            runner.run(test)
    assert runner.summarize(verbose=False).failed == 0


def api_entries() -> dict[str, str]:
    """Each `::: jaxtex.NAME` of the API pages → the page it is on."""
    entries: dict[str, str] = {}
    for page in sorted(API.glob("*.md")):
        for name in re.findall(r"^::: jaxtex\.(\w+)\s*$", page.read_text(), flags=re.M):
            assert name not in entries, f"jaxtex.{name} is on both {entries[name]} and {page.name}"
            entries[name] = page.name
    return entries


def test_every_public_name_has_an_api_entry():
    entries = api_entries()
    missing = [name for name in public_names() if name not in entries]
    assert not missing, f"public names without an entry (`::: jaxtex.NAME`) in docs/api/*.md: {missing}"
    stale = sorted(set(entries) - set(public_names()))
    assert not stale, f"docs/api/*.md documents names jaxtex does not export: {stale}"


def test_the_api_index_lists_every_entry():
    index = (API / "index.md").read_text()
    for name, page in api_entries().items():
        row = next((line for line in index.splitlines() if f"]({page})" in line), "")
        assert f"`{name}`" in row, f"docs/api/index.md: the row of {page} does not list `{name}`"


def test_every_public_name_has_its_own_docstring():
    for name in public_names():
        obj = getattr(jaxtex, name)
        # A class's own docstring, not one inherited from its base.
        doc = vars(obj).get("__doc__") if inspect.isclass(obj) else inspect.getdoc(obj)
        assert doc and len(doc.strip().splitlines()[0]) > 10, f"jaxtex.{name} needs a docstring"


def test_getting_started_has_the_readme_commands():
    readme = (ROOT / "README.md").read_text()
    page = (DOCS / "getting-started.md").read_text()
    commands = [line for line in readme.splitlines() if line.startswith("python3 -m venv .venv && ")]
    assert len(commands) == 2, commands
    for command in commands:
        assert command in page, f"docs/getting-started.md lacks the README's command: {command}"


def test_the_benchmark_tables_of_the_site_resolve():
    spec = importlib.util.spec_from_file_location("jaxtex_docs", DOCS / "_hooks" / "jaxtex_docs.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    markers = 0
    for page in sorted(DOCS.rglob("*.md")):
        for marker in hooks.MARKER.finditer(page.read_text()):
            assert hooks.expand(marker).strip(), f"{page.name}: {marker[0]} is empty"
            markers += 1
    assert markers >= 2, "docs/filters.md lost its benchmark tables"
