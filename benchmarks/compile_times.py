"""First-call cost (trace + compile) of the public functions, and how it grows with options.

    python benchmarks/compile_times.py

Each row: `jax.jit(f).lower(*args).compile()` timed once in a fresh cache
(`jax.clear_caches()` before each), float32, small representative shapes.
A second table times the first call outside any jit, `f(*args)` until its
result is ready, also in a fresh cache: what a user's first eager call
costs. Functions that jit their own program (`warp_backward`,
`warp_forward`, `build_mipmap`) pay about one compile there; the others run
op by op, compiling each primitive. Prints markdown tables; the figures in
RESULTS.md come from it.
"""

import functools
import os
import time

import jax
import jax.numpy as jnp
import numpy as np

import jaxtex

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
scene = jaxtex.Scene(camera, (jaxtex.SceneObject(jaxtex.Sphere([0.0, 0.0, 0.0], 1.0), jaxtex.Material(texture=image)),),
                     (jaxtex.PointLight([3.0, -3.0, 3.0], [1.0, 1.0, 1.0]),))

CASES = [
    ("quad_to_quad", jaxtex.quad_to_quad, (quad, quad + 1)),
    ("homography_from_points (50)", jaxtex.homography_from_points, (src, dst)),
    ("fit_homography (50)", jaxtex.fit_homography, (src, dst)),
    ("sample bilinear (256 uv)", jaxtex.sample, (image, uv)),
]
for f in ("nearest", "bilinear", "bicubic"):
    CASES.append((f"warp_backward {f} 64x96", functools.partial(jaxtex.warp_backward, out_shape=(64, 96), filter=f), (image, H)))
for f in ("trilinear", "anisotropic", "ewa"):
    CASES.append((f"warp_backward {f} 64x96", functools.partial(jaxtex.warp_backward, out_shape=(64, 96), filter=f, max_anisotropy=8), (image, H)))
CASES += [
    ("warp_backward bilinear supersample 4", functools.partial(jaxtex.warp_backward, out_shape=(64, 96), supersample=4), (image, H)),
    ("warp_forward bilinear", functools.partial(jaxtex.warp_forward, out_shape=(64, 96), splat="bilinear"), (image, H)),
    ("build_mipmap 64x96", jaxtex.build_mipmap, (image,)),
    ("sample_mipmap trilinear (256)", functools.partial(jaxtex.sample_mipmap, filter="trilinear"), (mipmap, uv, J)),
    ("render 32x48 (textured sphere, 1 light)", lambda s: jaxtex.render(s, (32, 48)), (scene,)),
    ("grad of warp_backward bilinear w.r.t. H", jax.grad(lambda h: jnp.sum(jaxtex.warp_backward(image, h, (64, 96)))), (H,)),
]

print(f"jax {jax.__version__}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}\n")
print("| function (shape, options) | first call: trace + compile (s) |\n| --- | ---: |")
for name, fn, args in CASES:
    jax.clear_caches()
    start = time.perf_counter()
    jax.jit(fn).lower(*args).compile()
    print(f"| {name} | {time.perf_counter() - start:.2f} |")

print("\n| function (shape, options) | first call outside jit (s) |\n| --- | ---: |")
for name, fn, args in CASES:
    jax.clear_caches()
    start = time.perf_counter()
    jax.block_until_ready(fn(*args))
    print(f"| {name} | {time.perf_counter() - start:.2f} |")
