"""Align two photographs by direct photometric fitting of a homography, coarse to fine.

The template is a 192×224 crop of scikit-image's astronaut photograph at
half resolution; the second photograph is another view of the same scene,
rendered from the full-resolution photo through a known homography (its
corners move by up to 12 px, with a slight rotation) and given a little
sensor noise, so the error of the fit can be measured against the truth.
`jaxtex.align_images` recovers `template_from_image` by Levenberg–Marquardt
on the photometric error through `warp_backward`, over the MIP pyramid
(4 levels here), starting from the identity. The script prints the error
before and after and the solver's steps per level, and writes a picture:
template | image | |difference| before | |difference| after (×4).

    python examples/align_photos.py --out align_photos.png [--verbose]
"""

import argparse

import imageio.v3 as iio
import jax.numpy as jnp
import numpy as np
import skimage.data
import skimage.transform

import jaxtex
from jaxtex.cli.cache import add_cache_options, use_cache

SHAPE = (192, 224)  # (height, width) of both photographs
OFFSET = (16, 32)  # (x, y) of the crop in the half-resolution photo
MOVE = [[8.0, -5.0], [-4.0, 10.0], [12.0, 6.0], [-9.0, -3.0]]  # corner displacements, px


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="align_photos.png", help="PNG file to write")
    parser.add_argument("--verbose", action="store_true", help="print each solver step, per pyramid level")
    add_cache_options(parser)
    args = parser.parse_args()
    use_cache(args)

    photo = skimage.data.astronaut().astype(np.float64) / 255  # (512, 512, 3)
    h, w = SHAPE
    corners = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], np.float64)
    moved = corners + np.array(MOVE)
    truth = np.asarray(jaxtex.quad_to_quad(jnp.asarray(moved), jnp.asarray(corners)))  # template_from_image

    # Render at full resolution and box-downscale by 2: half-resolution pixel
    # x is full-resolution pixel 2x + ½ (pixel centres, see jaxtex.uv_to_pixel).
    S = np.array([[2.0, 0, 0.5], [0, 2, 0.5], [0, 0, 1]])
    crop = np.array([[1.0, 0, OFFSET[0]], [0, 1, OFFSET[1]], [0, 0, 1]])

    def render(half_from_out):
        full = skimage.transform.ProjectiveTransform(S @ half_from_out @ np.linalg.inv(S))
        out = skimage.transform.warp(photo, full, output_shape=(2 * h, 2 * w), order=1)
        return skimage.transform.downscale_local_mean(out, (2, 2, 1)).astype(np.float32)

    template = render(crop)
    image = render(crop @ truth)
    image = image + np.random.default_rng(0).normal(0, 0.01, image.shape).astype(np.float32)

    fit = jaxtex.align_images(jnp.asarray(template), jnp.asarray(image), levels=4, verbose=args.verbose)

    def rms(H):
        warped, mask = jaxtex.warp_backward(jnp.asarray(image), H, SHAPE, wrap="clamp", return_mask=True)
        diff = mask[..., None] * (warped - template)
        return float(jnp.sqrt(jnp.sum(diff**2) / (3 * jnp.sum(mask)))), np.asarray(jnp.abs(diff))

    before, diff_before = rms(jnp.eye(3))
    after, diff_after = rms(fit.H)
    corner = np.abs(
        np.asarray(jaxtex.apply_homography(fit.H, jnp.asarray(moved, jnp.float32))) - corners
    ).max()
    print(f"{fit}; steps per level (finest first): {fit.num_steps}")
    print(f"photometric RMS: before {before:.4f}, after {after:.4f} (the image's noise alone: 0.0100)")
    print(
        f"corner error against the true homography: {corner:.3f} px "
        f"(identity: {np.abs(moved - corners).max():.1f} px)"
    )

    gap = np.ones((h, 6, 3), np.float32)
    panels = [template, np.clip(image, 0, 1), np.clip(4 * diff_before, 0, 1), np.clip(4 * diff_after, 0, 1)]
    picture = np.concatenate([x for p in panels for x in (p, gap)][:-1], axis=1)
    iio.imwrite(args.out, (picture * 255).astype(np.uint8))
    print(f"wrote {args.out}: template | image | |difference| before | |difference| after (×4)")


if __name__ == "__main__":
    main()
