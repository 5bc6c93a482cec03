"""Peak memory of one warp, each in a fresh process.

    .venv/bin/python benchmarks/memory.py FILTER SIZE [MAX_ANISOTROPY]

Warps a SIZE×SIZE×3 float32 image onto a SIZE×SIZE output through a
minifying, tilted homography with `warp_backward(filter=FILTER)` (jitted,
pyramid built inside the call; MAX_ANISOTROPY, default 8, is passed only to
the filters that take it), and prints one markdown row: the process's peak
resident set (`ru_maxrss`) against the bytes of the input and output
images, and the wall time of the call, compilation included. `run.py`
starts one process per row, so each peak is that warp's alone.
"""

import functools
import resource
import sys
import time

import common
import jax
import jax.numpy as jnp

import jaxtex

ANISOTROPIC = ("anisotropic", "ewa")  # the filters with a max_anisotropy


def main():
    filter_, size = sys.argv[1], int(sys.argv[2])
    options = {"filter": filter_}
    if filter_ in ANISOTROPIC:
        options["max_anisotropy"] = int(sys.argv[3]) if len(sys.argv) > 3 else 8
    image = jnp.asarray(common.random_image((size, size, 3)))
    s = size - 1
    src = jnp.array([[0, 0], [s, 0], [s, s], [0, s]], jnp.float32)
    dst = jnp.array([[0.35 * s, 0.1 * s], [0.65 * s, 0.1 * s], [s, s], [0, s]], jnp.float32)
    warp = jax.jit(functools.partial(jaxtex.warp_backward, out_shape=(size, size), **options))
    start = time.perf_counter()
    out = warp(image, jaxtex.quad_to_quad(src, dst)).block_until_ready()
    seconds = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    mb = 2**20
    label = filter_ + (f" ×{options['max_anisotropy']}" if "max_anisotropy" in options else "")
    print(f"| {label} | {size}² | {image.nbytes / mb:.0f} MB | {out.nbytes / mb:.0f} MB | {peak / mb:.0f} MB "
          f"| {seconds:.1f} s |")  # fmt: skip


if __name__ == "__main__":
    main()
