"""The command line (`jaxtex.cli`): image files, rectify and warp end to end, and its one-line errors.

`jaxtex demo` runs in .ci/run (it compiles every stage of the gallery);
here its page and argument checks are tested, which compile nothing.
"""

import struct
import zlib

import imageio.v3 as iio
import numpy as np
import pytest
import skimage.data
import skimage.transform

from jaxtex.cli import main
from jaxtex.cli.commands import output_corners, size_from_quad
from jaxtex.cli.demo import Picture, page_html
from jaxtex.cli.files import ImageFileError, read_image, write_image

NO_CACHE = ["--no-cache"]


def run(capsys, *argv):
    """(exit status, stdout, stderr) of `jaxtex ARGV` in this process."""
    status = main([*argv])
    out, err = capsys.readouterr()
    return status, out, err


# ------------------------------------------------------------------ files


def test_8_bit_png_round_trips_every_value_through_srgb(tmp_path):
    values = np.arange(256, dtype=np.uint8).reshape(16, 16, 1).repeat(3, axis=-1)
    iio.imwrite(tmp_path / "a.png", values)
    linear = read_image(tmp_path / "a.png")
    assert linear.dtype == np.float32 and linear.shape == (16, 16, 3)
    # sRGB decoding: the middle grey 128 is about 0.216 in linear light
    np.testing.assert_allclose(linear[8, 0, 0], 0.2158605, rtol=1e-5)
    write_image(tmp_path / "b.png", linear)
    np.testing.assert_array_equal(iio.imread(tmp_path / "b.png"), values)


@pytest.mark.parametrize("channels", [1, 3, 4])
def test_16_bit_tiff_round_trips_every_value(tmp_path, channels):
    values = np.arange(65536, dtype=np.uint32).astype(np.uint16).reshape(256, 256, 1).repeat(channels, -1)
    iio.imwrite(tmp_path / "a.tif", values[..., 0] if channels == 1 else values)
    image = read_image(tmp_path / "a.tif")
    write_image(tmp_path / "b.tif", image, bit_depth=16)
    back = iio.imread(tmp_path / "b.tif")
    np.testing.assert_array_equal(back, values[..., 0] if channels == 1 else values)


def test_16_bit_greyscale_png_round_trips(tmp_path):
    values = np.arange(0, 65536, 7, dtype=np.uint32).astype(np.uint16)[: 96 * 97].reshape(96, 97)
    iio.imwrite(tmp_path / "a.png", values)
    assert iio.imread(tmp_path / "a.png").dtype == np.uint16  # the plugin keeps the 16 bits
    write_image(tmp_path / "b.png", read_image(tmp_path / "a.png", srgb=False), srgb=False, bit_depth=16)
    np.testing.assert_array_equal(iio.imread(tmp_path / "b.png"), values)


def _png_16_bit_rgb(path, values):
    """A 16-bit RGB PNG written byte by byte (colour type 2, bit depth 16), independent of any plugin."""

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    h, w, _ = values.shape
    rows = b"".join(b"\x00" + values[i].astype(">u2").tobytes() for i in range(h))
    header = struct.pack(">IIBBBBB", w, h, 16, 2, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(rows))
        + chunk(b"IEND", b"")
    )


def test_a_16_bit_colour_png_is_refused_rather_than_read_as_8_bit(tmp_path):
    path = tmp_path / "deep.png"
    _png_16_bit_rgb(path, np.full((4, 5, 3), 40000, np.uint16))
    with pytest.raises(ImageFileError, match=r"16-bit colour PNG.*TIFF"):
        read_image(path)
    with pytest.raises(ImageFileError, match=r"greyscale.*tif"):
        write_image(tmp_path / "out.png", np.zeros((4, 5, 3)), bit_depth=16)
    with pytest.raises(ImageFileError, match="JPEG holds 8 bits"):
        write_image(tmp_path / "out.jpg", np.zeros((4, 5, 3)), bit_depth=16)


def test_jpeg_reads_as_8_bit_colour(tmp_path):
    photo = skimage.data.astronaut()[::8, ::8]
    iio.imwrite(tmp_path / "a.jpg", photo)
    image = read_image(tmp_path / "a.jpg", srgb=False)
    assert image.shape == photo.shape
    np.testing.assert_allclose(image, iio.imread(tmp_path / "a.jpg") / 255, atol=1e-7)  # JPEG is lossy


def test_files_refuse_to_overwrite_and_name_the_problem(tmp_path):
    write_image(tmp_path / "a.png", np.zeros((2, 2, 3)))
    with pytest.raises(ImageFileError, match="exists; pass --force"):
        write_image(tmp_path / "a.png", np.ones((2, 2, 3)))
    write_image(tmp_path / "a.png", np.ones((2, 2, 3)), force=True)
    assert iio.imread(tmp_path / "a.png").min() == 255
    with pytest.raises(ImageFileError, match="does not exist"):
        write_image(tmp_path / "no" / "a.png", np.zeros((2, 2, 3)))
    (tmp_path / "text.png").write_text("not an image")
    with pytest.raises(ImageFileError, match="not an image"):
        read_image(tmp_path / "text.png")
    with pytest.raises(ImageFileError, match="no such file"):
        read_image(tmp_path / "missing.png")


