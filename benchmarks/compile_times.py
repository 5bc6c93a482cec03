"""Compile times: the first calls a new user waits for against their budgets, where it goes, what unrolls.

    .venv/bin/python benchmarks/compile_times.py [--quick]
    .venv/bin/python benchmarks/compile_times.py --row NAME    # one budget row, in this process (JSON)

The budget protocol: each row runs in a new interpreter, with the persistent
compilation cache off; JAX and jaxtex are imported and the inputs made
before the
clock starts (the scene's camera and objects by jaxtex's constructors, the
rest by numpy); the clock stops when the first call's result is ready.
float32, called outside any jit, as a notebook user calls it. The budgets
are the first-contact targets of the library (compile plus run on a 2-core
CPU); a row over its budget says so.

Then, in the same process with JAX's caches cleared, the same program is
built again under `jax.jit` one stage at a time — Python tracing to a jaxpr,
lowering to StableHLO, XLA's compile — which splits the first call, and is
measured: equations of the jaxpr (every sub-jaxpr counted, each once),
instructions of the optimized HLO, `while` loops. "Where it goes" counts
the jaxpr's equations by the stage of jaxtex that traced them (the jaxtex
function the public one called; solver machinery that equinox, optimistix
or lineax traced without a jaxtex frame on its stack is named by its
package). "What unrolls" compiles each program again at several values of
the count it unrolls at trace time (the anisotropic probes, the pyramid
levels, the robust start). The last table: trace + compile of the public
functions at small shapes, under `jax.jit` and outside it. This is the one
benchmark that times compilation; every other one excludes it. `--quick`:
the two cheapest budget rows and the smallest other tables.
"""

import argparse
import collections
import functools
import json
import os
import subprocess
import sys
import time

import common
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxtex

