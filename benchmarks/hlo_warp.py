"""What XLA:CPU makes of the benchmarked warp: the kernels of the compiled HLO.

    python benchmarks/hlo_warp.py            # 1024² × 3, as in test_bench_warp.py
    python benchmarks/hlo_warp.py --batch    # 16 × 256² × 3, vmapped

Lists each top-level instruction of the compiled module's entry computation
that is a kernel (fusion, gather, custom call, ...) with its output shape, its
per-pixel operands (arrays materialized between kernels), how many gathers and
divides it contains, and, from the optimized LLVM IR that XLA dumps, how
many SIMD instructions and scalar float loads it has — so one can see where
the coordinate computation ends up and how the texel fetches are done.
"""

import atexit
import glob
import os
import re
import shutil
import sys
import tempfile

DUMP = tempfile.mkdtemp(prefix="jaxtex-hlo-")
atexit.register(shutil.rmtree, DUMP, ignore_errors=True)
os.environ["XLA_FLAGS"] = os.environ.get("XLA_FLAGS", "") + f" --xla_dump_to={DUMP}"

import common  # noqa: E402, F401  (after XLA_FLAGS; puts this checkout's jaxtex first on sys.path)
import jax  # noqa: E402  (after XLA_FLAGS)
import jax.numpy as jnp  # noqa: E402

import jaxtex  # noqa: E402


def compiled_text(batch: bool) -> str:
    if batch:

        def warp(images, Hs):
            return jax.vmap(lambda im, H: jaxtex.warp_backward(im, H, (256, 256)))(images, Hs)

        args = jnp.zeros((16, 256, 256, 3), jnp.float32), jnp.tile(jnp.eye(3), (16, 1, 1))
    else:

        def warp(image, H):
            return jaxtex.warp_backward(image, H, (1024, 1024))

        args = jnp.zeros((1024, 1024, 3), jnp.float32), jnp.eye(3)
    compiled = jax.jit(warp).lower(*args).compile()
    return compiled.as_text()


def computations(text: str) -> dict[str, str]:
    """name → body of every computation in the HLO text."""
    bodies, name, lines = {}, None, []
    for line in text.splitlines():
        head = re.match(r"^(?:ENTRY )?%?([\w.\-]+) .*\{$", line)
        if head and not line.startswith(" "):
            name, lines = head.group(1), []
        elif line.startswith("}") and name:
            bodies[name] = "\n".join(lines)
            name = None
        elif name:
            lines.append(line)
    return bodies


def llvm_counts(kernel: str) -> tuple[str, str]:
    """SIMD instructions and scalar float loads in the kernel's optimized LLVM IR ("?" if not dumped)."""
    files = glob.glob(os.path.join(DUMP, f"*.jit_warp.{kernel}_kernel_module.ir-with-opt.ll"))
    if not files:
        return "?", "?"
    with open(files[0]) as f:
        ir = f.read()
    return str(len(re.findall(r"<\d+ x (?:float|i\d+)>", ir))), str(len(re.findall(r"load float,", ir)))


def main(batch: bool) -> None:
    text = compiled_text(batch)
    bodies = computations(text)
    entry = text[text.index("ENTRY") :].split("\n}")[0]
    shapes = dict(re.findall(r"%([\w.\-]+) = (\S+)", entry))  # instruction → shape

    def per_pixel(shape):
        dims = [int(d) for d in re.findall(r"\d+", shape.split("{")[0])]
        size = 1
        for d in dims:
            size *= d
        return len(dims) >= 2 and 1 not in dims and size >= 256 * 256

    print(f"{'kernel':28s} {'output':24s} gathers divides SIMD-ops scalar-loads  per-pixel operands")
    for line in entry.splitlines()[1:]:
        m = re.match(r"\s*(?:ROOT )?%([\w.\-]+) = (\S+) ([\w\-]+)\((.*?)\)(.*)", line)
        if not m or m.group(3) in ("parameter", "constant", "bitcast", "tuple", "get-tuple-element"):
            continue
        name, shape, _, operands, rest = m.groups()
        called = re.search(r"calls=%([\w.\-]+)", rest)
        body = bodies.get(called.group(1), "") if called else line
        names = re.findall(r"%([\w.\-]+)", operands)
        big = [shapes[o].split("{")[0] for o in names if per_pixel(shapes.get(o, ""))]
        simd, loads = llvm_counts(name)
        print(f"{name:28s} {shape.split('{')[0]:24s} {body.count(' gather('):7d} {body.count(' divide('):7d}"
              f" {simd:>8s} {loads:>12s}  {', '.join(big)}")


if __name__ == "__main__":
    main("--batch" in sys.argv)
