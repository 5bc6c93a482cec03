"""The box MIP chain of a 1024²×3 float32 image: jaxtex vs OpenCV.

    .venv/bin/python benchmarks/test_bench_mipmap.py [--quick]   # markdown table (run.py)
    .venv/bin/python -m pytest benchmarks/test_bench_mipmap.py --benchmark-only

Both compute the same levels — each texel the mean of the 2×2 texels below
it, down to 1×1 — which the check asserts. `jaxtex.build_mipmap` also packs
all levels, level 0 included, into one buffer (so that a lookup at a
per-pixel level is one gather per tap), a copy of 16 MB that OpenCV's list of
levels does not make; the third case times OpenCV plus that same packing,
so the table shows both the like-for-like and the packed comparison.
"""

import common
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from common import Case

import jaxtex

SIZE = 1024
GROUP = "MIP chain 1024x1024x3 f32 (2x2 box)"
ROUNDS = {"jaxtex": 100, "opencv": 200}


def _opencv_levels(image):
    import cv2

    levels = [image]
    while levels[-1].shape[:2] != (1, 1):
        h, w = levels[-1].shape[:2]
        levels.append(cv2.resize(levels[-1], (max(1, w // 2), max(1, h // 2)), interpolation=cv2.INTER_AREA))
    return levels


def _packed(levels):
    return np.concatenate([level.reshape(-1, level.shape[2]) for level in levels])


def problem():
    image = common.random_image((SIZE, SIZE, 3))
    build = jax.jit(lambda im: jaxtex.build_mipmap(im).buffer)
    image_j = jnp.asarray(image)
    return dict(image=image, image_j=image_j, build=build, reference=np.asarray(build(image_j)))


def check(problem, packed):
    """The packed levels equal jaxtex's buffer; no extra cells."""
    np.testing.assert_allclose(np.asarray(packed), problem["reference"], atol=1e-6)
    return {}


CASES = {
    "`build_mipmap`": Case("jaxtex", lambda p: common.ready(p["build"], p["image_j"])),
    "`cv2.resize(INTER_AREA)` per level": Case(
        "opencv", lambda p: lambda: _opencv_levels(p["image"]), ("cv2",), _packed
    ),
    "`cv2.resize` per level + packing": Case(
        "opencv", lambda p: lambda: _packed(_opencv_levels(p["image"])), ("cv2",)
    ),
}


@pytest.fixture(scope="module")
def pyramid():
    return problem()


@pytest.mark.benchmark(group=GROUP)
@pytest.mark.parametrize("name", CASES)
def test_mipmap(bench, pyramid, name):
    bench(CASES[name], pyramid, check, ROUNDS[CASES[name].peer])


def main():
    args = common.script_args(__doc__.split("\n")[0])
    title, opencv = f"{SIZE}²×3 float32, 2×2 box down to 1×1", "`cv2.resize(INTER_AREA)` per level"
    lines = common.compare(
        title, problem(), CASES, check, rounds=args.rounds, baseline=opencv, unit="OpenCV levels"
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
