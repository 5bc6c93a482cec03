"""Cost of the anti-aliasing filters against bilinear on the pixels of `accuracy.py`'s scenes, one process.

    .venv/bin/python benchmarks/aa_cost.py [--quick] [--repeats 7] [--only trilinear,...] [--gradients]
                                           [--against REV] [--one-core]

A short companion to `accuracy.py` (which also computes references and
errors, and takes minutes): the cost of each filter only, on the scenes of
`common.scenes()`. Each row is one
`jax.jit`-compiled `warp_backward` of the whole scene (float32), compiled
once, then timed by `common.time_calls`: interleaved rounds of k
back-to-back calls (k = ⌈20 ms / one call⌉); the table gives the median CPU time (process user
+ system) per call over the rounds, and its ratio to bilinear's in the same
run, for a MIP filter twice: with the pyramid built inside the call (the
default of `warp_backward`) and with it given (`mipmap=`, built once
outside, as a renderer keeps a texture's MIP chain), which is the filter's
own cost. Wall-time ratios are printed for the built case. `--quick`: the
first scene, bilinear, trilinear and anisotropic, 2 rounds (a smoke run).
`--against REV` also times jaxtex at git revision REV in the same rounds
(`common.export_revision`): a before/after comparison is only worth its
ratio when both sides are timed in one process.

A last table times a grazing case where pixels' footprints differ most:
the checkerboard plane of scene (a) to the horizon in a small 96×192
output (one block of pixels; footprints from under 1 to about 25×600
texels), anisotropic ×16 against bilinear with 8×8 supersampling, whose
ratio issue 19 bounds by ½ (`GRAZING_ROWS`).

`--one-core` runs XLA single-threaded on one pinned core (set before jax
is imported): on this shared 2-core machine the two-thread ratios moved by
±25 % between runs even for identical code, the one-core ones by a few %.
"""

import argparse
import functools
import importlib
import os
import sys
import tempfile
from pathlib import Path

# Before jax is imported (by `common`, below): XLA reads its flags once.
if "--one-core" in sys.argv:
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    )
    os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})

import common
import jax
import jax.numpy as jnp

PYRAMID_FILTERS = ("nearest_mipmap", "trilinear", "anisotropic", "ewa")

ROWS = [
    ("bilinear", {"filter": "bilinear"}),
    ("nearest_mipmap", {"filter": "nearest_mipmap"}),
    ("trilinear", {"filter": "trilinear"}),
    ("anisotropic ×8", {"filter": "anisotropic", "max_anisotropy": 8}),
    ("anisotropic ×8, singular axes", {"filter": "anisotropic", "max_anisotropy": 8, "axes": "singular"}),
    ("ewa ×8", {"filter": "ewa", "max_anisotropy": 8}),
    ("bilinear ss 2×2", {"filter": "bilinear", "supersample": 2}),
    ("trilinear ss 2×2", {"filter": "trilinear", "supersample": 2}),
]

# The grazing case: scene (a)'s plane in a small output.
GRAZING_SHAPE = (96, 192)
GRAZING_ROWS = [
    ("bilinear", {"filter": "bilinear"}),
    ("bilinear ss 8×8", {"filter": "bilinear", "supersample": 8}),
    ("anisotropic ×8", {"filter": "anisotropic", "max_anisotropy": 8}),
    ("anisotropic ×16", {"filter": "anisotropic", "max_anisotropy": 16}),
]


