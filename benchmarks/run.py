"""Every benchmark figure the README promises, in one command that writes `benchmarks/RESULTS.md`.

    .venv/bin/python benchmarks/run.py              # full run (10–15 minutes on 2 cores), writes RESULTS.md
    .venv/bin/python benchmarks/run.py --quick      # smoke run (a few minutes), prints the page instead
    .venv/bin/python benchmarks/run.py --accuracy   # also rerun accuracy.py (accuracy.md, 3–6 minutes more)
    .venv/bin/python benchmarks/run.py --only warps,renders --out PAGE.md   # some sections (device.sh)

Each section runs in its own process (`python benchmarks/X.py`, from the
repository root), so that one cannot disturb the next and each starts with
a cold JAX cache; its markdown output goes into the page under the command
that produced it. In order: the warps (1024²×3 and a 16×256²×3 batch
against OpenCV, kornia, scikit-image), the gradients of the warp, the MIP
chain, 10,000 quads and DLT problems → H, 1,000 homography fits, render
time per effect, the cost of the anti-aliasing filters against bilinear,
the first calls a new user waits for against their budgets (a fresh
process per row) and where their compile time goes, and peak memory of one warp. The accuracy
table (`accuracy.md`, written by `accuracy.py`) is linked, and rerun only
with `--accuracy`. A section that fails is reported in the page with its
error, the others still run, and the exit status is 1.

The methodology (public API only, interleaved medians, ratios within one
run, peers checked first, compilation excluded) is in `benchmarks/README.md`.
"""

import argparse
import ast
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import common

HERE = common.HERE
ROOT = common.ROOT
SECTION_TIMEOUT_S = 1200

# (heading, script, extra arguments of the full run); every script also takes --quick.
SECTIONS = [
    ("Warps", "test_bench_warp.py"),
    ("Gradients of the warp", "test_bench_gradient.py"),
    ("MIP chain", "test_bench_mipmap.py"),
    ("Homographies", "test_bench_homography.py"),
    ("Homography fits", "test_bench_fit.py"),
    ("Renders", "test_bench_render.py"),
    ("Anti-aliasing cost", "aa_cost.py"),
    ("Compile times", "compile_times.py"),
]
# memory.py rows: (filter, size[, max_anisotropy]), one process each.
MEMORY = [("bilinear", "1024"), ("trilinear", "4096"), ("anisotropic", "4096", "8"), ("ewa", "4096", "8")]
MEMORY_QUICK = MEMORY[:1]


def summary(script: str) -> str:
    """The first line of a script's docstring."""
    tree = ast.parse((HERE / script).read_text())
    return (ast.get_docstring(tree) or "").split("\n")[0]


