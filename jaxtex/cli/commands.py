"""`jaxtex rectify` and `jaxtex warp`: a photograph through a homography, from files to a file.

Both read with `files.read_image` (sRGB decoded to linear unless
`--no-srgb`), warp with `jaxtex.warp_backward` and write with
`files.write_image`. Their numbers are parsed here, so that every mistake
a person can make on the command line gets one line that says what to fix.
"""

import math
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

from .._alignment import align_images
from .._projective import quad_is_valid, quad_to_quad
from .._warp import warp_backward
from .files import check_writable, read_image, write_image


class UsageError(ValueError):
    """A command-line value that cannot be used; the message is one line."""


def parse_numbers(text: str, *, name: str, count: int) -> np.ndarray:
    """`count` comma-separated numbers of option `name`, float64."""
    try:
        values = [float(part) for part in text.split(",")]
    except ValueError:
        raise UsageError(f"{name} {text!r}: expected {count} comma-separated numbers") from None
    if len(values) != count:
        raise UsageError(f"{name} takes {count} comma-separated numbers, got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{name} {text!r}: every number must be finite")
    return np.asarray(values)


def parse_size(text: str) -> tuple[int, int]:
    """`WxH` → `(height, width)`, jaxtex's shape order."""
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.isdigit() and int(p) > 0 for p in parts):
        raise UsageError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 800x600")
    return int(parts[1]), int(parts[0])


def read_matrix_file(path) -> np.ndarray:
    """A 3×3 matrix from a text file: nine numbers, separated by commas, spaces or newlines."""
    path = pathlib.Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise UsageError(f"--H-file {path}: cannot read ({error.strerror or error})") from None
    return parse_numbers(",".join(text.replace(",", " ").split()), name=f"--H-file {path}", count=9)


def size_from_quad(corners: np.ndarray) -> tuple[int, int]:
    """`(height, width)` of the flat result: the longer of each pair of opposite edges, in pixels.

    The corner pixels' centres are `length` pixels apart, so the side holds
    `length + 1` pixels.
    """
    edge = lambda a, b: float(np.hypot(*(corners[a] - corners[b])))  # noqa: E731
    width = max(edge(0, 1), edge(3, 2))
    height = max(edge(0, 3), edge(1, 2))
    return max(1, round(height) + 1), max(1, round(width) + 1)


def output_corners(shape: tuple[int, int]) -> np.ndarray:
    """The centres of the corner pixels of an output of `shape`, in `quad_to_quad`'s order: TL, TR, BR, BL."""
    h, w = shape
    return np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], np.float64)


@jax.jit
def _corner_map(quad, out_corners):
    return quad_is_valid(quad), quad_to_quad(quad, out_corners)


def rectifying_homography(corners: np.ndarray, shape: tuple[int, int]) -> jnp.ndarray:
    """`out_from_photo`: the photo's quad `corners` onto the output's corner pixel centres, if convex."""
    valid, H = _corner_map(jnp.asarray(corners, jnp.float32), jnp.asarray(output_corners(shape), jnp.float32))
    if not bool(valid):
        raise UsageError(
            "--corners: the four corners do not form a convex quadrilateral (give them in the order "
            "top-left, top-right, bottom-right, bottom-left of the flat result, no three on a line)"
        )
    return H


def _write(args, image) -> None:
    write_image(
        args.out, np.asarray(image), srgb=not args.no_srgb, bit_depth=args.bit_depth, force=args.force
    )


def _check_output(args) -> None:
    """Refuse an existing output, or one in a missing folder, before the work, not after it."""
    check_writable(pathlib.Path(args.out), force=args.force)


def rectify(args) -> str:
    """Perspective-correct `args.image` from its four corners; refine photometrically on `--refine`."""
    _check_output(args)
    corners = parse_numbers(args.corners, name="--corners", count=8).reshape(4, 2)
    photo = read_image(args.image, srgb=not args.no_srgb)
    reference = None if args.refine is None else read_image(args.refine, srgb=not args.no_srgb)
    if reference is not None:
        shape = reference.shape[:2]
    else:
        shape = parse_size(args.size) if args.size else size_from_quad(corners)
    H = rectifying_homography(corners, shape)
    if reference is not None:
        if reference.shape[-1] != photo.shape[-1]:
            raise UsageError(
                f"--refine {args.refine}: {reference.shape[-1]} channels, the image {photo.shape[-1]}"
            )
        fit = align_images(jnp.asarray(reference), jnp.asarray(photo), init=H)
        H = jnp.where(jnp.any(fit.H != 0), fit.H, H)
    flat = warp_backward(jnp.asarray(photo), H, shape, filter=args.filter, wrap="clamp")
    _write(args, flat)
    return f"wrote {args.out}: {shape[1]}x{shape[0]}"


def warp(args) -> str:
    """Warp `args.image` by the homography `dst_from_src` given on the command line or in a file."""
    _check_output(args)
    if (args.H is None) == (args.H_file is None):
        raise UsageError("give the homography by exactly one of --H or --H-file")
    H = parse_numbers(args.H, name="--H", count=9) if args.H is not None else read_matrix_file(args.H_file)
    H = H.reshape(3, 3)
    if abs(np.linalg.det(H)) <= 1e-12 * np.linalg.norm(H) ** 3:
        raise UsageError("the homography is singular (its determinant is 0): it maps the image to a line")
    shape = parse_size(args.size)
    image = read_image(args.image, srgb=not args.no_srgb)
    out = warp_backward(jnp.asarray(image), jnp.asarray(H, jnp.float32), shape, filter=args.filter)
    _write(args, out)
    return f"wrote {args.out}: {shape[1]}x{shape[0]}"
