"""What anti-aliasing accuracy costs in time: every filter of jaxtex against a dense reference.

Run from the repository root:

    .venv/bin/python benchmarks/accuracy.py

It writes `benchmarks/accuracy.md` (one table per scene, and the facts the
numbers establish) and `benchmarks/accuracy.png` (error against time,
log-log, one labelled point per filter).

Timing
------
A plain script with its own timing, not a pytest-benchmark file. Every
configuration is one `jax.jit`-compiled call (`warp_backward` of the whole
scene, float32, x64 off — the way a user calls it). Each is called once to
compile (not timed) and once more to size its inner loop: a round calls it
k times back to back, k = ⌈20 ms / its time⌉ (so a 0.6 ms bilinear warp is
averaged over ~30 calls, an EWA warp of seconds is called once), each call
ended by `jax.block_until_ready`, and records the mean wall time
(`time.perf_counter`) and CPU time (`time.process_time`: user + system
time of the process, all XLA threads). Rounds are interleaved (round r
times every configuration of the scene once), so a change of machine load
during the run hits all filters alike; the table gives the medians over
`--repeats` rounds (default 5). Time per megapixel is the call's time over
the whole output's pixel count. On a machine shared with other jobs the
wall time of a call stretches with their load while its CPU time hardly
changes, so the plot and the stated facts use CPU time, and the table
gives both.

Scenes
------
(a) `checker`: a 512×512 one-channel checkerboard of 8-texel squares (0 and
    1) on a ground plane seen by a pinhole camera towards the horizon, in a
    256×384 (height × width) output. The horizon is row 8 (above it the
    preimage has w ≤ 0); the texture's far edge lands on row 14, its near
    edge on the bottom row: scored rows near the far edge are minified up
    to ~75 texels per pixel along v and ~8 along u (anisotropy ~10), the
    middle rows are about 1:1, the bottom rows magnified up to ~20× along
    v. The
    texture repeats (`wrap="repeat"`), so the plane continues past the tile
    up to the horizon; only pixels on the tile are scored.
(b) `astronaut`: `skimage.data.astronaut()` (512×512×3, float32 in [0, 1])
    through a strong perspective tilt and a slight rotation onto a
    quadrilateral in a 192×256 output (`jaxtex.quad_to_quad`), minified
    2–15 texels per pixel, footprint axis ratio up to ~3.5 (median ~1.9),
    black border (`wrap="border"`).

Reference and what is scored
----------------------------
The reference value of an output pixel is the mean of the bilinear
reconstruction of the level-0 texture over the pixel's preimage — the box
filter over the pixel's unit square pulled back through H⁻¹ — computed as

    jaxtex.warp_backward(texture, H, out_shape, filter="bilinear",
                         supersample=N, wrap="border", return_mask=True)

inside `jax.enable_x64(True)` with texture and H in float64: the mean of
N×N sub-samples at pixel offsets ((k + ½)/N − ½, k = 0..N−1), one pass
over the output per sub-sample. N = 64 for the checkerboard, 32 for the
astronaut (sub-sample spacing ≤ 1.4 texels where the footprint is
largest). The reference is also computed at N/2; the RMSE between the two
is reported as a bound on the reference's own error.

Scored pixels: those whose reference coverage mask is 1 (to 1e-9): every
one of the N² sub-samples is in front of the horizon (w > 0) and all four
of its bilinear taps lie inside the texture — the pixels whose preimage is
bounded and lies wholly on the texture. The reference uses
`wrap="border"` whatever the scene's wrap: on scored pixels the wrap plays
no part in the values, and only "border"'s coverage counts texels inside
the texture (the coverage of the periodic wraps is computed after the
coordinates are wrapped into the texture). RMSE is over the scored pixels
and all channels; PSNR = 20 log10(1 / RMSE) (values in [0, 1]). "RMSE
minified" is over the scored pixels whose footprint's larger singular
value (texels per pixel at the pixel centre, `jaxtex.homography_jacobian`)
exceeds 1.
"""

import argparse
import hashlib
import math
import os
import subprocess
import time
from pathlib import Path

import common
import jax
import jax.numpy as jnp
import numpy as np
from common import cpu_model, scenes

