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
averaged over ~30 calls, a warp of 40 ms or more is called once), each call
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

References and what is scored
-----------------------------
Two references, both of the bilinear reconstruction of the level-0
texture, pulled back through H⁻¹ and filtered over each output pixel:

- **box**: its mean over the pixel's unit square — what supersampling
  converges to;
- **Gaussian**: its mean weighted by exp(−d²/2σ²), σ = 1/√12 ≈ 0.289
  pixels (`GAUSSIAN_SIGMA`, the one-pixel box's standard deviation; d the
  distance to the pixel centre, cut at 3σ) — the pixel filter `"ewa"`
  approximates.

Both come from one dense float64 sampling (`references`): bilinear sub-
samples at pixel offsets ((k + ½)/N − ½, k = 0..N−1) and their
continuation into the neighbouring pixels, by `jaxtex.warp_backward(...,
filter="bilinear", wrap="border", return_mask=True)` onto an N× finer
grid, one band of rows at a time. The box is the mean of a pixel's own N×N
sub-samples (those of `warp_backward(supersample=N)`, to 1e-13); the
Gaussian the weighted sum of the (3N)² sub-samples of its 3×3 pixels,
separable. N = 64 for the checkerboard, 32 for the astronaut (sub-sample
spacing ≤ 1.4 texels where the footprint is largest). Both are also
computed at N/2; the RMSE between the two is reported as a bound on the
reference's own error.

Scored pixels: for the box, those whose N² sub-samples are all covered —
in front of the horizon (w > 0) with all four bilinear taps inside the
texture: the pixels whose preimage is bounded and lies wholly on the
texture; for the Gaussian, those whose 3×3 pixels' sub-samples all are.
The references use `wrap="border"` whatever the scene's wrap: on scored
pixels the wrap plays no part in the values, and only "border"'s coverage
counts texels inside the texture (the coverage of the periodic wraps is
computed after the coordinates are wrapped into the texture). RMSE is over
the scored pixels and all channels; PSNR = 20 log10(1 / RMSE) (values in
[0, 1]). "RMSE minified" is over the box's scored pixels whose footprint's
larger singular value (texels per pixel at the pixel centre,
`jaxtex.homography_jacobian`) exceeds 1.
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
# Also timed with the pyramid built outside the call (`mipmap=`).
PREBUILT = MIP
# Lookup-only timings: `sample_mipmap` on precomputed uv and footprints of
# the same pixels, no warp machinery around it.
LOOKUPS = [
    ("bilinear", {"filter": "bilinear"}),
    ("nearest_mipmap", {"filter": "nearest_mipmap"}),
    ("trilinear", {"filter": "trilinear"}),
    ("anisotropic ×8", {"filter": "anisotropic", "max_anisotropy": 8}),
    ("ewa ×8", {"filter": "ewa", "max_anisotropy": 8}),
]
# EWA with its footprint scaled by these factors (accuracy only, not timed):
# how far its Gaussian's width is from the best one for each reference.
EWA_SCALES = (0.7, 0.85, 1.2)
# The Gaussian reference's standard deviation, in output pixels (`references`).
GAUSSIAN_SIGMA = 1 / math.sqrt(12)


# ---------------------------------------------------------------- reference


