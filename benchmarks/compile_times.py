"""First-call cost (trace + compile) of the public functions, and how it grows with options.

    .venv/bin/python benchmarks/compile_times.py [--quick]

Each row: `jax.jit(f).lower(*args).compile()` timed once in a fresh cache
(`jax.clear_caches()` before each), float32, small representative shapes.
A second table times the first call outside any jit, `f(*args)` until its
result is ready, also in a fresh cache: what a user's first eager call
costs. Functions that jit their own program (`warp_backward`,
`warp_forward`, `build_mipmap`) pay about one compile there; the others run
op by op, compiling each primitive. This is the one benchmark that times
compilation; every other one excludes it. `--quick`: three rows only.
"""

import argparse
import functools
import os
import time

import common
import jax
import jax.numpy as jnp
import numpy as np

import jaxtex


def cases():
    """(name, function, arguments) of every row, in the tables' order."""
    rng = np.random.default_rng(0)
    image = jnp.asarray(rng.random((64, 96, 3)), jnp.float32)
    quad = jnp.asarray([[0, 0], [95, 0], [95, 63], [0, 63]], jnp.float32)
    H = jaxtex.quad_to_quad(quad, quad + jnp.asarray(rng.normal(0, 3, (4, 2)), jnp.float32))
    src = jnp.asarray(rng.random((50, 2)) * 90, jnp.float32)
    dst = jaxtex.apply_homography(H, src)
    uv = jnp.asarray(rng.random((256, 2)), jnp.float32)
    J = jnp.broadcast_to(jnp.asarray([[0.02, 0.0], [0.0, 0.01]], jnp.float32), (256, 2, 2))
    mipmap = jaxtex.build_mipmap(image)
    camera = jaxtex.PinholeCamera.look_at([0.0, -4.0, 0.5], [0.0, 0.0, 0.0], (32, 48))
    sphere = jaxtex.SceneObject(jaxtex.Sphere([0.0, 0.0, 0.0], 1.0), jaxtex.Material(texture=image))
    scene = jaxtex.Scene(camera, (sphere,), (jaxtex.PointLight([3.0, -3.0, 3.0], [1.0, 1.0, 1.0]),))

    def warp(**options):
        return functools.partial(jaxtex.warp_backward, out_shape=(64, 96), **options)

    rows = [
        ("quad_to_quad", jaxtex.quad_to_quad, (quad, quad + 1)),
        ("homography_from_points (50)", jaxtex.homography_from_points, (src, dst)),
        ("fit_homography (50)", jaxtex.fit_homography, (src, dst)),
        ("sample bilinear (256 uv)", jaxtex.sample, (image, uv)),
    ]
    for f in ("nearest", "bilinear", "bicubic", "trilinear"):
        rows.append((f"warp_backward {f} 64x96", warp(filter=f), (image, H)))
    for f in ("anisotropic", "ewa"):  # the filters that take a max_anisotropy
        rows.append((f"warp_backward {f} ×8 64x96", warp(filter=f, max_anisotropy=8), (image, H)))
    loss = jax.grad(lambda h: jnp.sum(jaxtex.warp_backward(image, h, (64, 96))))
    push = functools.partial(jaxtex.warp_forward, out_shape=(64, 96), splat="bilinear")
    lookup = functools.partial(jaxtex.sample_mipmap, filter="trilinear")
    return rows + [
        ("warp_backward bilinear supersample 4", warp(supersample=4), (image, H)),
        ("warp_forward bilinear", push, (image, H)),
        ("build_mipmap 64x96", jaxtex.build_mipmap, (image,)),
        ("sample_mipmap trilinear (256)", lookup, (mipmap, uv, J)),
        ("render 32x48 (textured sphere, 1 light)", lambda s: jaxtex.render(s, (32, 48)), (scene,)),
        ("grad of warp_backward bilinear w.r.t. H", loss, (H,)),
    ]


QUICK = ("quad_to_quad", "warp_backward bilinear 64x96", "warp_backward trilinear 64x96")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    quick = parser.parse_args().quick
    rows = [row for row in cases() if not quick or row[0] in QUICK]
    print(f"{os.cpu_count()} cores, load average at start {common.load_text(os.getloadavg())}\n")
    print("| function (shape, options) | trace + compile under `jax.jit` (s) | first call outside jit (s) |")
    print("| --- | ---: | ---: |")
    for name, fn, args in rows:
        jax.clear_caches()
        start = time.perf_counter()
        jax.jit(fn).lower(*args).compile()
        compiled = time.perf_counter() - start
        jax.clear_caches()
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        print(f"| {name} | {compiled:.2f} | {time.perf_counter() - start:.2f} |", flush=True)


if __name__ == "__main__":
    main()