import jaxtex

HERE = Path(__file__).resolve().parent
TEXTURE = common.SCENE_TEXTURE
MASK_TOL = 1e-9

# (label, warp_backward options), in the table's order.
FILTERS = [
    ("nearest", {"filter": "nearest"}),
    ("bilinear", {"filter": "bilinear"}),
    ("bicubic", {"filter": "bicubic"}),
    ("nearest_mipmap", {"filter": "nearest_mipmap"}),
    ("trilinear", {"filter": "trilinear"}),
    ("anisotropic ×2", {"filter": "anisotropic", "max_anisotropy": 2}),
    ("anisotropic ×4", {"filter": "anisotropic", "max_anisotropy": 4}),
    ("anisotropic ×8", {"filter": "anisotropic", "max_anisotropy": 8}),
    ("anisotropic ×8, singular axes", {"filter": "anisotropic", "max_anisotropy": 8, "axes": "singular"}),
    ("anisotropic ×16", {"filter": "anisotropic", "max_anisotropy": 16}),
    ("ewa ×8", {"filter": "ewa", "max_anisotropy": 8}),
    ("ewa ×16", {"filter": "ewa", "max_anisotropy": 16}),
    ("bilinear ss 2×2", {"filter": "bilinear", "supersample": 2}),
    ("bilinear ss 4×4", {"filter": "bilinear", "supersample": 4}),
    ("bilinear ss 8×8", {"filter": "bilinear", "supersample": 8}),
]
MIP = ("nearest_mipmap", "trilinear", "anisotropic", "ewa")
# Also timed with the pyramid built outside the call (`mipmap=`); EWA is
# left out to keep the run short (the pyramid is < 1 % of its time).
PREBUILT = ("nearest_mipmap", "trilinear", "anisotropic")
# Lookup-only timings: `sample_mipmap` on precomputed uv and footprints of
# the same pixels, no warp machinery around it (EWA left out: seconds per
# call, and its warp is already all lookup).
LOOKUPS = [
    ("bilinear", {"filter": "bilinear"}),
    ("nearest_mipmap", {"filter": "nearest_mipmap"}),
    ("trilinear", {"filter": "trilinear"}),
    ("anisotropic ×8", {"filter": "anisotropic", "max_anisotropy": 8}),
]
# EWA's Gaussian on pbrt's ellipse (semi-axes = the footprint's columns)
# is wider than the reference's one-pixel box; these footprint scales
# show how much of its error that width is (accuracy only, not timed).
EWA_SCALES = (0.5, 0.7)


# ---------------------------------------------------------------- reference


def reference(scene, n):
    """Float64 box-filtered preimage of the level-0 bilinear reconstruction, by n×n supersampling."""
    with jax.enable_x64(True):
        texture = jnp.asarray(scene["texture"], jnp.float64)
        H = jnp.asarray(scene["H"], jnp.float64)
        value, mask = jaxtex.warp_backward(
            texture,
            H,
            scene["out_shape"],
            filter="bilinear",
            supersample=n,
            wrap="border",
            return_mask=True,
        )
        value, mask = jax.block_until_ready((value, mask))
        return np.asarray(value), np.asarray(mask)


def pixel_footprints(scene, dtype):
    """uv and the footprint J (uv per pixel) of every pixel centre, and σ₁ ≥ σ₂ in texels per pixel."""
    h, w = scene["out_shape"]
    th, tw = scene["texture"].shape[:2]
    ys, xs = np.mgrid[0:h, 0:w]
    pts = jnp.asarray(np.stack([xs, ys], -1).reshape(-1, 2), dtype)
    src_from_dst = jaxtex.invert_homography(jnp.asarray(scene["H"], dtype))
    q = jaxtex.apply_homography(src_from_dst, pts)
    uv = jaxtex.pixel_to_uv(q, (th, tw))
    J = jaxtex.homography_jacobian(src_from_dst, pts) * jnp.asarray([[1 / tw], [1 / th]], dtype)
    texels = np.asarray(J, np.float64) * np.array([[tw], [th]])
    s = np.linalg.svd(texels, compute_uv=False).reshape(h, w, 2)
    return uv, J, s[..., 0], s[..., 1]


