"""The 1024²×3 bilinear warp and its gradients: jaxtex at a git revision against the working tree, one process.

    .venv/bin/python benchmarks/ab_warp.py REV [--rounds 12]

On a shared machine two runs minutes apart differ by more than most changes
do, so a before/after comparison is only worth its ratio when both sides are
timed in the same process, in interleaved rounds. This script exports
`jaxtex/` at REV (`git archive`) as a package `jaxtex_at_rev` — the package's
imports are relative, so the copy runs as it was — and times the forward warp
of `test_bench_warp.py`'s problem and the reverse-mode gradients of Σ warp²
with respect to H, to the image and to both, each `jax.jit`-ed whole, for
both versions; one call of each per round. It prints the medians of CPU time
(user + system of the process, which a descheduled thread does not inflate)
and of wall time, and new/old ratios.
"""

import argparse
import io
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import jaxtex
from test_bench_warp import SIZE, _homography  # benchmarks/ is on sys.path when this runs as a script

ROOT = Path(__file__).resolve().parent.parent


def _export(rev: str, into: Path) -> None:
    """`jaxtex/` at `rev`, as the package `jaxtex_at_rev` under `into`."""
    archive = subprocess.run(
        ["git", "archive", rev, "jaxtex"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    (into / "jaxtex").rename(into / "jaxtex_at_rev")


def _cases(module):
    def warp(image, H):
        return module.warp_backward(image, H, (SIZE, SIZE))

    def loss(image, H):
        return jnp.sum(warp(image, H) ** 2)

    return {
        "forward": jax.jit(warp),
        "grad H": jax.jit(jax.grad(loss, 1)),
        "grad image": jax.jit(jax.grad(loss, 0)),
        "grad image and H": jax.jit(jax.grad(loss, (0, 1))),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("rev", help="the git revision to compare the working tree with")
    parser.add_argument("--rounds", type=int, default=12)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        _export(args.rev, Path(tmp))
        sys.path.insert(0, tmp)
        import jaxtex_at_rev

        image = jnp.asarray(np.random.default_rng(0).random((SIZE, SIZE, 3), dtype=np.float32))
        H = jnp.asarray(_homography(SIZE, [[60, 30], [980, 110], [1010, 990], [20, 900]]))
        versions = {args.rev: _cases(jaxtex_at_rev), "working tree": _cases(jaxtex)}
        for cases in versions.values():
            for f in cases.values():
                jax.block_until_ready(f(image, H))  # compile
        cpu = {(v, c): [] for v in versions for c in versions[v]}
        wall = {key: [] for key in cpu}
        for _ in range(args.rounds):
            for v, c in cpu:
                f = versions[v][c]
                t, p = time.perf_counter(), time.process_time()
                jax.block_until_ready(f(image, H))
                wall[(v, c)].append(time.perf_counter() - t)
                cpu[(v, c)].append(time.process_time() - p)
    old, new = versions
    ms = {key: (1e3 * statistics.median(cpu[key]), 1e3 * statistics.median(wall[key])) for key in cpu}
    print(
        f"{args.rounds} interleaved rounds, medians; load average at end {', '.join(f'{x:.1f}' for x in os.getloadavg())}\n"
    )
    print(
        f"| case | CPU ms, {old} | CPU ms, {new} | new/old (CPU) | wall ms, {old} | wall ms, {new} | new/old (wall) |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for c in versions[old]:
        (co, wo), (cn, wn) = ms[(old, c)], ms[(new, c)]
        print(f"| {c} | {co:.1f} | {cn:.1f} | {cn / co:.2f} | {wo:.1f} | {wn:.1f} | {wn / wo:.2f} |")
    for v in versions:
        forward = ms[(v, "forward")][0]
        ratios = ", ".join(f"{c} {ms[(v, c)][0] / forward:.2f}×" for c in versions[v] if c != "forward")
        print(f"\n{v}: CPU time relative to its forward pass: {ratios}")


if __name__ == "__main__":
    main()
