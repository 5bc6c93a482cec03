"""Warp a photograph onto a tilted quadrilateral and write the result as a PNG.

The main job of the README: scikit-image's bundled astronaut photograph is
mapped by `quad_to_quad` from its own corners onto a quad seen in
perspective, with a bilinear backward warp; the pixels that saw nothing of
the source keep a visible border colour.

    python examples/warp_photo.py --out warped.png
"""

import argparse

import imageio.v3 as iio
import jax.numpy as jnp
import numpy as np
import skimage.data

import jaxtex
from jaxtex.cli.cache import add_cache_options, use_cache


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="warped.png", help="PNG file to write")
    parser.add_argument("--filter", default="bilinear", choices=["nearest", "bilinear", "bicubic"])
    add_cache_options(parser)
    args = parser.parse_args()
    use_cache(args)

    photo = jnp.asarray(skimage.data.astronaut(), jnp.float32) / 255  # (512, 512, 3)
    h, w = photo.shape[:2]
    # Pixel centres of the corner pixels, in jaxtex's (x, y) = (column, row).
    corners = jnp.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], jnp.float32)
    out_shape = (400, 640)  # (height, width)
    target = jnp.array([[140, 40], [520, 90], [600, 360], [60, 330]], jnp.float32)
    dst_from_src = jaxtex.quad_to_quad(corners, target)

    warped, mask = jaxtex.warp_backward(
        photo,
        dst_from_src,
        out_shape,
        filter=args.filter,
        border=jnp.array([0.2, 0.3, 0.4]),
        return_mask=True,
    )
    iio.imwrite(args.out, np.asarray(jnp.clip(warped, 0, 1) * 255).astype(np.uint8))
    covered = float(mask.mean())
    print(f"wrote {args.out}: {out_shape[0]}x{out_shape[1]}, {covered:.1%} of it covered by the photo")
    print("dst_from_src =\n", np.asarray(dst_from_src))


if __name__ == "__main__":
    main()
