"""What a gradient of the bilinear warp costs, against the forward pass.

    .venv/bin/python benchmarks/test_bench_gradient.py [--quick]   # markdown table (run.py)
    .venv/bin/python -m pytest benchmarks/test_bench_gradient.py --benchmark-only

The 1024²×3 float32 warp of `test_bench_warp.py` (`common.warp_problem()`:
same image, same H), and the reverse-mode gradient of L = Σ warp² with
respect to the image, to H, and to both; each `jax.jit`-ed whole, so the
gradient's time includes its forward pass (as a training step's does).
kornia's `warp_perspective` with PyTorch autograd (forward + backward with
respect to image and H) is the peer. The check: every gradient is finite
(the forward warp itself is checked against the peers in `test_bench_warp.py`).

The image gradient's two formulations (`image_gradient=`, "auto" being
"scatter" on CPU) are timed on this warp and on the cases where many output
pixels tap one texel: a 16× magnification (64² → 1024², about 256 pixels per
texel) and a trilinear minification (1024² → 256², whose coarse levels'
texels are tapped by many pixels; the MIP filters' lookups take JAX's own
derivative, so the option does not apply there).
"""

import common
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from common import Case

import jaxtex

SIZE = common.WARP_SIZE
GROUP = "warp 1024x1024x3 f32 bilinear: forward vs gradient"


def _loss(image, H):
    return jnp.sum(jaxtex.warp_backward(image, H, (SIZE, SIZE)) ** 2)


def problem():
    image, H = common.warp_problem()
    return dict(image=image, H=H, image_j=jnp.asarray(image), H_j=jnp.asarray(H))


def check(problem, out):
    """Every array is finite; no extra cells."""
    leaves = [np.asarray(x) for x in jax.tree.leaves(out)]
    assert all(np.all(np.isfinite(x)) for x in leaves)
    return {}


def _jaxtex(f):
    return lambda p: common.ready(jax.jit(f), p["image_j"], p["H_j"])


def _kornia(p):
    import kornia
    import torch

    image = torch.from_numpy(p["image"]).permute(2, 0, 1)[None].contiguous().requires_grad_(True)
    M = torch.from_numpy(p["H"])[None].clone().requires_grad_(True)

    def run():
        image.grad = M.grad = None
        out = kornia.geometry.transform.warp_perspective(
            image, M, (SIZE, SIZE), mode="bilinear", padding_mode="zeros", align_corners=True
        )
        (out**2).sum().backward()
        return image.grad, M.grad

    return run


def _sorted_loss(image, H):
    return jnp.sum(jaxtex.warp_backward(image, H, (SIZE, SIZE), image_gradient="sorted") ** 2)


CASES = {
    "forward": Case("jaxtex", _jaxtex(lambda image, H: jaxtex.warp_backward(image, H, (SIZE, SIZE)))),
    "∂/∂image": Case("jaxtex", _jaxtex(jax.grad(_loss, argnums=0))),
    "∂/∂H": Case("jaxtex", _jaxtex(jax.grad(_loss, argnums=1))),
    "∂/∂(image, H)": Case("jaxtex", _jaxtex(jax.grad(_loss, argnums=(0, 1)))),
    "∂/∂image, sorted": Case("jaxtex", _jaxtex(jax.grad(_sorted_loss, argnums=0))),
    "kornia ∂/∂(image, H), autograd": Case(
        "kornia", _kornia, ("kornia", "torch"), lambda grads: [g.numpy() for g in grads]
    ),
}
ROUNDS = {"jaxtex": 20, "kornia": 10}

# The contention cases: (title, source size, output size, filter, H).
SMALL = 64
CONTENTION = {
    "16× magnification": (SMALL, SIZE, "bilinear", np.diag([SIZE / SMALL, SIZE / SMALL, 1.0])),
    "trilinear minification": (SIZE, SIZE // 4, "trilinear", np.diag([0.25, 0.25, 1.0])),
}


def contention_problem(name):
    source, _, _, H = CONTENTION[name]
    # Pixel centres: x_dst + ½ = s (x_src + ½).
    H = np.array(H, np.float32)
    H[:2, 2] = (H[0, 0] - 1) / 2
    return dict(image_j=jnp.asarray(common.random_image((source, source, 3))), H_j=jnp.asarray(H))


def contention_cases(name):
    _, out, filter, _ = CONTENTION[name]

    def loss(form):
        return lambda image, H: jnp.sum(
            jaxtex.warp_backward(image, H, (out, out), filter=filter, image_gradient=form) ** 2
        )

    def warp(image, H):
        return jaxtex.warp_backward(image, H, (out, out), filter=filter)

    cases = {
        "forward": Case("jaxtex", _jaxtex(warp)),
        "∂/∂image": Case("jaxtex", _jaxtex(jax.grad(loss("auto"), argnums=0))),
        "∂/∂image, sorted": Case("jaxtex", _jaxtex(jax.grad(loss("sorted"), argnums=0))),
    }
    return cases


@pytest.fixture(scope="module")
def warp():
    return problem()


@pytest.mark.benchmark(group=GROUP)
@pytest.mark.parametrize("name", CASES)
def test_gradient(bench, warp, name):
    bench(CASES[name], warp, check, ROUNDS[CASES[name].peer])


QUICK = ("forward", "∂/∂(image, H)", "kornia ∂/∂(image, H), autograd")  # --quick's cases


@pytest.mark.benchmark(group="warp gradients where taps contend")
@pytest.mark.parametrize("name", CONTENTION)
@pytest.mark.parametrize("case", ("forward", "∂/∂image", "∂/∂image, sorted"))
def test_contention(bench, name, case):
    cases = contention_cases(name)
    if case not in cases:
        pytest.skip(f"`image_gradient` does not apply to {CONTENTION[name][2]}")
    bench(cases[case], contention_problem(name), check, ROUNDS["jaxtex"])


def main():
    args = common.script_args(__doc__.split("\n")[0])
    cases = {name: case for name, case in CASES.items() if not args.quick or name in QUICK}
    print("\n".join(common.compare(f"{SIZE}²×3 float32 bilinear warp, L = Σ warp²", problem(), cases, check,
                                   rounds=args.rounds, baseline="forward", unit="forward")))  # fmt: skip
    for name, (source, out, filter, _) in CONTENTION.items():
        title = f"{name}: {source}²×3 → {out}² float32 {filter} warp, L = Σ warp²"
        print("\n".join(common.compare(title, contention_problem(name), contention_cases(name), check,
                                       rounds=args.rounds, baseline="forward", unit="forward")))  # fmt: skip


if __name__ == "__main__":
    main()