def _cases(module, scene, rows, texture, H, gradients):
    """(label, pyramid) → (jitted warp of the scene by `module`, its arguments).

    With `gradients`, pyramid "gradient": ∂/∂(texture, H) of Σ warp², the
    pyramid built in the call (so its gradient is included).
    """
    mipmap = module.build_mipmap(texture)
    warp = functools.partial(module.warp_backward, out_shape=scene["out_shape"], wrap=scene["wrap"])
    cases = {}
    for label, options in rows:
        cases[label, "built"] = (jax.jit(functools.partial(warp, **options)), (texture, H))
        if gradients:
            loss = lambda t, H, options=options: jnp.sum(warp(t, H, **options) ** 2)  # noqa: E731
            cases[label, "gradient"] = (jax.jit(jax.grad(loss, (0, 1))), (texture, H))
        if options["filter"] in PYRAMID_FILTERS:
            # The texture is only the pyramid's shape and dtype check here.
            given = jax.jit(lambda m, H, options=options: warp(texture, H, mipmap=m, **options))
            cases[label, "given"] = (given, (mipmap, H))
    return cases


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="one scene, three filters, 2 rounds")
    parser.add_argument("--repeats", type=int, default=None, help="timed rounds (default 7; 2 with --quick)")
    parser.add_argument("--only", default="", help="comma-separated labels to time (bilinear always)")
    parser.add_argument("--gradients", action="store_true", help="also time ∂/∂(texture, H) of Σ warp²")
    parser.add_argument(
        "--against", metavar="REV", help="also time jaxtex at git revision REV, in the same rounds"
    )
    parser.add_argument("--one-core", action="store_true", help="XLA single-threaded on one pinned core")
    args = parser.parse_args()
    if args.repeats is None:
        args.repeats = 2 if args.quick else 7
    only = args.only.split(",") if args.only else ["trilinear", "anisotropic ×8"] if args.quick else []
    rows = [r for r in ROWS if not only or r[0] == "bilinear" or r[0] in only]
    versions = {"now": common.jaxtex}
    if args.against:
        tmp = tempfile.TemporaryDirectory()  # removed at exit, after the module's last use
        name = common.export_revision(args.against, Path(tmp.name))
        sys.path.insert(0, tmp.name)
        versions[args.against] = importlib.import_module(name)
    cores = "one pinned core, XLA single-threaded" if args.one_core else f"{os.cpu_count()} cores"
    load = common.load_text(os.getloadavg())
    print(
        f"{cores}; {args.repeats} interleaved rounds, medians of CPU time per call; load at start {load}. "
        "*Pyramid built*: `warp_backward` builds the MIP chain in the call (its default); *given*: "
        "`mipmap=` built once outside (as a renderer keeps a texture's chain), the filter's own cost."
    )
    for scene in common.scenes()[: 1 if args.quick else None]:
        texture = jnp.asarray(scene["texture"], jnp.float32)
        H = jnp.asarray(scene["H"], jnp.float32)
        cases = {}
        for version, module in versions.items():
            for key, case in _cases(module, scene, rows, texture, H, args.gradients).items():
                cases[(version,) + key] = case
        times = common.time_calls({key: common.ready(f, *a) for key, (f, a) in cases.items()}, args.repeats)
        w_bil, c_bil = times["now", "bilinear", "built"].wall, times["now", "bilinear", "built"].cpu
        print(f"\n### {scene['title']} ({scene['out_shape'][0]}×{scene['out_shape'][1]})\n")
        print(
            "| filter | CPU ms, pyramid built | × bilinear | CPU ms, pyramid given | × bilinear "
            "| wall × bilinear, built | compile s |"
        )
        print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
        for label, _ in rows:
            w, c, compile_s = (getattr(times["now", label, "built"], k) for k in ("wall", "cpu", "first"))
            cells = [f"{c * 1e3:.2f}", f"{c / c_bil:.2f}"]
            if ("now", label, "given") in times:
                g = times["now", label, "given"].cpu
                cells += [f"{g * 1e3:.2f}", f"**{g / c_bil:.2f}**"]
            else:
                cells += ["", ""]
            cells += [f"{w / w_bil:.2f}", f"{compile_s:.1f}"]
            print(f"| {label} | " + " | ".join(cells) + " |", flush=True)
        if args.gradients:
            g_bil = times["now", "bilinear", "gradient"].cpu
            print("\n∂/∂(texture, H) of Σ warp², pyramid built in the call:")
            print("| filter | CPU ms | × its forward | × bilinear's gradient |")
            print("| --- | ---: | ---: | ---: |")
            for label, _ in rows:
                g = times["now", label, "gradient"].cpu
                forward = times["now", label, "built"].cpu
                print(f"| {label} | {g * 1e3:.2f} | {g / forward:.2f} | {g / g_bil:.2f} |")
        if args.against:
            print(f"\nCPU ms at {args.against} and now, same rounds:")
            print(f"| filter | pyramid | {args.against} | now | now / {args.against} |")
            print("| --- | --- | ---: | ---: | ---: |")
            for _, label, pyramid in (key for key in times if key[0] == "now"):
                old, new = times[args.against, label, pyramid].cpu, times["now", label, pyramid].cpu
                print(f"| {label} | {pyramid} | {old * 1e3:.2f} | {new * 1e3:.2f} | {new / old:.2f} |")
    _grazing(versions, args.repeats)
    print("\nload at end " + ", ".join(f"{x:.1f}" for x in os.getloadavg()))


def _grazing(versions, repeats):
    """The grazing table: scene (a)'s plane to the horizon in a 96×192 output, × bilinear ss 8×8."""
    scene = {"out_shape": GRAZING_SHAPE, "wrap": "repeat"}
    texture = jnp.asarray(common.checkerboard(), jnp.float32)
    H = jnp.asarray(common.ground_plane_homography(GRAZING_SHAPE), jnp.float32)
    cases = {}
    for version, module in versions.items():
        for key, case in _cases(module, scene, GRAZING_ROWS, texture, H, False).items():
            cases[(version,) + key] = case
    times = common.time_calls({key: common.ready(f, *a) for key, (f, a) in cases.items()}, repeats)
    print(f"\n### (c) grazing: scene (a)'s plane in a {GRAZING_SHAPE[0]}×{GRAZING_SHAPE[1]} output\n")
    labels = [f"{v}, CPU ms" for v in versions] + [f"{v}, × ss 8×8" for v in versions]
    print("| filter | pyramid | " + " | ".join(labels) + " |")
    print("| --- | --- |" + " ---: |" * len(labels))
    for _, label, pyramid in (key for key in times if key[0] == "now"):
        cells = [f"{times[v, label, pyramid].cpu * 1e3:.2f}" for v in versions]
        # Each version against its own supersampling, timed in the same rounds.
        ss = {v: times[v, "bilinear ss 8×8", "built"].cpu for v in versions}
        cells += [f"**{times[v, label, pyramid].cpu / ss[v]:.2f}**" for v in versions]
        print(f"| {label} | {pyramid} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
