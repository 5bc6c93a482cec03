"""Image files in and out, by imageio: 8-bit PNG/JPEG, 16-bit TIFF and greyscale PNG, sRGB decoded to linear.

Reading gives float32 `(H, W, C)` in [0, 1]: an n-bit integer value k
becomes k / (2ⁿ − 1) (`jaxtex.image_to_float`), then, unless `srgb=False`,
the sRGB transfer function is undone (IEC 61966-2-1, `jaxtex.srgb_to_linear`),
so that filtering averages light, not its encoding. Writing is the inverse:
encode, then clip and round to the nearest integer (`jaxtex.image_to_uint`);
every 8- and 16-bit value survives the round trip. A greyscale
file reads as one channel; an alpha channel is kept and is never sRGB-coded.

**What the installed plugins do faithfully** (tested in tests/test_cli.py):
16-bit TIFF in any channel count (tifffile); 16-bit greyscale PNG (Pillow).
Pillow reads a 16-bit colour PNG as 8-bit without a word and cannot write
one: reading such a file is refused (the PNG header's bit depth is checked
against what came back), and writing 16 bits to a colour `.png` is refused
with the TIFF suggestion.
"""

import pathlib

import jax
import numpy as np

from .._colour import linear_to_srgb, srgb_to_linear
from .._images import image_to_float, image_to_uint

# One program each rather than a compile per primitive on the first call.
_to_linear, _to_srgb = jax.jit(srgb_to_linear), jax.jit(linear_to_srgb)
_to_float = jax.jit(image_to_float)
_to_uint = jax.jit(image_to_uint, static_argnames="dtype")

BIT_DEPTHS = (8, 16)
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class ImageFileError(ValueError):
    """An image file that cannot be read or written as asked; the message is one line a person can act on."""


def _imageio():
    try:
        import imageio.v3 as iio
    except ImportError as error:
        raise ImageFileError("image files need imageio: pip install 'jaxtex[cli]'") from error
    return iio


def _png_bit_depth(path: pathlib.Path) -> int | None:
    """The bit depth in a PNG's IHDR chunk (byte 24), or None for another format."""
    with open(path, "rb") as f:
        head = f.read(26)
    return head[24] if head[:8] == _PNG_SIGNATURE and len(head) == 26 else None


def _colour_channels(channels: int) -> int:
    """How many leading channels are colour: all of grey or RGB; all but the alpha of grey+alpha or RGBA."""
    return channels if channels in (1, 3) else channels - 1


def check_writable(path: pathlib.Path, *, force: bool) -> None:
    """Refuse an existing `path` (unless `force`) or one whose folder is missing."""
    if path.exists() and not force:
        raise ImageFileError(f"{path} exists; pass --force to overwrite it")
    if not path.parent.is_dir():
        raise ImageFileError(f"{path}: folder {path.parent} does not exist")


def _decode(values: np.ndarray, srgb: bool) -> np.ndarray:
    colour = _colour_channels(values.shape[-1])
    if srgb:
        values = values.copy()
        values[..., :colour] = np.asarray(_to_linear(values[..., :colour]))
    return values


def read_image(path, *, srgb: bool = True) -> np.ndarray:
    """The image in file `path` as float32 `(H, W, C)` in [0, 1], linear unless `srgb=False`."""
    path = pathlib.Path(path)
    iio = _imageio()
    if not path.is_file():
        raise ImageFileError(f"{path}: no such file")
    try:
        raw = np.asarray(iio.imread(path))
    except Exception as error:  # imageio raises plugin-specific types for an unreadable file
        raise ImageFileError(f"{path}: not an image imageio can read ({type(error).__name__})") from error
    if raw.dtype == np.uint8 and _png_bit_depth(path) == 16:
        raise ImageFileError(
            f"{path}: a 16-bit colour PNG, which the installed Pillow reads as 8-bit; save it as 16-bit TIFF"
        )
    if raw.dtype not in (np.uint8, np.uint16):
        raise ImageFileError(f"{path}: {raw.dtype} pixels; expected 8- or 16-bit integers")
    if raw.ndim == 2:
        raw = raw[..., None]
    if raw.ndim != 3 or raw.shape[-1] not in (1, 2, 3, 4):
        raise ImageFileError(f"{path}: an image of shape {raw.shape}; expected (H, W) or (H, W, 1–4)")
    return _decode(np.asarray(_to_float(raw)), srgb)


def _encode(image: np.ndarray, srgb: bool, bit_depth: int) -> np.ndarray:
    image = np.asarray(image, np.float32)
    if image.ndim == 2:
        image = image[..., None]
    colour = _colour_channels(image.shape[-1])
    if srgb:
        image = image.copy()
        image[..., :colour] = np.asarray(_to_srgb(np.clip(image[..., :colour], 0.0, 1.0)))
    values = np.asarray(_to_uint(image, dtype=np.uint8 if bit_depth == 8 else np.uint16))
    return values[..., 0] if values.shape[-1] == 1 else values


def write_image(path, image, *, srgb: bool = True, bit_depth: int = 8, force: bool = False) -> None:
    """Write float `image` (`(H, W)` or `(H, W, C)`, linear unless `srgb=False`) to `path` at `bit_depth`.

    An existing file is kept unless `force=True`.
    """
    path = pathlib.Path(path)
    if bit_depth not in BIT_DEPTHS:
        raise ImageFileError(f"bit depth {bit_depth}; expected one of {BIT_DEPTHS}")
    suffix = path.suffix.lower()
    channels = 1 if np.ndim(image) == 2 else np.shape(image)[-1]
    if bit_depth == 16 and suffix in (".jpg", ".jpeg"):
        raise ImageFileError(f"{path}: JPEG holds 8 bits; write 16 bits to .tif or a greyscale .png")
    if bit_depth == 16 and suffix == ".png" and channels > 1:
        raise ImageFileError(f"{path}: the installed Pillow writes 16-bit PNG only in greyscale; use .tif")
    check_writable(path, force=force)
    iio = _imageio()
    try:
        iio.imwrite(path, _encode(image, srgb, bit_depth))
    except OSError as error:
        raise ImageFileError(f"{path}: cannot write ({error.strerror or error})") from error
    except (ValueError, TypeError) as error:
        raise ImageFileError(f"{path}: imageio cannot write this format ({error})") from error