def references(scene, n, sigma=None, band=8):
    """Float64 box- and Gaussian-filtered preimages of the level-0 bilinear reconstruction, by supersampling.

    One pass of `warp_backward(filter="bilinear", wrap="border")` in float64
    onto a grid n times finer than the output (sub-sample k of a pixel at
    offset (k + ½)/n − ½), one band of `band` output rows at a time with a
    margin of one pixel all round; then, per output pixel, the mean of its
    own n×n sub-samples (the box, the same sub-samples as
    `warp_backward(supersample=n)`) and the Gaussian-weighted sum,
    exp(−d²/2σ²) normalized, of the (3n)² sub-samples of its 3×3 pixels
    (d: distance to the pixel centre in pixels, weights zero past 3σ ≤ 1.5).
    Returns `(box, box mask, gaussian, gaussian mask)`: each mask is 1 where
    every sub-sample it uses is covered (in front of the horizon, all four
    bilinear taps inside the texture).
    """
    sigma = GAUSSIAN_SIGMA if sigma is None else sigma
    h, w = scene["out_shape"]
    offsets = (np.arange(3 * n) + 0.5) / n - 1.5  # in pixels, from the centre of the middle pixel
    g = np.where(np.abs(offsets) <= 3 * sigma, np.exp(-(offsets**2) / (2 * sigma**2)), 0.0)
    g = (g / g.sum()).reshape(3, n)  # separable: one axis's weights, by pixel of the 3
    boxes, box_masks, gaussians, gaussian_masks = [], [], [], []
    with jax.enable_x64(True):
        texture = jnp.asarray(scene["texture"], jnp.float64)
        fine_shape = ((band + 2) * n, (w + 2) * n)
        warp = jax.jit(
            lambda H: jaxtex.warp_backward(texture, H, fine_shape, filter="bilinear", wrap="border",
                                           return_mask=True)
        )  # fmt: skip
        for r0 in range(0, h, band):
            # fine pixel (I, J) ↦ output (x, y) = ((J + ½)/n − 3/2, (I + ½)/n − 3/2 + r0)
            start = 0.5 / n - 1.5
            out_from_fine = np.array([[1 / n, 0, start], [0, 1 / n, start + r0], [0, 0, 1]])
            H = np.linalg.solve(out_from_fine, scene["H"])
            value, mask = jax.block_until_ready(warp(jnp.asarray(H)))
            value = np.asarray(value).reshape(band + 2, n, w + 2, n, -1)
            mask = np.asarray(mask).reshape(band + 2, n, w + 2, n)
            boxes.append(value[1:-1, :, 1:-1].mean(axis=(1, 3)))
            box_masks.append(mask[1:-1, :, 1:-1].min(axis=(1, 3)))
            # Rows, then columns: Σ_a Σ_b g_a g_b fine[a in rows i − 1 … i + 1, b in columns j − 1 … j + 1].
            rows = sum(np.einsum("inJc,n->iJc", value[k : k + band].reshape(band, n, -1, value.shape[-1]),
                                 g[k]) for k in range(3))  # fmt: skip
            rows = rows.reshape(band, w + 2, n, -1)
            gaussians.append(sum(np.einsum("ijnc,n->ijc", rows[:, k : k + w], g[k]) for k in range(3)))
            blocks = mask.min(axis=(1, 3))
            gaussian_masks.append(
                np.min([blocks[a : a + band, b : b + w] for a in range(3) for b in range(3)], axis=0)
            )
    return tuple(np.concatenate(x)[:h] for x in (boxes, box_masks, gaussians, gaussian_masks))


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
        "ewa": jaxtex.ewa_tap_count(a),
    }[f]
    return f"{n * n}×{per}" if n > 1 else str(per)


