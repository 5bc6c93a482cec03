"""Every script in examples/ runs, prints what it promises and writes its pictures.

Each runs in a fresh interpreter, as a user runs it (`python examples/X.py
--out FILE`), writing into a temporary folder; the pictures are read back
with imageio (installed with scikit-image) to check they are images of the
layout the script describes, and that the reduced copy of each in
docs/gallery/ (shown by the README and the site) has that layout too.
80–170 s of compiling in all on this machine, mostly the fitting
examples', so the scripts run beside the other tests (`tests/background.py`).
"""

import functools
import pathlib
import sys

import background
import imageio.v3 as iio
import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"
# The README's and the site's reduced copies of the pictures (docs/gallery/regenerate.py).
GALLERY = EXAMPLES.parent / "docs" / "gallery"

# script → (extra arguments, pictures it writes, a word its report must contain)
CASES = {
    "warp_photo": ([], ["out.png"], "dst_from_src"),
    "fit_correspondences": ([], ["out.png"], "px"),
    "align_photos": ([], ["out.png"], "px"),
    "fit_cylinder_label": ([], ["out.png"], "px"),
    "shading_gallery": (
        ["--size", "48"],
        ["surfaces.png", "bump.png", "mirror.png", "bump_vs_displacement.png"],
        "wrote",
    ),
}


def command(name, workdir):
    """The user's command line for example `name`, writing into `workdir`."""
    extra, _, _ = CASES[name]
    where = ["--out-dir", str(workdir)] if name == "shading_gallery" else ["--out", str(workdir / "out.png")]
    # A compilation cache of its own: the test neither reads nor fills the user's.
    cache = ["--cache-dir", str(workdir / "jax-cache")]
    return [sys.executable, str(EXAMPLES / f"{name}.py"), *where, *cache, *extra], None


def gallery_file(name, picture):
    """The gallery's copy of example `name`'s `picture`: named after the script, or as the script names it."""
    return GALLERY / (picture if name == "shading_gallery" else f"{name}.png")


def marked(name):
    return pytest.param(name, marks=pytest.mark.background.with_args(functools.partial(command, name)))


@pytest.mark.parametrize("name", [marked(name) for name in CASES])
def test_example_runs_and_writes_its_pictures(name, request):
    _, pictures, word = CASES[name]
    done = background.outcome(request)
    assert done.returncode == 0, done.stdout + done.stderr
    assert word in done.stdout, done.stdout
    for picture in pictures:
        image = iio.imread(done.workdir / picture)
        assert image.ndim == 3 and image.shape[0] >= 32 and image.shape[1] >= 32, (picture, image.shape)
        assert image.std() > 0, f"{picture} is blank"
        # The committed copy shows the same layout: a picture that changed shape needs regenerating.
        copy = iio.imread(gallery_file(name, picture))
        ratio, copy_ratio = image.shape[1] / image.shape[0], copy.shape[1] / copy.shape[0]
        assert abs(copy_ratio / ratio - 1) < 0.02, (
            f"{gallery_file(name, picture)} is {copy.shape}, {picture} is {image.shape}: "
            "rerun docs/gallery/regenerate.py"
        )
