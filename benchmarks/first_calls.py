"""First calls against their budgets: what a new user waits for, compile and run, in a fresh process per row.

    .venv/bin/python benchmarks/first_calls.py [--quick]
    .venv/bin/python benchmarks/first_calls.py --row NAME    # one row, in this process

The protocol: each row runs in a new interpreter, with the persistent
compilation cache off; JAX and jaxtex are imported and the inputs made
(with numpy, so that no jaxtex program is compiled on the way) before the
clock starts; the clock stops when the first call's result is ready.
float32, called outside any jit, as a notebook user calls it. The budgets
are the first-contact targets of the library (compile plus run on a 2-core
CPU); a row over its budget says so. `--quick` runs the cheapest rows.
"""

import argparse
import functools
import os
import subprocess
import sys
import time

import common
import numpy as np

# name → budget in seconds
BUDGETS = {
    "warp_backward 512² bilinear": 1.0,
    "warp_backward 512² trilinear": 1.5,
    "warp_backward 512² anisotropic (max 8)": 2.5,
    "warp_backward 512² EWA (max 8)": 5.0,
    "jax.grad of a 512² bilinear warp w.r.t. H": 2.0,
    "fit_homography, 200 points, Cauchy loss": 4.0,
    "align_images 256², default levels": 10.0,
    "render 128² (two textured objects, a light, bump, environment)": 5.0,
}
QUICK = ("warp_backward 512² bilinear", "warp_backward 512² trilinear")


def _warp_inputs():
    """The 512²×3 image and the perspective H of the warp rows."""
    import jax.numpy as jnp

    image = jnp.asarray(common.random_image((512, 512, 3)))
    H = jnp.asarray(common.corners_homography(512, [[30, 15], [490, 55], [505, 495], [10, 450]]))
    return image, H


def _warp_row(filter_options):
    import jaxtex

    image, H = _warp_inputs()
    return functools.partial(jaxtex.warp_backward, image, H, (512, 512), **filter_options)


def _grad_row():
    import jax
    import jax.numpy as jnp

    import jaxtex

    image, H = _warp_inputs()
    loss = jax.grad(lambda h: jnp.sum(jaxtex.warp_backward(image, h, (512, 512)) ** 2))
    return functools.partial(loss, H)


def _fit_row():
    import jax.numpy as jnp

    import jaxtex

    rng = np.random.default_rng(0)
    src = rng.uniform(0, 640, (200, 2))
    H = np.array([[1.02, 0.03, 12.0], [-0.02, 0.98, -7.0], [2e-5, -1e-5, 1.0]])
    dst = common.map_points(H[None], src[None])[0] + rng.normal(0, 0.5, src.shape)
    dst[:40] += rng.normal(0, 40, (40, 2))  # 20 % outliers
    src, dst = jnp.asarray(src, jnp.float32), jnp.asarray(dst, jnp.float32)
    return functools.partial(jaxtex.fit_homography, src, dst, robust="cauchy", scale=1.0)


def _align_row():
    import jax.numpy as jnp
    import skimage.data
    import skimage.transform

    import jaxtex

    template = skimage.transform.resize(skimage.data.astronaut(), (256, 256), anti_aliasing=True)
    true_H = np.array([[1.01, 0.02, 3.0], [-0.015, 0.99, -2.0], [1e-5, 2e-5, 1.0]])
    # The moved image by scikit-image (dst_from_src's inverse maps output to input): no jaxtex compile.
    image = skimage.transform.warp(template, skimage.transform.ProjectiveTransform(np.linalg.inv(true_H)))
    template, image = jnp.asarray(template, jnp.float32), jnp.asarray(image, jnp.float32)
    return functools.partial(jaxtex.align_images, template, image)


def _render_row():
    import jax.numpy as jnp

    import jaxtex

    texture = jnp.asarray(common.random_image((64, 64, 3)))
    bumps = jnp.asarray(common.random_image((64, 64, 1), seed=1))
    environment = jnp.asarray(common.random_image((32, 64, 3), seed=2))
    camera = jaxtex.PinholeCamera.look_at([0.0, -5.0, 1.5], [0.0, 0.0, 0.0], (128, 128))
    ball = jaxtex.Material(texture=texture, filter="trilinear", bump=bumps, bump_scale=0.02, reflectivity=0.3)
    floor = jaxtex.Material(texture=texture, specular=0.4)
    objects = (
        jaxtex.SceneObject(jaxtex.Sphere([0.0, 0.0, 0.0], 1.0), ball),
        jaxtex.SceneObject(jaxtex.Plane([0.0, 0.0, -1.0], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0]), floor),
    )
    light = jaxtex.PointLight([3.0, -3.0, 4.0], [1.0, 1.0, 1.0])
    scene = jaxtex.Scene(camera, objects, (light,), environment=environment)
    return functools.partial(jaxtex.render, scene, (128, 128))


ROWS = {
    "warp_backward 512² bilinear": lambda: _warp_row({"filter": "bilinear"}),
    "warp_backward 512² trilinear": lambda: _warp_row({"filter": "trilinear"}),
    "warp_backward 512² anisotropic (max 8)": lambda: _warp_row(
        {"filter": "anisotropic", "max_anisotropy": 8}
    ),
    "warp_backward 512² EWA (max 8)": lambda: _warp_row({"filter": "ewa", "max_anisotropy": 8}),
    "jax.grad of a 512² bilinear warp w.r.t. H": _grad_row,
    "fit_homography, 200 points, Cauchy loss": _fit_row,
    "align_images 256², default levels": _align_row,
    "render 128² (two textured objects, a light, bump, environment)": _render_row,
}


def first_call(name: str) -> float:
    """Seconds of the first call of row `name`, its inputs made before the clock starts."""
    import jax

    jax.config.update("jax_enable_compilation_cache", False)
    call = ROWS[name]()
    start = time.perf_counter()
    jax.block_until_ready(call())
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    parser.add_argument(
        "--row", choices=list(ROWS), help="time one row in this process and print its seconds"
    )
    args = parser.parse_args()
    if args.row is not None:
        print(f"{first_call(args.row):.3f}")
        return
    load = common.load_text(os.getloadavg())
    print(f"{os.cpu_count()} cores, load average at start {load}; one process a row\n")
    print("| first call | budget (s) | measured (s) | within budget |")
    print("| --- | ---: | ---: | :---: |")
    for name, budget in BUDGETS.items():
        if args.quick and name not in QUICK:
            continue
        done = subprocess.run(
            [sys.executable, __file__, "--row", name], capture_output=True, text=True, check=False
        )
        if done.returncode != 0:
            print(
                f"| {name} | {budget:g} | failed: {done.stderr.strip().splitlines()[-1]} | no |", flush=True
            )
            continue
        seconds = float(done.stdout.strip().splitlines()[-1])
        print(
            f"| {name} | {budget:g} | {seconds:.2f} | {'yes' if seconds <= budget else '**no**'} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