# ---------------------------------------------------------------- timing


def warp_fn(scene, options, *, prebuilt):
    out_shape, wrap = scene["out_shape"], scene["wrap"]
    if prebuilt:
        return jax.jit(
            lambda tex, H, mm: jaxtex.warp_backward(tex, H, out_shape, wrap=wrap, mipmap=mm, **options)
        )
    return jax.jit(lambda tex, H: jaxtex.warp_backward(tex, H, out_shape, wrap=wrap, **options))


def time_all(calls, repeats):
    """`common.time_calls` of `{key: (jitted fn, args)}`: `{key: (wall s, CPU s, first-call s)}`.

    See the module docstring; the first call is the compilation.
    """
    times = common.time_calls({key: common.ready(fn, *args) for key, (fn, args) in calls.items()}, repeats)
    return {key: (t.wall, t.cpu, t.first) for key, t in times.items()}


# ---------------------------------------------------------------- report


def jaxtex_revision():
    """The git commit, whether jaxtex/ differs from it, and a hash of the jaxtex sources now on disk."""
    root = HERE.parent
    package = Path(jaxtex.__file__).resolve().parent
    digest = hashlib.sha256(b"".join(f.read_bytes() for f in sorted(package.glob("*.py")))).hexdigest()[:12]
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "jaxtex"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return f"unknown revision, sources sha256 {digest}"
    return (
        f"commit {rev}"
        + (" with uncommitted changes in jaxtex/" if dirty else "")
        + f", sources sha256 {digest}"
    )


POINTER = (
    "The cost of each filter against bilinear on these scenes, rerun with every benchmark: "
    "[`RESULTS.md`](RESULTS.md), section \"Anti-aliasing cost\" (`benchmarks/aa_cost.py`)."
)

# Taken when the script starts, i.e. for the code that was imported.
REVISION = jaxtex_revision()


def psnr(rmse):
    return math.inf if rmse == 0 else 20 * math.log10(1.0 / rmse)


def ratio_text(x):
    return f"{x:.2f}" if x < 10 else f"{x:.1f}" if x < 100 else f"{x:.0f}"


def taps(options):
    """Texel reads per output pixel that the code evaluates at most (static bound; masked ones included)."""
    f = options["filter"]
    n = options.get("supersample", 1)
    a = options.get("max_anisotropy", 16)
    per = {
        "nearest": 1,
        "bilinear": 4,
        "bicubic": 16,
        "nearest_mipmap": 4,
        "trilinear": 8,
        "anisotropic": 8 * a,
        "ewa": jaxtex.ewa_tap_count(a) + 4,
    }[f]
    return f"{n * n}×{per}" if n > 1 else str(per)


