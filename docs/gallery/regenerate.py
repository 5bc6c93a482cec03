"""Regenerate the gallery's pictures: docs/gallery/demo/ by `jaxtex demo`, docs/gallery/*.png by the examples.

`jaxtex demo --size 160` writes the lecture's pictures into docs/gallery/demo/
(its index.html is not kept: docs/gallery.md is the page).

Each script of examples/ runs as a user runs it, into a temporary folder,
with the examples' compilation cache (`--cache-dir`, default ~/.cache/jaxtex);
each picture it writes is reduced by 2×2 box averaging (the shading
gallery's small renders are kept as they are) and written here as
NAME.png, the name the script gives it. The README and docs/gallery.md show
these files; the test of the examples checks that each picture an example
writes has its gallery file, of the same aspect ratio.

    .venv/bin/python docs/gallery/regenerate.py [--cache-dir FOLDER | --no-cache]
"""

import argparse
import pathlib
import subprocess
import sys
import tempfile

import imageio.v3 as iio
import numpy as np
import skimage.transform

HERE = pathlib.Path(__file__).resolve().parent
EXAMPLES = HERE.parent.parent / "examples"
# script → (the option naming its output, the pictures it writes, the box factor)
PICTURES = {
    "warp_photo": ("--out", ["warp_photo.png"], 2),
    "fit_correspondences": ("--out", ["fit_correspondences.png"], 2),
    "align_photos": ("--out", ["align_photos.png"], 2),
    "fit_cylinder_label": ("--out", ["fit_cylinder_label.png"], 2),
    "shading_gallery": (
        "--out-dir",
        ["surfaces.png", "bump.png", "mirror.png", "bump_vs_displacement.png"],
        1,
    ),
}


DEMO_SIZE = 160


def demo(tmp: pathlib.Path, cache: list[str]) -> None:
    """`jaxtex demo` into a temporary folder; its pictures copied to demo/."""
    out = tmp / "demo"
    command = [sys.executable, "-m", "jaxtex", "demo", "--out", str(out), "--size", str(DEMO_SIZE), *cache]
    subprocess.run(command, check=True, cwd=HERE.parent.parent)
    (HERE / "demo").mkdir(exist_ok=True)
    for picture in sorted(out.glob("*.png")):
        (HERE / "demo" / picture.name).write_bytes(picture.read_bytes())
        print(f"wrote {HERE / 'demo' / picture.name}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache-dir", help="the examples' compilation cache folder")
    parser.add_argument("--no-cache", action="store_true", help="compile everything afresh")
    args = parser.parse_args()
    cache = ["--no-cache"] if args.no_cache else ["--cache-dir", args.cache_dir] if args.cache_dir else []
    with tempfile.TemporaryDirectory() as tmp:
        demo(pathlib.Path(tmp), cache)
        for script, (option, pictures, factor) in PICTURES.items():
            out = pathlib.Path(tmp) / script
            out.mkdir()
            target = out if option == "--out-dir" else out / pictures[0]
            command = [sys.executable, str(EXAMPLES / f"{script}.py"), option, str(target), *cache]
            subprocess.run(command, check=True, cwd=EXAMPLES)
            for picture in pictures:
                image = iio.imread(out / picture).astype(np.float64)
                if factor > 1:
                    h, w = (s - s % factor for s in image.shape[:2])
                    image = skimage.transform.downscale_local_mean(image[:h, :w], (factor, factor, 1))
                iio.imwrite(HERE / picture, np.round(image).clip(0, 255).astype(np.uint8))
                print(f"wrote {HERE / picture}")


if __name__ == "__main__":
    main()