def anchor(heading: str) -> str:
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def run_script(args: list[str]) -> tuple[bool, str, float]:
    """(succeeded, markdown, seconds) of `python benchmarks/ARGS` in the repository root."""
    start = time.perf_counter()
    try:
        done = subprocess.run(
            [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=SECTION_TIMEOUT_S
        )
    except subprocess.TimeoutExpired:
        return False, f"**Timed out** after {SECTION_TIMEOUT_S} s.", time.perf_counter() - start
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        tail = (done.stdout[-1500:] + "\n" + done.stderr[-2500:]).strip()
        return False, f"**Failed** (exit status {done.returncode}):\n\n```\n{tail}\n```", seconds
    return True, done.stdout.strip(), seconds


def chosen(heading: str, only: str | None) -> bool:
    """Whether `--only` (comma-separated words, matched against the start of headings) names `heading`."""
    if only is None:
        return True
    return any(heading.lower().startswith(word.strip().lower()) for word in only.split(",") if word.strip())


def command(args: list[str]) -> str:
    return "`.venv/bin/python " + " ".join(args) + "`"


def section(heading: str, script: str, quick: bool) -> tuple[bool, list[str], float]:
    args = [f"benchmarks/{script}"] + (["--quick"] if quick else [])
    print(f"[run.py] {heading}: {' '.join(args)}", file=sys.stderr, flush=True)
    ok, text, seconds = run_script(args)
    lines = [
        f"## {heading}",
        "",
        f"{summary(script)} Command: {command(args)} ({seconds:.0f} s).",
        "",
        text,
        "",
    ]
    return ok, lines, seconds


def memory_section(quick: bool) -> tuple[bool, list[str], float]:
    print("[run.py] Memory", file=sys.stderr, flush=True)
    rows, ok, total = [], True, 0.0
    for row in MEMORY_QUICK if quick else MEMORY:
        good, text, seconds = run_script(["benchmarks/memory.py", *row])
        ok, total = ok and good, total + seconds
        rows.append(text if good else f"| {' '.join(row)} | failed | | | | |\n\n{text}\n")
    lines = [
        "## Memory",
        "",
        f"{summary('memory.py')} Command, one process per row: "
        + ", ".join(command(["benchmarks/memory.py", *row]) for row in (MEMORY_QUICK if quick else MEMORY))
        + f" ({total:.0f} s in all).",
        "",
        "| filter | size | input | output | peak RSS | wall time (incl. compile) |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
        *rows,
        "",
    ]
    return ok, lines, total


def accuracy_section(rerun: bool) -> tuple[bool, list[str], float]:
    ok, seconds, lines = True, 0.0, ["## Accuracy", ""]
    if rerun:
        print("[run.py] Accuracy: benchmarks/accuracy.py", file=sys.stderr, flush=True)
        ok, text, seconds = run_script(["benchmarks/accuracy.py"])
        if not ok:
            lines += [text, ""]
    page = HERE / "accuracy.md"
    written = re.search(r"jaxtex (commit \w+)", page.read_text()) if page.exists() else None
    when = (
        f"rewritten by this run ({seconds:.0f} s)"
        if rerun and ok
        else "not rerun by this run (`run.py --accuracy` reruns it)"
    )
    lines += [
        "Error against a dense float64 reference, and time, of every filter on the two scenes: "
        f"[`accuracy.md`](accuracy.md) and its plot `accuracy.png`, written by "
        f"{command(['benchmarks/accuracy.py'])} — {when}"
        + (f"; the page states its jaxtex {written.group(1)}." if written else "."),
        "",
    ]
    return ok, lines, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--quick", action="store_true", help="smoke run: few rounds, small cases; prints the page"
    )
    parser.add_argument("--accuracy", action="store_true", help="also rerun accuracy.py (several minutes)")
    parser.add_argument("--out", help="where to write the page (default: RESULTS.md; with --quick: stdout)")
    parser.add_argument("--only", help="comma-separated sections, each named by its heading's first word(s)")
    args = parser.parse_args()
    out = args.out or ("-" if args.quick else str(HERE / "RESULTS.md"))
    info = common.machine()
    started = time.perf_counter()
    body, failed = [], []
    sections = [(h, s) for h, s in SECTIONS if chosen(h, args.only)]
    results = [section(heading, script, args.quick) for heading, script in sections]
    headings = [heading for heading, _ in sections]
    if chosen("Memory", args.only):
        results.append(memory_section(args.quick))
        headings.append("Memory")
    if chosen("Accuracy", args.only):
        results.append(accuracy_section(args.accuracy))
        headings.append("Accuracy")
    for heading, (ok, lines, _) in zip(headings, results):
        body += lines
        if not ok:
            failed.append(heading)
    minutes = (time.perf_counter() - started) / 60
    invocation = " ".join(["benchmarks/run.py", *sys.argv[1:]])
    page = [
        "# Benchmark results",
        "",
        f"Written by {command([invocation])} in {minutes:.1f} minutes"
        + (" (a `--quick` smoke run: few rounds, small cases)" if args.quick else "")
        + "; do not edit by hand, rerun it. Each section names the command that printed it. "
        "How the figures are taken — public API only, medians over interleaved rounds in one process, "
        "ratios only within one table, every peer checked to compute the same thing before it is timed, "
        "compilation excluded except under *Compile times* — is in [README.md](README.md). "
        "Wall times stretch with the machine's load; the CPU column (process user + system time, "
        "all threads) hardly does.",
        "",
        "**Machine**",
        "",
        *common.machine_lines(info, os.getloadavg()),
        "",
        "**Sections**: " + " · ".join(f"[{h}](#{anchor(h)})" for h in headings),
        "",
    ]
    if failed:
        page += [f"**Failed sections**: {', '.join(failed)} (their errors are in place below).", ""]
    text = "\n".join(page + body).rstrip() + "\n"
    if out == "-":
        sys.stdout.write(text)
    else:
        Path(out).write_text(text)
        print(f"[run.py] wrote {out} in {minutes:.1f} minutes", file=sys.stderr)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
