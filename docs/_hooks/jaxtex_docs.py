"""mkdocs hooks of jaxtex's documentation site (`hooks:` in mkdocs.yml).

Three jobs, each small:

- The benchmark pages (`benchmarks/RESULTS.md`, `accuracy.md`, their README and
  the accuracy plot) are put into the site from where `benchmarks/run.py`
  writes them, never copied into docs/, so the site shows today's files.
- `<!-- table: FILE, HEADING -->` in a page is replaced by the first Markdown
  table under the heading of FILE that starts with HEADING, and
  `<!-- line: FILE, HEADING, START -->` by the first line there that starts
  with START. A missing file, heading, table or line stops the build: a
  renamed benchmark section fails loudly instead of leaving a stale copy.
- The docstrings write `**Arguments:**` with its list on the next line, as
  GitHub and `help()` read well; Python-Markdown wants a blank line before a
  list, so one is inserted (outside code fences) where a list item follows a
  paragraph line directly.

Also: while `docs/errors.md` (written with the bad-input checks) is absent, a
placeholder page stands in for it, so the navigation is the same either way.
"""

from __future__ import annotations

import itertools
import logging
import pathlib
import re

import markdown
from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files

log = logging.getLogger("mkdocs.hooks.jaxtex")

ROOT = pathlib.Path(__file__).resolve().parents[2]
# Files of the repository shown in the site under the same path.
BENCHMARK_FILES = ("benchmarks/RESULTS.md", "benchmarks/accuracy.md", "benchmarks/README.md",
                   "benchmarks/accuracy.png")  # fmt: skip
ERRORS_PLACEHOLDER = """# Errors

This page lists each error jaxtex raises, what it means and how to fix it. It is written together with
the bad-input checks and is not in this build yet.
"""

MARKER = re.compile(
    r"<!--\s*(?P<kind>table|line):\s*(?P<file>[^,]+?)\s*,\s*(?P<heading>[^,]+?)\s*(?:,\s*(?P<start>.+?)\s*)?-->"
)
_LIST_ITEM = re.compile(r"^\s*(?:[-*+]|\d+[.)])\s+\S")
_FENCE = re.compile(r"^\s*(```|~~~)")


def on_files(files: Files, config) -> Files:
    for path in BENCHMARK_FILES:
        source = ROOT / path
        if not source.exists():
            raise PluginError(f"{path} is missing: the site shows it (rerun benchmarks/run.py --accuracy)")
        files.append(File.generated(config, path, abs_src_path=str(source)))
    if files.get_file_from_path("errors.md") is None:
        log.info("docs/errors.md is absent: a placeholder page stands in for it")
        files.append(File.generated(config, "errors.md", content=ERRORS_PLACEHOLDER))
    return files


def on_page_markdown(text: str, page, config, files) -> str:
    return MARKER.sub(expand, text)


def expand(marker: re.Match) -> str:
    kind, path, heading, start = marker["kind"], marker["file"], marker["heading"], marker["start"]
    if (kind == "line") != (start is not None):
        raise PluginError(f"{marker[0]}: a `line:` marker names a START, a `table:` marker none")
    section = section_under(path, heading, marker[0])
    if kind == "line":
        found = [line for line in section if line.startswith(start)][:1]
    else:  # the first run of consecutive table rows
        first = next((i for i, line in enumerate(section) if line.startswith("|")), len(section))
        found = list(itertools.takewhile(lambda line: line.startswith("|"), section[first:]))
    if not found:
        raise PluginError(f"{marker[0]}: nothing of that kind under that heading of {path}")
    return "\n".join(found)


def section_under(path: str, heading: str, marker: str) -> list[str]:
    """The lines of `path` (from the repository root) under its first heading that starts `heading`."""
    source = ROOT / path
    if not source.exists():
        raise PluginError(f"{marker}: no file {path}")
    lines = source.read_text().splitlines()
    titles = [(i, len(x) - len(x.lstrip("#"))) for i, x in enumerate(lines) if re.match(r"#+\s", x)]
    for n, (i, level) in enumerate(titles):
        if lines[i].lstrip("#").strip().startswith(heading):
            end = next((j for j, deeper in titles[n + 1 :] if deeper <= level), len(lines))
            return lines[i + 1 : end]
    raise PluginError(f"{marker}: {path} has no heading starting {heading!r}")


def separate_lists(lines: list[str]) -> list[str]:
    """`lines` with a blank line before each list item that directly follows a paragraph line."""
    out: list[str] = []
    fenced = False
    for line in lines:
        if _FENCE.match(line):
            fenced = not fenced
        elif not fenced and out and _LIST_ITEM.match(line):
            previous = out[-1]
            if previous.strip() and not previous[0].isspace() and not _LIST_ITEM.match(previous):
                out.append("")
        out.append(line)
    return out


class _SeparateLists(markdown.preprocessors.Preprocessor):
    def run(self, lines: list[str]) -> list[str]:
        return separate_lists(lines)


class SeparateListsExtension(markdown.Extension):
    """A blank line before a list that follows a paragraph, as in `**Arguments:**` lists."""

    def extendMarkdown(self, md: markdown.Markdown) -> None:
        # After the normalizing preprocessor (priority 30), before the fenced-code one (25).
        md.preprocessors.register(_SeparateLists(md), "jaxtex_separate_lists", 27)


def on_config(config):
    # The same list of extensions builds the pages and (through mkdocstrings) the docstrings.
    config.markdown_extensions.append(SeparateListsExtension())
    return config