def table(rows):
    lines = [
        (
            "| filter | taps / px | RMSE, box | PSNR, box (dB) | RMSE minified, box | RMSE, Gaussian "
            "| PSNR, Gaussian (dB) | wall ms / Mpx | × bilinear, wall | CPU ms / Mpx | × bilinear, CPU "
            "| × bilinear, CPU, `mipmap=` given |"
        ),
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        pre = ratio_text(r["ratio_pre"]) if r["cpu_pre"] is not None else "—"
        lines.append(
            f"| {r['label']} | {r['taps']} | {r['rmse']:.4f} | {r['psnr']:.2f} | {r['rmse_min']:.4f} | "
            f"{r['rmse_gauss']:.4f} | {psnr(r['rmse_gauss']):.2f} | "
            f"{r['ms']:.1f} | {ratio_text(r['ratio'])} | {r['cpu']:.1f} | {ratio_text(r['ratio_cpu'])} "
            f"| {pre} |"
        )
    return "\n".join(lines)


def pareto(rows, key="rmse"):
    def dominates(o, r):
        return o["cpu"] <= r["cpu"] and o[key] <= r[key] and (o["cpu"] < r["cpu"] or o[key] < r[key])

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
    out += ewa_facts(rows)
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
    ewa8 = by["ewa ×8"]
    out.append(
        "- EWA ×8 with its footprint scaled (`sample_mipmap` at pixel centres, J·s), PSNR against the box "
        "and the Gaussian: "
        + "; ".join(f"s = {s:g}: {psnr(b):.2f}, {psnr(g):.2f} dB" for s, b, g in extra["ewa_scaled"])
        + f"; s = 1 (as shipped): {ewa8['psnr']:.2f}, {psnr(ewa8['rmse_gauss']):.2f} dB."
    )
    for key, name in (("rmse", "box"), ("rmse_gauss", "Gaussian")):
        out.append(
            f"- Pareto front in CPU time against the {name} reference (no other row both faster and more "
            "accurate), fastest first: "
            + " → ".join(f"{r['label']} ({r[key]:.4f}, {r['cpu']:.0f} ms/Mpx)" for r in pareto(rows, key))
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


def ewa_facts(rows):
    """EWA's targets (issue: EWA that earns its taps), and the recommendation, from the rows."""
    by = {r["label"]: r for r in rows}
    plain = [r for r in rows if "supersample" not in r["options"]]
    ewa8 = by["ewa ×8"]
    out = []
    best = {key: min(plain, key=lambda r: r[key]) for key in ("rmse", "rmse_gauss")}
    others = [r for r in plain if r["options"]["filter"] != "ewa"]
    runner_up = {key: min(others, key=lambda r: r[key]) for key in ("rmse", "rmse_gauss")}
    gauss_db = psnr(ewa8["rmse_gauss"]) - psnr(runner_up["rmse_gauss"]["rmse_gauss"])
    box_db = ewa8["psnr"] - runner_up["rmse"]["psnr"]
    out.append(
        f"- Target EWA ×8 the most accurate filter without supersampling against the Gaussian reference: "
        f"**{psnr(ewa8['rmse_gauss']):.2f} dB**, {gauss_db:+.2f} dB against the best other one, "
        f"{runner_up['rmse_gauss']['label']} ({'meets it' if gauss_db > 0 else 'misses it'})."
    )
    out.append(
        f"- Target EWA ×8 within 3 dB of the best other filter without supersampling against the box "
        f"reference, {runner_up['rmse']['label']} ({runner_up['rmse']['psnr']:.2f} dB): "
        f"**{ewa8['psnr']:.2f} dB**, "
        f"{box_db:+.2f} dB ({'meets it' if box_db >= -3 else 'misses it'})."
    )
    for a in (8, 16):
        r = by[f"ewa ×{a}"]
        target = f" (target ≤ 30×: {'meets it' if r['ratio_cpu'] <= 30 else 'misses it'})" if a == 8 else ""
        out.append(
            f"- EWA, max_anisotropy {a}: static bound `ewa_tap_count({a})` = {jaxtex.ewa_tap_count(a)} texel "
            f"taps per lookup ({jaxtex.ewa_tap_count(a) // 8} trilinear probes, of which each pixel "
            f"runs its own 2K + 1, in tiles of like counts); **{r['ratio_cpu']:.1f}× bilinear** in CPU "
            f"time{target}, "
            f"{r['ratio']:.1f}× wall, {r['ratio_pre']:.1f}× with `mipmap=` given."
        )
    # The cheapest filter without supersampling within 1 dB of the best, by reference.
    for key, name in (("rmse", "a box pixel"), ("rmse_gauss", "a Gaussian pixel")):
        good = [r for r in plain if psnr(r[key]) >= psnr(best[key][key]) - 1]
        pick = min(good, key=lambda r: r["cpu"])
        out.append(
            f"- Recommendation for {name}, without supersampling: **{pick['label']}** "
            f"({psnr(pick[key]):.2f} dB, {pick['ratio_cpu']:.1f}× bilinear), the cheapest within 1 dB of the "
            f"most accurate, {best[key]['label']} ({psnr(best[key][key]):.2f} dB)."
        )
    return out


def _plot_panel(ax, scene, rows, ref_info, key, name, colours):
    """One scene's error (`key` of the rows) against CPU time, log-log, with the reference's own error."""
    for r in rows:
        family = "ss" if "supersample" in r["options"] else r["options"]["filter"]
        ax.loglog(r["cpu"], r[key], "o", color=colours[family], ms=7)
    for family, colour in (("bilinear", "tab:purple"), ("anisotropic", "tab:orange")):
        line = [r for r in rows if r["options"]["filter"] == family and r["options"].get("axes") is None]
        line.sort(key=lambda r: (r["options"].get("supersample", 1), r["options"].get("max_anisotropy", 0)))
        ax.loglog([r["cpu"] for r in line], [r[key] for r in line], ":", color=colour, lw=1)
    half = ref_info["rmse_half" if key == "rmse" else "gauss_rmse_half"]
    ax.axhline(half, color="k", ls="--", lw=0.8)
    ax.text(0.02, half, f" reference: N={ref_info['n']} vs N={ref_info['n'] // 2}",
            transform=ax.get_yaxis_transform(), va="bottom", fontsize=7)  # fmt: skip
    ax.autoscale_view()
    ax.set_xlim(ax.get_xlim()[0], ax.get_xlim()[1] * 3)  # room for the rightmost labels
    ax.set_xlabel("CPU time per output megapixel, ms (process user+sys, median; pyramid built per call)")
    ax.set_ylabel(f"RMSE against the {name}, scored pixels")
    scored = ref_info["scored" if key == "rmse" else "gauss_scored"]
    ax.set_title(f"{scene['title']}\n{scene['out_shape'][0]}×{scene['out_shape'][1]} output, {scored} scored "
                 f"pixels, {name}", fontsize=10)  # fmt: skip
    ax.grid(True, which="both", alpha=0.3)


def _label_points(fig, ax, rows, key):
    """Labels, placed once the layout is final: right of each point, at the first vertical offset
    whose box (estimated from the text length, in display pixels) overlaps no label placed before."""
    px_per_pt = fig.dpi / 72
    height, char = 8 * 1.3 * px_per_pt, 8 * 0.65 * px_per_pt
    offsets = [3.0] + [3.0 + sign * 10 * k for k in range(1, 12) for sign in (-1, 1)]
    boxes = []
    for r in sorted(rows, key=lambda r: (r["cpu"], -r[key])):
        x, y = ax.transData.transform((r["cpu"], r[key]))
        for dy in offsets:
            box = (
                x + 6 * px_per_pt,
                y + dy * px_per_pt,
                x + 6 * px_per_pt + char * len(r["label"]),
                y + dy * px_per_pt + height,
            )
            if not any(box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3] for b in boxes):
                break
        boxes.append(box)
        ax.annotate(
            r["label"],
            (r["cpu"], r[key]),
            textcoords="offset points",
            xytext=(6, dy),
            fontsize=8,
            arrowprops={"arrowstyle": "-", "lw": 0.4, "color": "0.6"} if abs(dy - 3) > 5 else None,
        )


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
    gaussian = f"Gaussian reference, σ = {GAUSSIAN_SIGMA:.3f} px"
    refs = (("rmse", "box-filtered reference"), ("rmse_gauss", gaussian))
    size = (7.5 * len(results), 6 * len(refs))
    fig, grid = plt.subplots(len(refs), len(results), figsize=size, squeeze=False)
    for row, (key, name) in zip(grid, refs):
        for ax, (scene, rows, ref_info, _) in zip(row, results):
            _plot_panel(ax, scene, rows, ref_info, key, name, colours)
    fig.suptitle("jaxtex anti-aliasing: error against time (benchmarks/accuracy.py)", fontsize=11)
    fig.tight_layout()
    for row, (key, _) in zip(grid, refs):
        for ax, (_scene, rows, _ref_info, _) in zip(row, results):
            _label_points(fig, ax, rows, key)
    fig.savefig(path, dpi=fig.dpi)
    plt.close(fig)


# ---------------------------------------------------------------- main


def run_scene(scene, repeats):
    h, w = scene["out_shape"]
    mpx = h * w / 1e6
    n = scene["ref_n"]
    t0 = time.perf_counter()
    ref, mask, gauss, gauss_mask = references(scene, n)
    ref_half, _, gauss_half, _ = references(scene, n // 2)
    t_ref = time.perf_counter() - t0
    scored = mask >= 1 - MASK_TOL
    gauss_scored = gauss_mask >= 1 - MASK_TOL
    with jax.enable_x64(True):
        _, _, s1, s2 = pixel_footprints(scene, jnp.float64)
    minified = scored & (s1 > 1)
    ref_info = {
        "n": n,
        "scored": int(scored.sum()),
        "minified": int(minified.sum()),
        "seconds": t_ref,
        "rmse_half": float(np.sqrt(np.mean((ref_half[scored] - ref[scored]) ** 2))),
        "gauss_scored": int(gauss_scored.sum()),
        "gauss_rmse_half": float(np.sqrt(np.mean((gauss_half[gauss_scored] - gauss[gauss_scored]) ** 2))),
        "gauss_vs_box": float(np.sqrt(np.mean((gauss[gauss_scored] - ref[gauss_scored]) ** 2))),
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

    def rmse_of(out, where, against=ref):
        return float(np.sqrt(np.mean((np.asarray(out, np.float64).reshape(ref.shape) - against)[where] ** 2)))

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

    ewa = jax.jit(
        lambda mm, uv, J: jaxtex.sample_mipmap(mm, uv, J, filter="ewa", max_anisotropy=8, wrap=scene["wrap"])
    )
    scaled = [(s, ewa(mipmap, uv, J * s)) for s in EWA_SCALES]
    extra = {
        "mpx": mpx,
        "pyramid_cpu_ms": medians[("pyramid", "")][1] * 1e3,
        "lookups": {label: medians[("lookup", label)][1] * 1e3 / mpx for label, _ in LOOKUPS},
        "ewa_scaled": [(s, rmse_of(out, scored), rmse_of(out, gauss_scored, gauss)) for s, out in scaled],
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
                "rmse_gauss": rmse_of(out, gauss_scored, gauss),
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
            f"Gaussian PSNR {psnr(r['rmse_gauss']):6.2f}  "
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
            "**References**: each output pixel's preimage of the level-0 bilinear reconstruction, filtered "
            "by the pixel's box (its unit square: what supersampling converges to) and by a Gaussian of "
            f"σ = {GAUSSIAN_SIGMA:.3f} pixels (1/√12, the box's; cut at 3σ: the pixel filter `\"ewa\"` "
            "approximates), both from "
            "one float64 bilinear sampling N× finer than the output (the script's `references`). "
            "**Scored**: the pixels whose sub-samples are all covered (in front of the horizon, all "
            "bilinear taps inside the texture) — the pixel's own for the box, its 3×3 pixels' for the "
            'Gaussian. "RMSE minified": the box\'s scored pixels whose footprint\'s larger singular value '
            "exceeds 1 texel per pixel. Times are per megapixel of the whole output. "
            '"`mipmap=` given": the pyramid is built once outside the timed call (lookup cost only); '
            "otherwise `warp_backward` builds it on every call, its default. Taps: texel reads per output "
            "pixel that the code evaluates at most (static: the largest probe counts; at run time each "
            "pixel runs its own count, in tiles of 256 pixels of like counts)."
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
                f"the N/2 and N references {ref_info['rmse_half']:.1e} (box), "
                f"{ref_info['gauss_rmse_half']:.1e} (Gaussian); RMSE between the Gaussian and the box "
                f"reference {ref_info['gauss_vs_box']:.4f} (PSNR {psnr(ref_info['gauss_vs_box']):.2f} dB: an "
                "exact Gaussian filter's score against the box). Scored: "
                f"{ref_info['scored']} of {h * w} pixels for the box ({ref_info['gauss_scored']} for the "
                f"Gaussian), {ref_info['minified']} of them minified; footprint on scored pixels "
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