def table(rows):
    lines = [
        (
            "| filter | taps / px | RMSE | PSNR (dB) | RMSE minified | wall ms / Mpx | × bilinear, wall "
            "| CPU ms / Mpx | × bilinear, CPU | × bilinear, CPU, `mipmap=` given |"
        ),
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        pre = ratio_text(r["ratio_pre"]) if r["cpu_pre"] is not None else "—"
        lines.append(
            f"| {r['label']} | {r['taps']} | {r['rmse']:.4f} | {r['psnr']:.2f} | {r['rmse_min']:.4f} | "
            f"{r['ms']:.1f} | {ratio_text(r['ratio'])} | {r['cpu']:.1f} | {ratio_text(r['ratio_cpu'])} "
            f"| {pre} |"
        )
    return "\n".join(lines)


def pareto(rows):
    def dominates(o, r):
        return (
            o["cpu"] <= r["cpu"] and o["rmse"] <= r["rmse"] and (o["cpu"] < r["cpu"] or o["rmse"] < r["rmse"])
        )

    return sorted((r for r in rows if not any(dominates(o, r) for o in rows)), key=lambda r: r["cpu"])


def facts(rows, extra):
    """The statements the numbers support; times are CPU times unless they say "wall"."""
    by = {r["label"]: r for r in rows}
    ss8, bil = by["bilinear ss 8×8"], by["bilinear"]

    def frac(r):
        return f"{r['cpu'] / ss8['cpu']:.1%} of its CPU time, {r['ms'] / ss8['ms']:.1%} of its wall time"

    out = []
    beat = sorted((r for r in rows if r["rmse"] < ss8["rmse"] and r is not ss8), key=lambda r: r["cpu"])
    if beat:
        out.append(
            f"- More accurate than 8×8 supersampling (RMSE {ss8['rmse']:.4f}): "
            + "; ".join(f"**{r['label']}** (RMSE {r['rmse']:.4f}, {frac(r)})" for r in beat)
            + "."
        )
    else:
        out.append(f"- **No filter is more accurate than 8×8 supersampling** (RMSE {ss8['rmse']:.4f}).")
    for factor in (1.5, 2.0, 3.0, 5.0):
        near = sorted(
            (r for r in rows if r not in beat and r is not ss8 and r["rmse"] <= factor * ss8["rmse"]),
            key=lambda r: r["cpu"],
        )
        if near:
            out.append(
                f"- Within {factor:g}× its RMSE: "
                + "; ".join(f"{r['label']} (RMSE {r['rmse']:.4f}, {frac(r)})" for r in near)
                + "."
            )
            break

    def verdict(ratio, target):
        return "meets it" if ratio <= target else "misses it"

    for name, target in (("trilinear", 2), ("anisotropic ×8", 10)):
        r = by[name]
        out.append(
            f"- Target {name} ≤ {target}× bilinear: **{r['ratio_cpu']:.1f}×** in CPU time "
            f"({verdict(r['ratio_cpu'], target)}), {r['ratio']:.1f}× in wall time, {r['ratio_pre']:.1f}× "
            "in CPU "
            f"time with `mipmap=` given ({verdict(r['ratio_pre'], target)})."
        )
    for a in (16, 8):
        r = by[f"ewa ×{a}"]
        out.append(
            f"- EWA, max_anisotropy {a}: static bound `ewa_tap_count({a})` = {jaxtex.ewa_tap_count(a)} "
            "texel taps per lookup at most (scan lines that no pixel of a block needs are skipped; +4: the "
            f"bilinear it blends to under magnification); **{r['ratio_cpu']:.0f}× bilinear** in CPU time "
            f"({r['ratio']:.0f}× wall)."
        )
    lk = extra["lookups"]
    out.append(
        "- Lookup only (`sample_mipmap` on precomputed uv and J of the same pixels, no warp around it), "
        "CPU ms/Mpx and × its bilinear: "
        + "; ".join(f"{label} {ms:.1f} ({ms / lk['bilinear']:.1f}×)" for label, ms in lk.items())
        + f" — against {bil['cpu']:.1f} for the fused bilinear warp."
    )
    out.append(
        f"- Building the pyramid (`build_mipmap`, jitted): {extra['pyramid_cpu_ms']:.1f} ms CPU per call "
        f"({extra['pyramid_cpu_ms'] / extra['mpx']:.0f} ms/Mpx of this output), included in every MIP row "
        "except the last column."
    )
    out.append(
        "- EWA ×16 with its footprint scaled (`sample_mipmap` at pixel centres, J·s): "
        + "; ".join(f"s = {s:g}: RMSE {e:.4f}" for s, e in extra["ewa_scaled"])
        + f"; s = 1 (as shipped): "
        f"{by['ewa ×16']['rmse']:.4f}."
    )
    front = pareto(rows)
    out.append(
        "- Pareto front in CPU time (no other row both faster and more accurate), fastest first: "
        + " → ".join(f"{r['label']} ({r['rmse']:.4f}, {r['cpu']:.0f} ms/Mpx)" for r in front)
        + "."
    )
    out.append(
        "- Bilinear is `warp_backward`'s fused single-pass path; every MIP filter and every supersampled "
        "row runs in blocks of rows (`jax.lax.map`), each block one vectorized pass per sub-sample."
    )
    bad = [f"{r['label']} ({r['nonfinite']} values)" for r in rows if r["nonfinite"]]
    out.append(
        "- Non-finite values in any output (all pixels, scored or not): " + (", ".join(bad) or "none") + "."
    )
    return "\n".join(out)


def plot(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {
        "nearest": "tab:gray",
        "bilinear": "tab:blue",
        "bicubic": "tab:cyan",
        "nearest_mipmap": "tab:olive",
        "trilinear": "tab:green",
        "anisotropic": "tab:orange",
        "ewa": "tab:red",
        "ss": "tab:purple",
    }
    fig, axes = plt.subplots(1, len(results), figsize=(7.5 * len(results), 6))
    axes = np.atleast_1d(axes)
    for ax, (scene, rows, ref_info, _) in zip(axes, results):
        for r in rows:
            key = "ss" if "supersample" in r["options"] else r["options"]["filter"]
            ax.loglog(r["cpu"], r["rmse"], "o", color=colours[key], ms=7)
        for family, colour in (("bilinear", "tab:purple"), ("anisotropic", "tab:orange")):
            line = [r for r in rows if r["options"]["filter"] == family and r["options"].get("axes") is None]
            line.sort(
                key=lambda r: (r["options"].get("supersample", 1), r["options"].get("max_anisotropy", 0))
            )
            ax.loglog([r["cpu"] for r in line], [r["rmse"] for r in line], ":", color=colour, lw=1)
        ax.axhline(ref_info["rmse_half"], color="k", ls="--", lw=0.8)
        ax.text(
            0.02,
            ref_info["rmse_half"],
            f" reference: N={ref_info['n']} vs N={ref_info['n'] // 2}",
            transform=ax.get_yaxis_transform(),
            va="bottom",
            fontsize=7,
        )
        ax.autoscale_view()
        ax.set_xlim(ax.get_xlim()[0], ax.get_xlim()[1] * 3)  # room for the rightmost labels
        ax.set_xlabel("CPU time per output megapixel, ms (process user+sys, median; pyramid built per call)")
        ax.set_ylabel("RMSE against the box-filtered reference, scored pixels")
        ax.set_title(
            f"{scene['title']}\n{scene['out_shape'][0]}×{scene['out_shape'][1]} output, "
            f"{ref_info['scored']} scored pixels",
            fontsize=10,
        )
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("jaxtex anti-aliasing: error against time (benchmarks/accuracy.py)", fontsize=11)
    fig.tight_layout()
    # Labels, placed once the layout is final: right of the point, at the
    # first vertical offset whose box (estimated from the text length, in
    # display pixels) overlaps no label placed before.
    px_per_pt = fig.dpi / 72
    height, char = 8 * 1.3 * px_per_pt, 8 * 0.65 * px_per_pt
    offsets = [3.0] + [3.0 + sign * 10 * k for k in range(1, 12) for sign in (-1, 1)]
    for ax, (_scene, rows, _ref_info, _) in zip(axes, results):
        boxes = []
        for r in sorted(rows, key=lambda r: (r["cpu"], -r["rmse"])):
            x, y = ax.transData.transform((r["cpu"], r["rmse"]))
            for dy in offsets:
                box = (
                    x + 6 * px_per_pt,
                    y + dy * px_per_pt,
                    x + 6 * px_per_pt + char * len(r["label"]),
                    y + dy * px_per_pt + height,
                )
                if not any(
                    box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3] for b in boxes
                ):
                    break
            boxes.append(box)
            ax.annotate(
                r["label"],
                (r["cpu"], r["rmse"]),
                textcoords="offset points",
                xytext=(6, dy),
                fontsize=8,
                arrowprops={"arrowstyle": "-", "lw": 0.4, "color": "0.6"} if abs(dy - 3) > 5 else None,
            )
    fig.savefig(path, dpi=fig.dpi)
    plt.close(fig)


# ---------------------------------------------------------------- main


def run_scene(scene, repeats):
    h, w = scene["out_shape"]
    mpx = h * w / 1e6
    n = scene["ref_n"]
    t0 = time.perf_counter()
    ref, mask = reference(scene, n)
    ref_half, _ = reference(scene, n // 2)
    t_ref = time.perf_counter() - t0
    scored = mask >= 1 - MASK_TOL
    with jax.enable_x64(True):
        _, _, s1, s2 = pixel_footprints(scene, jnp.float64)
    minified = scored & (s1 > 1)
    ref_info = {
        "n": n,
        "scored": int(scored.sum()),
        "minified": int(minified.sum()),
        "seconds": t_ref,
        "rmse_half": float(np.sqrt(np.mean((ref_half[scored] - ref[scored]) ** 2))),
        "sigma_min": float(s1[scored].min()),
        "sigma_max": float(s1[scored].max()),
        "aniso_max": float((s1 / np.maximum(s2, 1e-300))[scored].max()),
    }
    print(
        f"[{scene['name']}] reference N={n} (+N={n // 2}) in {t_ref:.1f} s; scored {ref_info['scored']} of "
        f"{h * w} px ({ref_info['minified']} minified), footprint {ref_info['sigma_min']:.2f}–"
        f"{ref_info['sigma_max']:.1f} texels/px, axis ratio ≤ {ref_info['aniso_max']:.1f}; "
        f"N/2 vs N RMSE {ref_info['rmse_half']:.1e}",
        flush=True,
    )

    def rmse_of(out, where):
        return float(np.sqrt(np.mean((np.asarray(out, np.float64).reshape(ref.shape) - ref)[where] ** 2)))

    texture = jnp.asarray(scene["texture"], jnp.float32)
    H = jnp.asarray(scene["H"], jnp.float32)
    mipmap = jax.jit(jaxtex.build_mipmap)(texture)
    calls, outputs = {}, {}
    for label, options in FILTERS:
        fn = warp_fn(scene, options, prebuilt=False)
        outputs[label] = np.asarray(jax.block_until_ready(fn(texture, H)))
        calls[("warp", label)] = (fn, (texture, H))
        if options["filter"] in PREBUILT:
            calls[("prebuilt", label)] = (warp_fn(scene, options, prebuilt=True), (texture, H, mipmap))
    uv, J, _, _ = pixel_footprints(scene, jnp.float32)
    for label, options in LOOKUPS:
        fn = jax.jit(
            lambda mm, uv, J, options=options: jaxtex.sample_mipmap(mm, uv, J, wrap=scene["wrap"], **options)
        )
        calls[("lookup", label)] = (fn, (mipmap, uv, J))
    calls[("pyramid", "")] = (jax.jit(jaxtex.build_mipmap), (texture,))
    medians = time_all(calls, repeats)

    ewa = jax.jit(lambda mm, uv, J: jaxtex.sample_mipmap(mm, uv, J, filter="ewa", wrap=scene["wrap"]))
    extra = {
        "mpx": mpx,
        "pyramid_cpu_ms": medians[("pyramid", "")][1] * 1e3,
        "lookups": {label: medians[("lookup", label)][1] * 1e3 / mpx for label, _ in LOOKUPS},
        "ewa_scaled": [(s, rmse_of(ewa(mipmap, uv, J * s), scored)) for s in EWA_SCALES],
    }

    rows = []
    for label, options in FILTERS:
        out = outputs[label]
        rmse = rmse_of(out, scored)
        wall, cpu = (t * 1e3 / mpx for t in medians[("warp", label)][:2])
        cpu_pre = medians[("prebuilt", label)][1] * 1e3 / mpx if ("prebuilt", label) in medians else None
        rows.append(
            {
                "label": label,
                "options": options,
                "rmse": rmse,
                "psnr": psnr(rmse),
                "rmse_min": rmse_of(out, minified),
                "ms": wall,
                "cpu": cpu,
                "cpu_pre": cpu_pre,
                "taps": taps(options),
                "nonfinite": int((~np.isfinite(out)).sum()),
            }
        )
    bil = next(r for r in rows if r["label"] == "bilinear")
    for r in rows:
        r["ratio"] = r["ms"] / bil["ms"]
        r["ratio_cpu"] = r["cpu"] / bil["cpu"]
        r["ratio_pre"] = (r["cpu_pre"] if r["cpu_pre"] is not None else r["cpu"]) / bil["cpu"]
        print(
            f"  {r['label']:30s} RMSE {r['rmse']:.4f}  PSNR {r['psnr']:6.2f}  minified {r['rmse_min']:.4f}  "
            f"wall {r['ms']:9.1f} ms/Mpx ×{r['ratio']:7.2f}  CPU {r['cpu']:9.1f} ms/Mpx "
            f"×{r['ratio_cpu']:7.2f}"
            + (f"  (mipmap given ×{r['ratio_pre']:.2f})" if r["cpu_pre"] is not None else ""),
            flush=True,
        )
    print(
        f"  lookups CPU ms/Mpx {extra['lookups']}; pyramid {extra['pyramid_cpu_ms']:.1f} ms CPU; "
        f"ewa scaled {extra['ewa_scaled']}",
        flush=True,
    )
    return scene, rows, ref_info, extra


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed rounds per configuration (≥ 5; median)")
    parser.add_argument("--out", type=Path, default=HERE, help="folder for accuracy.md and accuracy.png")
    args = parser.parse_args()
    if args.repeats < 5:
        parser.error("--repeats must be at least 5")
    started = time.perf_counter()
    results = [run_scene(scene, args.repeats) for scene in scenes()]
    png = args.out / "accuracy.png"
    plot(results, png)
    elapsed = time.perf_counter() - started
    cpu_total = time.process_time()
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())

    md = [
        "# Anti-aliasing: accuracy vs time",
        "",
        (
            f"Written by `.venv/bin/python benchmarks/accuracy.py` (jaxtex {REVISION} at the start of the "
            "run; "
            "the script's docstring "
            f"describes the scenes, the reference and the timing). Machine: {cpu_model()}, "
            f"{os.cpu_count()} cores, "
            f"CPU only ({jax.devices()[0].platform}); jax {jax.__version__}. Float32 timings; each number "
            "is the median "
            f"over {args.repeats} interleaved rounds after a compiling warm-up call; whole run "
            f"{elapsed:.0f} s "
            f"({cpu_total:.0f} s of CPU). The machine was shared with other jobs (load average {load}), so "
            "wall times "
            "are noisy: compare ratios within one table (same run, same pixels), and prefer the CPU-time "
            "columns "
            "(the process's user + system time over all its threads), which another job's load hardly "
            "changes."
        ),
        "",
        (
            "**Reference**: each output pixel's box-filtered preimage of the level-0 bilinear "
            "reconstruction, "
            '`warp_backward(filter="bilinear", supersample=N, wrap="border")` in float64 (N×N sub-samples '
            'per '
            "pixel). **Scored**: the pixels whose reference coverage is 1 — all N² sub-samples in front of "
            "the horizon "
            'and all their bilinear taps inside the texture. "RMSE minified": the scored pixels whose '
            'footprint\'s '
            "larger singular value exceeds 1 texel per pixel. Times are per megapixel of the whole output. "
            '"`mipmap=` given": the pyramid is built once outside the timed call (lookup cost only); '
            'otherwise '
            "`warp_backward` builds it on every call, its default. Taps: texel reads per output pixel that "
            "the code "
            "evaluates at most (static: masked anisotropic probes and EWA taps outside the ellipse included; "
            "probes and EWA scan lines that no pixel of a block of rows needs are skipped at run time)."
        ),
        "",
    ]
    for scene, rows, ref_info, extra in results:
        h, w = scene["out_shape"]
        md += [
            f"## {scene['title']}",
            "",
            (
                f"{h}×{w} output, {TEXTURE}×{TEXTURE}×{scene['texture'].shape[2]} texture, wrap "
                f"`{scene['wrap']}`. "
                f"Reference N = {ref_info['n']} ({ref_info['n'] ** 2} sub-samples per pixel); RMSE between "
                "the "
                f"N/2 and N references {ref_info['rmse_half']:.1e}. Scored: {ref_info['scored']} of "
                f"{h * w} pixels, "
                f"{ref_info['minified']} of them minified; footprint on scored pixels "
                f"{ref_info['sigma_min']:.2f} to "
                f"{ref_info['sigma_max']:.1f} texels per pixel (larger singular value), axis ratio up to "
                f"{ref_info['aniso_max']:.1f}."
            ),
            "",
            table(rows),
            "",
            facts(rows, extra),
            "",
        ]
    md += [f"![error against time, both scenes]({png.name})", "", POINTER, ""]
    (args.out / "accuracy.md").write_text("\n".join(md))
    print(f"wrote {args.out / 'accuracy.md'} and {png} in {elapsed:.0f} s")


if __name__ == "__main__":
    main()
