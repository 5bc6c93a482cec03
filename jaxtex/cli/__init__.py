"""The command line: `python -m jaxtex` (or `jaxtex`) — demo, rectify, warp.

    jaxtex demo [--out DIR]
    jaxtex rectify PHOTO --corners x0,y0,x1,y1,x2,y2,x3,y3 [--size WxH] [--refine REFERENCE] --out OUT.png
    jaxtex warp IMAGE --H h00,h01,h02,h10,h11,h12,h20,h21,h22 --size WxH --out OUT.png

Needs the `cli` extra (`pip install 'jaxtex[cli]'`: imageio, scikit-image,
tqdm). A mistake a person can fix (an unreadable image, a wrong corner
count, a degenerate quad, an output that exists or cannot be written) is
one line on stderr and exit status 2, never a traceback. JAX's persistent
compilation cache is on (`--cache-dir`, `--no-cache`): a second run starts
in a fraction of the first's time.
"""

import argparse
import sys

from .._filters import FILTER_SPECS
from .cache import add_cache_options, use_cache
from .files import BIT_DEPTHS, ImageFileError

EXIT_USAGE = 2

RECTIFY_HELP = """Perspective-correct a photographed document or facade from its four corners.

The corners are the photo's pixel coordinates (x = column, y = row, the
centre of the top-left pixel at 0,0), in the order of the flat result's
top-left, top-right, bottom-right, bottom-left corner, as the four points of
`cv2.getPerspectiveTransform` tutorials; they map to the centres of the
output's corner pixels. Without --size, the output's width and height are
the longer of the quad's top/bottom and left/right edges. Anti-aliased by
default (--filter anisotropic): a rectified photo is minified where the
document was near the camera's edge of view."""


def _add_output_options(parser: argparse.ArgumentParser, default_filter: str) -> None:
    parser.add_argument("--out", required=True, help="image file to write (.png, .jpg, .tif)")
    parser.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    parser.add_argument(
        "--filter", default=default_filter, choices=list(FILTER_SPECS), help=f"default {default_filter}"
    )
    parser.add_argument(
        "--bit-depth", type=int, default=8, choices=BIT_DEPTHS,
        help="bits per channel of --out (16: .tif, or greyscale .png)",
    )  # fmt: skip
    parser.add_argument(
        "--no-srgb", action="store_true",
        help="treat pixel values as linear (default: decode sRGB to linear before filtering, encode after)",
    )  # fmt: skip
    add_cache_options(parser)


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(
        prog="jaxtex", description="Differentiable texture mapping and image warping."
    )
    commands = top.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo = commands.add_parser("demo", help="write the gallery of the lecture, end to end, with a page")
    demo.add_argument("--out", default="jaxtex-demo", help="folder to write (default jaxtex-demo)")
    demo.add_argument("--force", action="store_true", help="overwrite files already in --out")
    demo.add_argument("--size", type=int, default=192, help="height of each picture in pixels (default 192)")
    add_cache_options(demo)

    rectify = commands.add_parser(
        "rectify", help="perspective-correct a photo from its four corners", description=RECTIFY_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    rectify.add_argument("image", help="the photograph")
    rectify.add_argument("--corners", required=True, help="x0,y0,x1,y1,x2,y2,x3,y3: TL, TR, BR, BL")
    rectify.add_argument("--size", help="WIDTHxHEIGHT of the result (default: from the quad's edges)")
    rectify.add_argument(
        "--refine", metavar="REFERENCE",
        help="a flat reference image to refine the homography against, photometrically (sets the size)",
    )  # fmt: skip
    _add_output_options(rectify, "anisotropic")

    warp = commands.add_parser("warp", help="warp an image by a homography dst_from_src")
    warp.add_argument("image", help="the source image")
    warp.add_argument("--H", help="h00,h01,h02,h10,h11,h12,h20,h21,h22: dst_from_src, row by row")
    warp.add_argument("--H-file", help="a text file holding the nine numbers of H, row by row")
    warp.add_argument("--size", required=True, help="WIDTHxHEIGHT of the result")
    _add_output_options(warp, "bilinear")
    return top


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit status (0, or 2 for a mistake the message explains)."""
    args = parser().parse_args(argv)
    from . import commands, demo  # after parsing: `--help` needs no JAX import

    try:
        use_cache(args)
        run = {"demo": demo.demo, "rectify": commands.rectify, "warp": commands.warp}[args.command]
        print(run(args))
    except (commands.UsageError, ImageFileError) as error:
        print(f"jaxtex {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    return 0
