"""Every script in examples/ runs, prints what it promises and writes its pictures.

Each runs in a fresh interpreter, as a user runs it (`python examples/X.py
--out FILE`), writing into a temporary folder; the pictures are read back
with imageio (installed with scikit-image) to check they are images of the
layout the script describes. About 80 s in all on 2 cores, mostly the
fitting examples' compilation.
"""

import pathlib
import subprocess
import sys

import imageio.v3 as iio
import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"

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


@pytest.mark.parametrize("name", CASES)
def test_example_runs_and_writes_its_pictures(name, tmp_path):
    extra, pictures, word = CASES[name]
    where = ["--out-dir", str(tmp_path)] if name == "shading_gallery" else ["--out", str(tmp_path / "out.png")]
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / f"{name}.py"), *where, *extra],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert word in done.stdout, done.stdout
    for picture in pictures:
        image = iio.imread(tmp_path / picture)
        assert image.ndim == 3 and image.shape[0] >= 32 and image.shape[1] >= 32, (picture, image.shape)
        assert image.std() > 0, f"{picture} is blank"
