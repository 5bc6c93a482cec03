"""Fit a homography to hand-clicked correspondences, with and without a robust loss.

A perspective "view" of scikit-image's astronaut photograph is made by
mapping the photo's corners onto `QUAD` (so the true homography is known).
Twelve features were clicked in the photo and in the view (`CLICKS`: whole
pixels, about a pixel of hand jitter; click 7 is a mis-click some 30 px off).
The script fits `view_from_photo` three ways — the normalized DLT
(algebraic error), `fit_homography` (geometric error, Levenberg–Marquardt)
and `fit_homography(robust="cauchy")` — prints each fit's RMS error over the
clicks and its corner error against the truth, and writes a picture: the
view with the clicks marked (green; the mis-click red), then the photo
warped by the plain fit ("before") and by the robust fit ("after"), each
blended half-and-half over the view, so misalignment shows as doubled edges.

    python examples/fit_correspondences.py --out fit_correspondences.png
"""

import argparse

import imageio.v3 as iio
import jax.numpy as jnp
import numpy as np
import skimage.data

import jaxtex
from jaxtex.cli.cache import add_cache_options, use_cache

VIEW_SHAPE = (360, 480)  # (height, width)
QUAD = [[92, 28], [430, 61], [455, 330], [48, 300]]  # where the photo's corners appear in the view
# (photo x, y) -> (view x, y), as clicked.
CLICKS = [
    ((392, 394), (361, 253)),
    ((262, 159), (265, 119)),
    ((54, 203), (115, 127)),
    ((214, 50), (234, 64)),
    ((52, 480), (93, 283)),
    ((324, 136), (308, 111)),
    ((226, 468), (232, 286)),
    ((434, 410), (415, 246)),  # the mis-click
    ((207, 252), (225, 163)),
    ((335, 57), (315, 76)),
    ((280, 152), (278, 117)),
    ((426, 59), (377, 81)),
]
MISCLICK = 7


def mark(image, points, colour, radius=3):
    out = image.copy()
    for x, y in np.round(points).astype(int):
        out[max(y - radius, 0) : y + radius + 1, max(x - radius, 0) : x + radius + 1] = colour
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="fit_correspondences.png", help="PNG file to write")
    add_cache_options(parser)
    args = parser.parse_args()
    use_cache(args)

    photo = jnp.asarray(skimage.data.astronaut(), jnp.float32) / 255  # (512, 512, 3)
    h, w = photo.shape[:2]
    corners = jnp.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], jnp.float32)
    truth = jaxtex.quad_to_quad(corners, jnp.array(QUAD, jnp.float32))
    view = jaxtex.warp_backward(photo, truth, VIEW_SHAPE, filter="trilinear", border=0.15)

    src = jnp.array([s for s, _ in CLICKS], jnp.float32)
    dst = jnp.array([d for _, d in CLICKS], jnp.float32)
    robust = jaxtex.fit_homography(src, dst, robust="cauchy", scale=1.5)
    fits = {
        "normalized DLT": jaxtex.homography_from_points(src, dst),
        "fit_homography": jaxtex.fit_homography(src, dst).H,
        'fit_homography(robust="cauchy")': robust.H,
    }
    truth_corners = jaxtex.apply_homography(truth, corners)
    good = np.arange(len(CLICKS)) != MISCLICK
    print(f"{'fit':34s} {'RMS px (all clicks)':>20s} {'RMS px (good clicks)':>21s} {'corner err px':>14s}")
    for name, H in fits.items():
        e = np.linalg.norm(np.asarray(jaxtex.apply_homography(H, src) - dst), axis=1)
        corner = float(jnp.max(jnp.linalg.norm(jaxtex.apply_homography(H, corners) - truth_corners, axis=1)))
        print(
            f"{name:34s} {np.sqrt(np.mean(e**2)):20.2f} {np.sqrt(np.mean(e[good] ** 2)):21.2f} {corner:14.2f}"
        )
    # The fit's own summary: its inliers (error ≤ 3·scale) are the good clicks.
    print(f'fit_homography(robust="cauchy") = {robust}')

    def blended(H):
        warped, mask = jaxtex.warp_backward(photo, H, VIEW_SHAPE, filter="trilinear", return_mask=True)
        return np.asarray(view + mask[..., None] * 0.5 * (warped - view))

    clicks = mark(np.asarray(view), np.asarray(dst)[good], [0.1, 0.9, 0.1])
    clicks = mark(clicks, np.asarray(dst)[~good], [0.95, 0.1, 0.1], radius=4)
    panels = [clicks, blended(fits["fit_homography"]), blended(fits['fit_homography(robust="cauchy")'])]
    gap = np.ones((VIEW_SHAPE[0], 8, 3), np.float32)
    picture = np.concatenate([panels[0], gap, panels[1], gap, panels[2]], axis=1)
    iio.imwrite(args.out, (np.clip(picture, 0, 1) * 255).astype(np.uint8))
    print(f"wrote {args.out}: clicks | before (least squares, pulled by the mis-click) | after (Cauchy loss)")


if __name__ == "__main__":
    main()
