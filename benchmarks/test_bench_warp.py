"""Bilinear backward warp through a non-affine homography: jaxtex vs OpenCV, kornia, scikit-image.

    .venv/bin/python benchmarks/test_bench_warp.py [--quick]     # markdown tables (run.py)
    .venv/bin/python -m pytest benchmarks/test_bench_warp.py --benchmark-only

Every peer computes the same thing — for each destination pixel p, the
bilinear sample of the source at H⁻¹p, zero outside — with the same
`H = dst_from_src` in pixels, (x, y) = (column, row), pixel centres on the
integers. Each case is first checked against jaxtex's output on interior
pixels (where all four bilinear taps lie inside the source, so border
handling plays no part), then timed.

Conventions written out once, here:

- jaxtex: `warp_backward(image (h, w, C), H, out_shape=(height, width))`.
- OpenCV: `cv2.warpPerspective(image, H, dsize=(width, height))` — dsize is
  (width, height); without WARP_INVERSE_MAP it takes dst_from_src, as jaxtex.
- kornia: NCHW tensors, `dsize=(height, width)`, `M = dst_from_src` in pixels;
  with `align_corners=True` it normalizes by N = [[2/(W−1), 0, −1],
  [0, 2/(H−1), −1], [0, 0, 1]] (pixel centres 0 and W−1 go to −1 and +1), i.e.
  it samples with `inv(N_dst · M · N_src⁻¹)` on grid_sample's [−1, 1] grid;
  `_kornia_normalized` spells this out and is checked against kornia's own.
- scikit-image: `warp(image, inverse_map=H⁻¹, output_shape=(height, width))`:
  it takes the *inverse* map output → input, in the same (col, row) pixels.
"""

import common
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from common import Case

import jaxtex

SIZE = common.WARP_SIZE
BATCH, BATCH_SIZE, CHANNELS = 16, 256, 3
# pytest-benchmark rounds per case, sized to a few seconds each on a 2-core CPU.
ROUNDS = {"jaxtex": 100, "opencv": 200, "kornia": 40, "skimage": 30}
ATOL = 2e-3  # float32 coordinates near 10³ px are exact to ~1e-4 px; values are in [0, 1]
GROUP = "warp 1024x1024x3 f32 bilinear"
GROUP_BATCH = "warp batch 16x256x256x3 f32 bilinear"


def _interior(H, out_shape, src_shape):
    """Destination pixels whose float64 preimage has all four bilinear taps inside the source."""
    height, width = out_shape
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    G = np.linalg.inv(H.astype(np.float64))
    X, Y, W = (G[k, 0] * xs + G[k, 1] * ys + G[k, 2] for k in range(3))
    assert np.all(W > 0), "keep the horizon off the output: peers ignore the sign of w"
    x, y = X / W, Y / W
    return (x >= 0) & (x < src_shape[1] - 1) & (y >= 0) & (y < src_shape[0] - 1)


def _kornia_normalized(H, src_shape, dst_shape):
    """kornia's dst_norm_from_src_norm for `align_corners=True`: N_dst · H · N_src⁻¹."""

    def N(height, width):
        return np.array([[2 / (width - 1), 0, -1], [0, 2 / (height - 1), -1], [0, 0, 1]])

    return N(*dst_shape) @ H.astype(np.float64) @ np.linalg.inv(N(*src_shape))


def check(problem, out):
    """The peer's output equals jaxtex's on interior pixels; no extra cells."""
    out, reference, interior = np.asarray(out), problem["reference"], problem["interior"]
    assert out.shape == reference.shape, (out.shape, reference.shape)
    assert interior.mean() > 0.5
    err = np.abs(out - reference)[interior].max()
    assert err < ATOL, err
    return {}


# ---------------------------------------------------------------- one 1024² image


def single_problem():
    image, H = common.warp_problem()
    warp = jax.jit(lambda im, H: jaxtex.warp_backward(im, H, (SIZE, SIZE)))
    image_j, H_j = jnp.asarray(image), jnp.asarray(H)
    return dict(
        image=image, H=H, warp=warp, image_j=image_j, H_j=H_j, reference=np.asarray(warp(image_j, H_j)),
        interior=_interior(H, (SIZE, SIZE), image.shape[:2]),
    )  # fmt: skip


def _jaxtex(p):
    return common.ready(p["warp"], p["image_j"], p["H_j"])


def _opencv(p):
    import cv2

    image, H = p["image"], p["H"].astype(np.float64)
    return lambda: cv2.warpPerspective(
        image, H, (SIZE, SIZE), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
    )


def _kornia(p):
    import kornia
    import torch

    image = torch.from_numpy(p["image"]).permute(2, 0, 1)[None].contiguous()  # NCHW
    M = torch.from_numpy(p["H"])[None]  # (1, 3, 3) float32, pixels, dst_from_src
    normalized = kornia.geometry.conversions.normalize_homography(M, (SIZE, SIZE), (SIZE, SIZE))
    np.testing.assert_allclose(normalized[0].numpy(), _kornia_normalized(p["H"], (SIZE,) * 2, (SIZE,) * 2),
                               rtol=1e-5, atol=1e-7)  # fmt: skip

    def run():
        with torch.inference_mode():
            return kornia.geometry.transform.warp_perspective(
                image, M, (SIZE, SIZE), mode="bilinear", padding_mode="zeros", align_corners=True
            )

    return run


