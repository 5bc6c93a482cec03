"""The box MIP chain of a 1024²×3 float32 image: jaxtex vs OpenCV (issue 6, item 2).

Both compute the same levels — each texel the mean of the 2×2 texels below
it, down to 1×1 — which the first check asserts. `jaxtex.build_mipmap` also
packs all levels, level 0 included, into one buffer (so that a lookup at a
per-pixel level is one gather per tap), a copy of 16 MB that OpenCV's list of
levels does not make; the third entry times OpenCV plus that same packing,
so the table shows both the like-for-like and the packed comparison.
"""

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxtex

SIZE = 1024
GROUP = "MIP chain 1024x1024x3 f32 (2x2 box)"
pytestmark = pytest.mark.benchmark(group=GROUP)


def _opencv_levels(image):
    levels = [image]
    while levels[-1].shape[:2] != (1, 1):
        h, w = levels[-1].shape[:2]
        levels.append(cv2.resize(levels[-1], (max(1, w // 2), max(1, h // 2)), interpolation=cv2.INTER_AREA))
    return levels


def _opencv_packed(image):
    return np.concatenate([level.reshape(-1, level.shape[2]) for level in _opencv_levels(image)])


@pytest.fixture(scope="module")
def pyramid():
    image = np.random.default_rng(0).random((SIZE, SIZE, 3), dtype=np.float32)
    build = jax.jit(lambda im: jaxtex.build_mipmap(im).buffer)
    image_j = jnp.asarray(image)
    packed = np.asarray(build(image_j))  # also compiles
    np.testing.assert_allclose(packed, _opencv_packed(image), atol=1e-6)
    return dict(image=image, image_j=image_j, build=build)


def test_mipmap_jaxtex(bench, pyramid):
    build, image = pyramid["build"], pyramid["image_j"]
    bench(lambda: build(image).block_until_ready(), 100, "jaxtex")


def test_mipmap_opencv(bench, pyramid):
    image = pyramid["image"]
    bench(lambda: _opencv_levels(image), 200, "opencv")


def test_mipmap_opencv_packed(bench, pyramid):
    image = pyramid["image"]
    bench(lambda: _opencv_packed(image), 200, "opencv + packing")