BUDGETS = {  # name → budget in seconds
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
SOLVER_PACKAGES = ("optimistix", "lineax", "equinox")


# ------------------------------------------------------------- the budget rows
# Each returns (function, args, kwargs): every array an argument, never a
# closed-over constant, so that the staged rebuild compiles the program the
# first call compiled.


def _warp_inputs():
    """The 512²×3 image and the perspective H of the warp rows."""
    image = jnp.asarray(common.random_image((512, 512, 3)))
    corners = np.array([[0, 0], [511, 0], [511, 511], [0, 511]], np.float64)
    H = common.homography_numpy(corners, np.array([[30, 15], [490, 55], [505, 495], [10, 450]], np.float64))
    return image, jnp.asarray(H, jnp.float32)


def _warp_row(**filter_options):
    image, H = _warp_inputs()
    return functools.partial(jaxtex.warp_backward, out_shape=(512, 512), **filter_options), (image, H), {}


def _squared_warp(H, image):
    return jnp.sum(jaxtex.warp_backward(image, H, (512, 512)) ** 2)


def _grad_row():
    image, H = _warp_inputs()
    return jax.grad(_squared_warp), (H, image), {}


def _fit_problem():
    rng = np.random.default_rng(0)
    src = rng.uniform(0, 640, (200, 2))
    H = np.array([[1.02, 0.03, 12.0], [-0.02, 0.98, -7.0], [2e-5, -1e-5, 1.0]])
    dst = common.map_points(H[None], src[None])[0] + rng.normal(0, 0.5, src.shape)
    dst[:40] += rng.normal(0, 40, (40, 2))  # 20 % outliers
    return jnp.asarray(src, jnp.float32), jnp.asarray(dst, jnp.float32)


def _fit_row(robust="cauchy"):
    return jaxtex.fit_homography, _fit_problem(), {"robust": robust, "scale": 1.0}


def _align_problem():
    import skimage.data
    import skimage.transform

    template = skimage.transform.resize(skimage.data.astronaut(), (256, 256), anti_aliasing=True)
    true_H = np.array([[1.01, 0.02, 3.0], [-0.015, 0.99, -2.0], [1e-5, 2e-5, 1.0]])
    # The moved image by scikit-image (dst_from_src's inverse maps output to input): no jaxtex compile.
    image = skimage.transform.warp(template, skimage.transform.ProjectiveTransform(np.linalg.inv(true_H)))
    return jnp.asarray(template, jnp.float32), jnp.asarray(image, jnp.float32)


def _align_row(**options):
    return jaxtex.align_images, _align_problem(), options


def _render_row():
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
    return functools.partial(jaxtex.render, shape=(128, 128)), (scene,), {}


ROWS = {
    "warp_backward 512² bilinear": lambda: _warp_row(filter="bilinear"),
    "warp_backward 512² trilinear": lambda: _warp_row(filter="trilinear"),
    "warp_backward 512² anisotropic (max 8)": lambda: _warp_row(filter="anisotropic", max_anisotropy=8),
    "warp_backward 512² EWA (max 8)": lambda: _warp_row(filter="ewa", max_anisotropy=8),
    "jax.grad of a 512² bilinear warp w.r.t. H": _grad_row,
    "fit_homography, 200 points, Cauchy loss": _fit_row,
    "align_images 256², default levels": _align_row,
    "render 128² (two textured objects, a light, bump, environment)": _render_row,
}


# ------------------------------------------------------ the staged rebuild


def _sub_jaxprs(eqn):
    for value in eqn.params.values():
        for item in value if isinstance(value, (list, tuple)) else (value,):
            if hasattr(item, "eqns"):
                yield item
            elif hasattr(item, "jaxpr"):
                yield item.jaxpr if hasattr(item.jaxpr, "eqns") else item.jaxpr.jaxpr


def _equations(jaxpr):
    """Every equation of `jaxpr` and of its sub-jaxprs (loop bodies, branches, custom rules), each once."""
    for eqn in jaxpr.eqns:
        yield eqn
        for sub in _sub_jaxprs(eqn):
            yield from _equations(sub)


def _stage(eqn) -> str:
    """The jaxtex function below the public one on the stack that traced `eqn`, or the solver package."""
    frames = eqn.source_info.traceback.frames if eqn.source_info.traceback is not None else []
    ours = [f for f in reversed(frames) if "/jaxtex/" in f.file_name and "_compile.py" not in f.file_name]
    if ours:
        frame = ours[1] if len(ours) > 1 else ours[0]
        return f"{os.path.basename(frame.file_name)}:{frame.function_name}"
    for frame in frames:
        parts = frame.file_name.split(os.sep)
        package = next((p for p in SOLVER_PACKAGES if p in parts), None)
        if package is not None:
            return f"{package} (solver machinery)"
    return "unattributed (a stack without jaxtex frames)"


def staged_build(function, args, kwargs) -> dict:
    """Trace, lower and compile `function(*args, **kwargs)` under `jax.jit`, each timed, caches cleared."""
    jax.clear_caches()
    dynamic, static = eqx.partition((args, kwargs), eqx.is_array)

    def program(dynamic):
        a, k = eqx.combine(dynamic, static)
        return function(*a, **k)

    start = time.perf_counter()
    traced = jax.jit(program).trace(dynamic)
    traced_at = time.perf_counter()
    lowered = traced.lower()
    lowered_at = time.perf_counter()
    compiled = lowered.compile()
    compiled_at = time.perf_counter()
    hlo = compiled.as_text()
    stages = collections.Counter(_stage(e) for e in _equations(traced.jaxpr.jaxpr))
    return {
        "trace": traced_at - start,
        "lower": lowered_at - traced_at,
        "compile": compiled_at - lowered_at,
        "equations": sum(stages.values()),
        "hlo": sum(1 for line in hlo.splitlines() if " = " in line),
        "loops": hlo.count(" while("),
        "stages": stages.most_common(5),
    }


def measure_row(name: str) -> dict:
    """The first call of row `name` (its inputs made before the clock starts), then its staged rebuild."""
    jax.config.update("jax_enable_compilation_cache", False)
    function, args, kwargs = ROWS[name]()
    start = time.perf_counter()
    jax.block_until_ready(function(*args, **kwargs))
    first = time.perf_counter() - start
    return {"first": first, **staged_build(function, args, kwargs)}


# ------------------------------------------------------------------ tables


def _run_rows(names) -> dict[str, dict | str]:
    """Each row's measurements from a fresh interpreter, or the last line of its error."""
    results = {}
    for name in names:
        done = subprocess.run(
            [sys.executable, __file__, "--row", name], capture_output=True, text=True, check=False
        )
        if done.returncode != 0:
            results[name] = (done.stderr.strip().splitlines() or ["no output"])[-1]
        else:
            results[name] = json.loads(done.stdout.strip().splitlines()[-1])
    return results


def budget_table(results) -> None:
    columns = ["first call", "budget (s)", "measured (s)", "within budget", "trace (s)", "lower (s)"]
    columns += ["XLA compile (s)", "jaxpr equations", "HLO instructions", "while loops"]
    print("| " + " | ".join(columns) + " |")
    print("| --- | ---: | ---: | :---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, r in results.items():
        budget = BUDGETS[name]
        if isinstance(r, str):
            print(f"| {name} | {budget:g} | failed: {r} | no | | | | | | |", flush=True)
            continue
        within = "yes" if r["first"] <= budget else "**no**"
        print(
            f"| {name} | {budget:g} | {r['first']:.2f} | {within} | {r['trace']:.2f} | {r['lower']:.2f} "
            f"| {r['compile']:.2f} | {r['equations']} | {r['hlo']} | {r['loops']} |",
            flush=True,
        )
    print(
        "\nThe split columns rebuild the same program in the same process, caches cleared; their sum "
        "exceeds the first call by the rebuild's own overhead, and the first call adds the run.\n"
    )


def stages_table(results) -> None:
    print("Where it goes — the jaxpr's equations by the stage that traced them (the five largest):\n")
    print("| first call | stages (equations, share) |")
    print("| --- | --- |")
    for name, r in results.items():
        if isinstance(r, str):
            continue
        total = r["equations"]
        parts = ", ".join(f"`{stage}` {n} ({100 * n / total:.0f} %)" for stage, n in r["stages"])
        print(f"| {name} | {parts} |", flush=True)
    print()


def unrolling_cases(quick: bool):
    """(what, count, function, args, kwargs): programs whose size grows with a count fixed at trace time."""
    cases = []
    for m in (1, 8) if quick else (1, 2, 4, 8, 16):
        row = _warp_row(filter="anisotropic", max_anisotropy=m)
        cases.append(("anisotropic 512² probes (`max_anisotropy`)", m, *row))
    if not quick:
        for levels in (1, 2, 3, 4, 5):
            cases.append(("align_images 256² pyramid levels (`levels`)", levels, *_align_row(levels=levels)))
        for robust in (None, "cauchy"):
            cases.append(("fit_homography 200 points, robust start (`robust`)", robust, *_fit_row(robust)))
    return cases


def unrolling_table(quick: bool) -> None:
    print("What unrolls — the same program compiled at several values of the count it unrolls:\n")
    print("| program | count | trace + lower + XLA compile (s) | jaxpr equations | HLO instructions |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for what, count, function, args, kwargs in unrolling_cases(quick):
        r = staged_build(function, args, kwargs)
        seconds = r["trace"] + r["lower"] + r["compile"]
        print(f"| {what} | {count} | {seconds:.2f} | {r['equations']} | {r['hlo']} |", flush=True)
    print()


def function_cases():
    """(name, function, arguments) of the per-function table: small shapes, float32."""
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
    loss = jax.grad(lambda h, image: jnp.sum(jaxtex.warp_backward(image, h, (64, 96))))
    push = functools.partial(jaxtex.warp_forward, out_shape=(64, 96), splat="bilinear")
    lookup = functools.partial(jaxtex.sample_mipmap, filter="trilinear")
    render = functools.partial(jaxtex.render, shape=(32, 48))
    return rows + [
        ("warp_backward bilinear supersample 4", warp(supersample=4), (image, H)),
        ("warp_forward bilinear", push, (image, H)),
        ("build_mipmap 64x96", jaxtex.build_mipmap, (image,)),
        ("sample_mipmap trilinear (256)", lookup, (mipmap, uv, J)),
        ("render 32x48 (textured sphere, 1 light)", render, (scene,)),
        ("grad of warp_backward bilinear w.r.t. H", loss, (H, image)),
    ]


FUNCTIONS_QUICK = ("quad_to_quad", "warp_backward bilinear 64x96", "warp_backward trilinear 64x96")


def function_table(quick: bool) -> None:
    print("Per function, small shapes — trace + compile under `jax.jit`, and the first call outside any jit "
          "(which, for the functions that compile themselves, is about one compile):\n")  # fmt: skip
    print("| function (shape, options) | trace + compile under `jax.jit` (s) | first call outside jit (s) |")
    print("| --- | ---: | ---: |")
    for name, fn, args in function_cases():
        if quick and name not in FUNCTIONS_QUICK:
            continue
        r = staged_build(fn, args, {})
        jax.clear_caches()
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        compiled = r["trace"] + r["lower"] + r["compile"]
        print(f"| {name} | {compiled:.2f} | {time.perf_counter() - start:.2f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help=f"budget rows {', '.join(QUICK)} only, and less")
    parser.add_argument("--row", choices=list(ROWS), help="measure one budget row in this process (JSON)")
    args = parser.parse_args()
    if args.row is not None:
        print(json.dumps(measure_row(args.row)))
        return
    jax.config.update("jax_enable_compilation_cache", False)
    load = common.load_text(os.getloadavg())
    print(f"{os.cpu_count()} cores, load average at start {load}; one process a budget row\n")
    results = _run_rows([n for n in BUDGETS if not args.quick or n in QUICK])
    budget_table(results)
    stages_table(results)
    unrolling_table(args.quick)
    function_table(args.quick)


if __name__ == "__main__":
    main()
