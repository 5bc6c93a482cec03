"""What a gradient of the bilinear warp costs, against the forward pass (issue 6, item 1).

The 1024²×3 float32 warp of `test_bench_warp.py` (same image, same H), and
the reverse-mode gradient of L = Σ warp² with respect to the image, to H,
and to both; each `jax.jit`-ed whole, so the gradient's time includes its
forward pass (as a training step's does). kornia's `warp_perspective` with
PyTorch autograd (forward + backward with respect to image and H) is the
peer. Ratios to the forward pass are in RESULTS.md.
"""

import jax
import jax.numpy as jnp
import kornia
import numpy as np
import pytest
import torch

import jaxtex
from test_bench_warp import SIZE, _homography

GROUP = "warp 1024x1024x3 f32 bilinear: forward vs gradient"
pytestmark = pytest.mark.benchmark(group=GROUP)


@pytest.fixture(scope="module")
def problem():
    image = np.random.default_rng(0).random((SIZE, SIZE, 3), dtype=np.float32)
    H = _homography(SIZE, [[60, 30], [980, 110], [1010, 990], [20, 900]])
    return dict(image=image, H=H, image_j=jnp.asarray(image), H_j=jnp.asarray(H))


def _loss(image, H):
    return jnp.sum(jaxtex.warp_backward(image, H, (SIZE, SIZE)) ** 2)


CASES = {
    "forward": jax.jit(lambda image, H: jaxtex.warp_backward(image, H, (SIZE, SIZE))),
    "grad image": jax.jit(jax.grad(_loss, argnums=0)),
    "grad H": jax.jit(jax.grad(_loss, argnums=1)),
    "grad image and H": jax.jit(jax.grad(_loss, argnums=(0, 1))),
}


@pytest.mark.parametrize("case", CASES)
def test_gradient_jaxtex(bench, problem, case):
    f, image, H = CASES[case], problem["image_j"], problem["H_j"]
    out = jax.block_until_ready(f(image, H))
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves(out))
    bench(lambda: jax.block_until_ready(f(image, H)), 20, f"jaxtex {case}")


def test_gradient_kornia(bench, problem):
    image = torch.from_numpy(problem["image"]).permute(2, 0, 1)[None].contiguous().requires_grad_(True)
    M = torch.from_numpy(problem["H"])[None].clone().requires_grad_(True)

    def run():
        image.grad = M.grad = None
        out = kornia.geometry.transform.warp_perspective(
            image, M, (SIZE, SIZE), mode="bilinear", padding_mode="zeros", align_corners=True
        )
        (out**2).sum().backward()
        return image.grad, M.grad

    grads = run()
    assert all(bool(torch.isfinite(g).all()) for g in grads)
    bench(run, 10, "kornia grad image and H")