# -------------------------------------------------------------- rectify


def test_size_follows_the_quads_longer_edges():
    corners = np.array([[10, 10], [110, 20], [100, 70], [20, 60]], float)
    # top 100.50, bottom 80.62 → width round(100.50) + 1; left and right 50.99 → height 51 + 1
    assert size_from_quad(corners) == (52, 101)
    np.testing.assert_array_equal(output_corners((3, 4)), [[0, 0], [3, 0], [3, 2], [0, 2]])


def _marked_flat(shape=(96, 128)):
    """A flat 'document': the astronaut with four bright blobs at known pixel positions."""
    flat = skimage.transform.resize(skimage.data.astronaut(), shape, anti_aliasing=True) * 0.5
    marks = np.array([[20.0, 15.0], [105.0, 18.0], [100.0, 80.0], [25.0, 75.0]])  # (x, y)
    y, x = np.mgrid[0 : shape[0], 0 : shape[1]]
    for mx, my in marks:
        flat += 0.5 * np.exp(-((x - mx) ** 2 + (y - my) ** 2) / (2 * 1.5**2))[..., None]
    return np.clip(flat, 0, 1), marks


def _blob_centre(image, guess, radius=5):
    """The brightness-weighted centroid of the blob near `guess` (x, y), background removed."""
    gx, gy = np.round(guess).astype(int)
    patch = image[gy - radius : gy + radius + 1, gx - radius : gx + radius + 1].mean(axis=-1)
    weight = np.clip(patch - np.median(patch), 0, None) ** 2
    y, x = np.mgrid[-radius : radius + 1, -radius : radius + 1]
    return np.array([gx + (weight * x).sum() / weight.sum(), gy + (weight * y).sum() / weight.sum()])


def test_rectify_corrects_a_photo_warped_by_a_known_homography(tmp_path, capsys):
    flat, marks = _marked_flat()
    h, w = flat.shape[:2]
    # photo_from_flat, a perspective view; the photo is made by scikit-image, not jaxtex
    src = output_corners((h, w))
    dst = np.array([[31.0, 22.0], [181.0, 40.0], [170.0, 150.0], [18.0, 128.0]])
    true = skimage.transform.ProjectiveTransform(
        skimage.transform.ProjectiveTransform.from_estimate(src, dst).params
    )
    photo = skimage.transform.warp(flat, true.inverse, output_shape=(170, 200), order=3)
    iio.imwrite(tmp_path / "photo.png", (np.clip(photo, 0, 1) * 255).round().astype(np.uint8))
    corners = ",".join(f"{v:.2f}" for v in dst.reshape(-1))  # what a person reads off the photo
    out = tmp_path / "flat.png"
    status, stdout, _ = run(
        capsys, "rectify", str(tmp_path / "photo.png"), "--corners", corners, "--size", f"{w}x{h}",
        "--out", str(out), *NO_CACHE,
    )  # fmt: skip
    assert status == 0 and "wrote" in stdout
    rectified = iio.imread(out) / 255
    assert rectified.shape == (h, w, 3)
    found = np.array([_blob_centre(rectified, m) for m in marks])
    expected = np.array([_blob_centre(flat, m) for m in marks])  # the same estimator on the original
    assert np.abs(found - expected).max() < 0.5