def _skimage(p):
    import skimage.transform

    image, inverse = p["image"], np.linalg.inv(p["H"].astype(np.float64))  # src_from_dst
    return lambda: skimage.transform.warp(
        image, inverse, output_shape=(SIZE, SIZE), order=1, mode="constant", cval=0.0
    )


def _float32(out):
    assert out.dtype == np.float32, out.dtype
    return out


SINGLE = {
    "`warp_backward`": Case("jaxtex", _jaxtex),
    "`cv2.warpPerspective`": Case("opencv", _opencv, ("cv2",)),
    "`warp_perspective`": Case(
        "kornia", _kornia, ("kornia", "torch"), lambda t: t[0].permute(1, 2, 0).numpy()
    ),
    "`skimage.transform.warp`": Case("skimage", _skimage, ("skimage",), _float32),
}


# ------------------------------------------------------ a batch of 16 × 256², one H each


def batch_problem():
    rng = np.random.default_rng(1)
    images = rng.random((BATCH, BATCH_SIZE, BATCH_SIZE, CHANNELS), dtype=np.float32)
    n = BATCH_SIZE - 1
    square = np.array([[0, 0], [n, 0], [n, n], [0, n]], np.float64)
    Hs = np.stack([common.corners_homography(BATCH_SIZE, square + rng.uniform(-30, 30, (4, 2)))
                   for _ in range(BATCH)])  # fmt: skip
    warp = jax.jit(jax.vmap(lambda im, H: jaxtex.warp_backward(im, H, (BATCH_SIZE, BATCH_SIZE))))
    images_j, Hs_j = jnp.asarray(images), jnp.asarray(Hs)
    interior = np.stack([_interior(H, (BATCH_SIZE,) * 2, (BATCH_SIZE,) * 2) for H in Hs])
    return dict(images=images, Hs=Hs, warp=warp, images_j=images_j, Hs_j=Hs_j,
                reference=np.asarray(warp(images_j, Hs_j)), interior=interior)  # fmt: skip


def _jaxtex_batch(p):
    return common.ready(p["warp"], p["images_j"], p["Hs_j"])


def _opencv_batch(p):
    import cv2

    images, Hs = p["images"], p["Hs"].astype(np.float64)
    dsize = (BATCH_SIZE, BATCH_SIZE)  # (width, height)
    options = dict(flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return lambda: np.stack([cv2.warpPerspective(im, H, dsize, **options) for im, H in zip(images, Hs)])


def _kornia_batch(p):
    import kornia
    import torch

    images = torch.from_numpy(p["images"]).permute(0, 3, 1, 2).contiguous()  # NCHW
    M = torch.from_numpy(p["Hs"])  # (16, 3, 3), one per image

    def run():
        with torch.inference_mode():
            return kornia.geometry.transform.warp_perspective(
                images, M, (BATCH_SIZE, BATCH_SIZE), mode="bilinear", padding_mode="zeros", align_corners=True
            )

    return run


def _skimage_batch(p):
    import skimage.transform

    images, inverses = p["images"], np.linalg.inv(p["Hs"].astype(np.float64))
    return lambda: np.stack([
        skimage.transform.warp(im, G, output_shape=(BATCH_SIZE,) * 2, order=1, mode="constant", cval=0.0)
        for im, G in zip(images, inverses)
    ])  # fmt: skip


BATCHED = {
    "`vmap(warp_backward)`": Case("jaxtex", _jaxtex_batch),
    "loop of `cv2.warpPerspective`": Case("opencv", _opencv_batch, ("cv2",)),
    "batched `warp_perspective`": Case(
        "kornia", _kornia_batch, ("kornia", "torch"), lambda t: t.permute(0, 2, 3, 1).numpy()
    ),
    "loop of `skimage.transform.warp`": Case("skimage", _skimage_batch, ("skimage",)),
}


# ---------------------------------------------------------------- pytest-benchmark


@pytest.fixture(scope="module")
def single():
    return single_problem()


@pytest.fixture(scope="module")
def batch():
    return batch_problem()


@pytest.mark.benchmark(group=GROUP)
@pytest.mark.parametrize("name", SINGLE)
def test_warp(bench, single, name):
    bench(SINGLE[name], single, check, ROUNDS[SINGLE[name].peer])


@pytest.mark.benchmark(group=GROUP_BATCH)
@pytest.mark.parametrize("name", BATCHED)
def test_warp_batch(bench, batch, name):
    bench(BATCHED[name], batch, check, ROUNDS[BATCHED[name].peer])


def main():
    args = common.script_args(__doc__.split("\n")[0])
    lines = common.compare(f"{SIZE}²×3 float32, one image", single_problem(), SINGLE, check,
                           rounds=args.rounds, baseline="`cv2.warpPerspective`")  # fmt: skip
    lines += common.compare(f"{BATCH} × {BATCH_SIZE}²×3 float32, one H each", batch_problem(), BATCHED, check,
                            rounds=args.rounds, baseline="loop of `cv2.warpPerspective`")  # fmt: skip
    print("\n".join(lines))


if __name__ == "__main__":
    main()
