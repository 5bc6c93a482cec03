"""What XLA's gather costs, apart from everything else a warp does: 1024² points, one process.

    .venv/bin/python benchmarks/gather_cost.py [--quick] [--rounds N]

A diagnostic (not part of run.py): the floor under any warp built from XLA
gathers, beside jaxtex's warp and OpenCV's on the 1024²×3 problem of
`common.warp_problem()`. Rows (median of interleaved rounds, float32, all
jitted and compiled before timing):

- an element-wise pass over the same arrays (no gather): the floor of any kernel;
- one gather of a scalar per point from a flat 1024² buffer, at precomputed
  indices (each point 3 texels right and 2 down: cache-friendly);
- one gather of a row of C = 1, 3 or 4 floats per point from the `(1024², C)`
  buffer (a bilinear tap of an RGB image is a row of 3);
- a minimal bilinear warp: four row gathers on clamped flat indices with
  masked tent weights, none of jaxtex's validity handling (w ≤ 0,
  non-finite coordinates, the border value), so not a correct warp at the
  horizon: a lower bound for any reformulation built from XLA gathers;
- jaxtex's `warp_backward` and OpenCV's `warpPerspective` on the same problem.

Only public APIs: `jax.lax.gather` and `jaxtex`'s exported functions.
"""

import common
import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

import jaxtex

SIZE = common.WARP_SIZE


def rows(buffer, index):
    """buffer[index] for a (N, C) buffer: one gather of whole rows."""
    dims = lax.GatherDimensionNumbers(
        offset_dims=(index.ndim,), collapsed_slice_dims=(0,), start_index_map=(0,)
    )
    mode = lax.GatherScatterMode.PROMISE_IN_BOUNDS
    return lax.gather(buffer, index[..., None], dims, (1, buffer.shape[1]), mode=mode)


def scalars(buffer, index):
    dims = lax.GatherDimensionNumbers(offset_dims=(), collapsed_slice_dims=(0,), start_index_map=(0,))
    return lax.gather(buffer, index[..., None], dims, (1,), mode=lax.GatherScatterMode.PROMISE_IN_BOUNDS)


def minimal_warp(image, G):
    """Bilinear backward warp through G = H⁻¹, no validity handling: a cost bound, not a correct warp."""
    h, w, c = image.shape
    xs = jnp.arange(SIZE, dtype=jnp.float32)[None, :]
    ys = jnp.arange(SIZE, dtype=jnp.float32)[:, None]
    X, Y, W = (G[k, 0] * xs + (G[k, 1] * ys + G[k, 2]) for k in range(3))
    x, y = jnp.clip(X / W, -2, w + 1), jnp.clip(Y / W, -2, h + 1)
    x0, y0 = jnp.floor(x), jnp.floor(y)
    flat = image.reshape(h * w, c)
    out = 0
    for dy, wy in ((0, 1 - (y - y0)), (1, y - y0)):
        for dx, wx in ((0, 1 - (x - x0)), (1, x - x0)):
            r, s = y0 + dy, x0 + dx
            inside = (r >= 0) & (r < h) & (s >= 0) & (s < w)
            index = jnp.clip(r.astype(jnp.int32), 0, h - 1) * w + jnp.clip(s.astype(jnp.int32), 0, w - 1)
            out = out + jnp.where(inside, wy * wx, 0)[..., None] * rows(flat, index)
    return out


def main():
    args = common.script_args(__doc__.split("\n")[0], quick_rounds=3, full_rounds=20)
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:SIZE, 0:SIZE]
    index = jnp.asarray((np.clip(yy + 2, 0, SIZE - 1) * SIZE + np.clip(xx + 3, 0, SIZE - 1)).astype(np.int32))
    image, H = common.warp_problem()
    image_j, H_j = jnp.asarray(image), jnp.asarray(H)
    G = jaxtex.invert_homography(H_j)
    buffers = {c: jnp.asarray(rng.random((SIZE * SIZE, c), dtype=np.float32)) for c in (1, 3, 4)}
    def warp(im, h):
        return jaxtex.warp_backward(im, h, (SIZE, SIZE))

    jitted = {
        "element-wise pass, no gather (1024²)": (lambda b, i: b.reshape(i.shape) + i, (buffers[1], index)),
        "gather: 1 scalar per point": (lambda b, i: scalars(b.reshape(-1), i), (buffers[1], index)),
        **{f"gather: 1 row of C = {c} per point": (rows, (buffers[c], index)) for c in (1, 3, 4)},
        "minimal bilinear warp 1024²×3 (4 row gathers)": (minimal_warp, (image_j, G)),
        "jaxtex `warp_backward` 1024²×3": (warp, (image_j, H_j)),
    }
    calls = {name: common.ready(jax.jit(f), *a) for name, (f, a) in jitted.items()}
    if common.have("opencv"):
        import cv2

        calls["OpenCV `warpPerspective` 1024²×3"] = lambda: cv2.warpPerspective(
            image, H.astype(np.float64), (SIZE, SIZE), flags=cv2.INTER_LINEAR
        )
    times = common.time_calls(calls, args.rounds)
    print(f"{args.rounds} interleaved rounds, medians\n\n| what | wall ms | CPU ms |\n| --- | ---: | ---: |")
    for name, t in times.items():
        print(f"| {name} | {common.ms(t.wall)} | {common.ms(t.cpu)} |")


if __name__ == "__main__":
    main()