def test_rectify_refine_corrects_corners_read_three_pixels_off(tmp_path, capsys):
    flat, marks = _marked_flat((48, 64))
    marks = marks / 2
    h, w = flat.shape[:2]
    dst = np.array([[15.0, 11.0], [90.0, 20.0], [85.0, 75.0], [9.0, 64.0]])
    true = skimage.transform.ProjectiveTransform.from_estimate(output_corners((h, w)), dst)
    photo = skimage.transform.warp(flat, true.inverse, output_shape=(85, 100), order=3)
    iio.imwrite(tmp_path / "photo.png", (np.clip(photo, 0, 1) * 255).round().astype(np.uint8))
    iio.imwrite(tmp_path / "flat.png", (flat * 255).round().astype(np.uint8))
    off = dst + np.array([[3.0, -2.0], [-2.5, 3.0], [3.0, 2.5], [-3.0, -2.0]])  # clicked carelessly
    corners = ",".join(f"{v:.2f}" for v in off.reshape(-1))
    expected = np.array([_blob_centre(flat, m, radius=3) for m in marks])
    errors = []
    for refine in ([], ["--refine", str(tmp_path / "flat.png")]):
        out = tmp_path / f"out{len(refine)}.png"
        argv = ["rectify", str(tmp_path / "photo.png"), "--corners", corners, "--size", f"{w}x{h}"]
        status, _, _ = run(capsys, *argv, "--filter", "bilinear", *refine, "--out", str(out), *NO_CACHE)
        assert status == 0
        found = np.array([_blob_centre(iio.imread(out) / 255, m, radius=3) for m in marks])
        errors.append(np.abs(found - expected).max())
    assert errors[0] > 1.0 and errors[1] < 0.5, errors


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--corners", "1,2,3"], "--corners takes 8 comma-separated numbers, got 3"),
        (["--corners", "a,b,c,d,e,f,g,h"], "expected 8 comma-separated numbers"),
        (["--corners", "0,0,10,10,20,20,0,20"], "do not form a convex quadrilateral"),
        (["--corners", "0,0,9,0,9,9,0,9", "--size", "9by9"], "WIDTHxHEIGHT"),
    ],
)
def test_rectify_mistakes_are_one_line_and_exit_2(tmp_path, capsys, argv, message):
    write_image(tmp_path / "photo.png", np.zeros((12, 12, 3)))
    status, _, err = run(capsys, "rectify", str(tmp_path / "photo.png"), *argv, "--out",
                         str(tmp_path / "out.png"), *NO_CACHE)  # fmt: skip
    assert status == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_file_mistakes_are_one_line_and_exit_2(tmp_path, capsys):
    write_image(tmp_path / "photo.png", np.zeros((12, 12, 3)))
    (tmp_path / "bad.png").write_text("no")
    corners = ["--corners", "0,0,11,0,11,11,0,11"]
    cases = [
        (["rectify", str(tmp_path / "bad.png"), *corners, "--out", str(tmp_path / "o.png")], "not an image"),
        (["rectify", str(tmp_path / "photo.png"), *corners, "--out", str(tmp_path / "photo.png")], "--force"),
        (["rectify", str(tmp_path / "photo.png"), *corners, "--out", str(tmp_path / "x" / "o.png")],
         "does not exist"),
        (["warp", str(tmp_path / "photo.png"), "--H", "1,0,0,0,1,0,0,0,0", "--size", "4x4", "--out",
          str(tmp_path / "o.png")], "singular"),
        (["warp", str(tmp_path / "photo.png"), "--size", "4x4", "--out", str(tmp_path / "o.png")],
         "exactly one of --H or --H-file"),
    ]  # fmt: skip
    for argv, message in cases:
        status, _, err = run(capsys, *argv, *NO_CACHE)
        assert status == 2, argv
        assert message in err and err.count("\n") == 1 and "Traceback" not in err, (argv, err)


def test_warp_by_a_matrix_file_shifts_the_image(tmp_path, capsys):
    image = np.random.default_rng(0).random((8, 10, 3)).astype(np.float32)
    write_image(tmp_path / "a.tif", image, srgb=False, bit_depth=16)
    (tmp_path / "H.txt").write_text("1 0 2\n0 1 1\n0 0 1\n")
    status, _, _ = run(
        capsys, "warp", str(tmp_path / "a.tif"), "--H-file", str(tmp_path / "H.txt"), "--size", "10x8",
        "--no-srgb", "--bit-depth", "16", "--out", str(tmp_path / "b.tif"), *NO_CACHE,
    )  # fmt: skip
    assert status == 0
    moved = read_image(tmp_path / "b.tif", srgb=False)
    # dst = src + (2, 1): destination pixel (x, y) shows source (x − 2, y − 1)
    np.testing.assert_allclose(moved[1:, 2:], image[:-1, :-2], atol=2e-5)


def test_help_needs_no_jax_work(capsys):
    for argv in (["--help"], ["rectify", "--help"]):
        with pytest.raises(SystemExit) as exit_:
            main(argv)
        assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "top-left, top-right, bottom-right, bottom-left" in out


# ----------------------------------------------------------------- demo


def test_demo_page_links_every_picture_and_escapes_captions():
    pictures = [
        Picture("a", "A <b>", "x & y", np.zeros((2, 2, 3))),
        Picture("b", "B", "z", np.zeros((2, 2, 3))),
    ]
    page = page_html(pictures)
    assert 'src="a.png"' in page and 'src="b.png"' in page
    assert "A &lt;b&gt;" in page and "x &amp; y" in page


def test_demo_refuses_to_overwrite_a_demo(tmp_path, capsys):
    (tmp_path / "index.html").write_text("old")
    status, _, err = run(capsys, "demo", "--out", str(tmp_path), *NO_CACHE)
    assert status == 2 and "--force" in err
    assert (tmp_path / "index.html").read_text() == "old"


def test_python_dash_m_jaxtex_exits_2_on_a_mistake(tmp_path):
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-m", "jaxtex", "warp", str(tmp_path / "missing.png"), "--H", "1,0,0,0,1,0,0,0,1",
         "--size", "4x4", "--out", str(tmp_path / "o.png"), "--no-cache"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip().endswith("missing.png: no such file") and "Traceback" not in done.stderr
