"""Homographies in bulk: 10,000 quads → H, and 10,000 DLT problems of 4 and 50 points.

    .venv/bin/python benchmarks/test_bench_homography.py [--quick]   # markdown tables (run.py)
    .venv/bin/python -m pytest benchmarks/test_bench_homography.py --benchmark-only

Peers compute the same map (`dst_from_src`, (x, y) pixels, scaled so that
H[2, 2] = 1): each case is checked to map test points where jaxtex's H maps
them, then timed.

- quad → quad: `jax.vmap(jaxtex.quad_to_quad)` (closed form), kornia's batched
  `get_perspective_transform` (also a closed form), and a loop of
  `cv2.getPerspectiveTransform` (an 8×8 solve per quad).
- points → H: `jax.vmap(jaxtex.homography_from_points)` (normalized DLT: at
  4 points without weights the closed form of `quad_to_quad`; else the null
  vector from the normal matrix's moments, a gauge solve and refinement from
  the points' residuals), kornia's batched `find_homography_dlt` with
  `solver="svd"` (the same estimator) and its default `"lu"` (h33 = 1 fixed,
  cheaper), and a loop of `cv2.findHomography(method=0)` (least squares over
  all points, then Levenberg–Marquardt refinement). Data are exact
  correspondences, so all estimators agree.

Known XLA:CPU pitfall: vmapped batched linalg (`eigh`, `solve`) has been seen
to deadlock at batch ≥ 8192; the DLT no longer calls any (its small solves
are unrolled arithmetic), so a hang here is a regression of that.
"""

import common
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from common import Case

import jaxtex

BATCH = 10_000
_SQUARE = np.array([[0, 0], [511, 0], [511, 511], [0, 511]], np.float64)
TOL_PX = 1e-2  # float32, coordinates up to ~600 px
GROUP_QUADS = "10,000 quads -> H (f32)"


def _convex(quads):
    """Strictly convex (all turns of one sign), in numpy: independent of jaxtex.quad_is_valid."""
    edges = np.roll(quads, -1, axis=1) - quads
    nxt = np.roll(edges, -1, axis=1)
    cross = edges[..., 0] * nxt[..., 1] - edges[..., 1] * nxt[..., 0]
    return np.all(cross > 1.0, axis=1) | np.all(cross < -1.0, axis=1)


def check(problem, H):
    """H maps the problem's test points where jaxtex's H does; no extra cells."""
    points, reference = problem["points"], problem["reference"]
    err = np.abs(common.map_points(np.asarray(H), points) - common.map_points(reference, points)).max()
    assert err < TOL_PX, err
    return {}


def _torch(problem):
    import torch

    return torch.from_numpy(problem["src"]), torch.from_numpy(problem["dst"])


def _tensor(t):
    return t.numpy()


# ---------------------------------------------------------------- quad → quad


def quads_problem(batch=BATCH):
    rng = np.random.default_rng(2)

    def draw():
        q = _SQUARE + rng.uniform(-120, 120, (3 * batch, 4, 2))
        return q[_convex(q)][:batch].astype(np.float32)

    src, dst = draw(), draw()
    assert len(src) == len(dst) == batch
    f = jax.jit(jax.vmap(jaxtex.quad_to_quad))
    src_j, dst_j = jnp.asarray(src), jnp.asarray(dst)
    reference = np.asarray(f(src_j, dst_j))
    # The corners must land on the destination corners; test points: corners and centroid.
    assert np.abs(common.map_points(reference, src.astype(np.float64)) - dst).max() < TOL_PX
    points = np.concatenate([src, src.mean(axis=1, keepdims=True)], axis=1).astype(np.float64)
    return dict(src=src, dst=dst, f=f, src_j=src_j, dst_j=dst_j, reference=reference, points=points)


def _kornia_quads(p):
    import kornia
    import torch

    src, dst = _torch(p)  # (B, 4, 2) float32

    def run():
        with torch.inference_mode():
            return kornia.geometry.transform.get_perspective_transform(src, dst)

    return run


def _opencv_quads(p):
    import cv2

    src, dst = p["src"], p["dst"]
    return lambda: np.stack([cv2.getPerspectiveTransform(s, d) for s, d in zip(src, dst)])


QUADS = {
    "`vmap(quad_to_quad)`": Case("jaxtex", lambda p: common.ready(p["f"], p["src_j"], p["dst_j"])),
    "`get_perspective_transform`": Case("kornia", _kornia_quads, ("kornia", "torch"), _tensor),
    "loop of `cv2.getPerspectiveTransform`": Case("opencv", _opencv_quads, ("cv2",)),
}
QUAD_ROUNDS = {"jaxtex": 200, "kornia": 200, "opencv": 30}


# ---------------------------------------------------------------- points → H (DLT)


def dlt_problem(n, batch=BATCH):
    """`batch` exact correspondence sets of n points through random perspective H (w > 0 throughout)."""
    rng = np.random.default_rng(3 + n)
    # Four random points are often nearly collinear: for n = 4, jittered square corners.
    square = _SQUARE + rng.uniform(-120, 120, (batch, 4, 2))
    src = square if n == 4 else rng.uniform(0, 512, (batch, n, 2))
    H = np.eye(3) + rng.normal(0, 0.1, (batch, 3, 3))
    H[:, 2, :2] = rng.uniform(-3e-4, 3e-4, (batch, 2))
    H[:, :2, 2] = rng.uniform(-50, 50, (batch, 2))
    src, dst = src.astype(np.float32), common.map_points(H, src).astype(np.float32)
    f = jax.jit(jax.vmap(jaxtex.homography_from_points))
    src_j, dst_j = jnp.asarray(src), jnp.asarray(dst)
    reference = np.asarray(f(src_j, dst_j))
    assert np.abs(common.map_points(reference, src.astype(np.float64)) - dst).max() < TOL_PX
    return dict(n=n, src=src, dst=dst, f=f, src_j=src_j, dst_j=dst_j, reference=reference,
                points=src.astype(np.float64))  # fmt: skip


def _kornia_dlt(solver):
    def build(p):
        import kornia
        import torch

        src, dst = _torch(p)

        def run():
            with torch.inference_mode():
                return kornia.geometry.homography.find_homography_dlt(src, dst, solver=solver)

        return run

    return build


def _opencv_dlt(p):
    import cv2

    src, dst = p["src"], p["dst"]
    return lambda: np.stack([cv2.findHomography(s, d, method=0)[0] for s, d in zip(src, dst)])


DLT = {
    "`vmap(homography_from_points)`": Case("jaxtex", lambda p: common.ready(p["f"], p["src_j"], p["dst_j"])),
    '`find_homography_dlt(solver="svd")`': Case("kornia", _kornia_dlt("svd"), ("kornia", "torch"), _tensor),
    '`find_homography_dlt(solver="lu")`': Case("kornia", _kornia_dlt("lu"), ("kornia", "torch"), _tensor),
    "loop of `cv2.findHomography(method=0)`": Case("opencv", _opencv_dlt, ("cv2",)),
}
DLT_ROUNDS = {"jaxtex": 40, "kornia": 20, "opencv": 5}


# ---------------------------------------------------------------- pytest-benchmark


@pytest.fixture(scope="module")
def quads():
    return quads_problem()


@pytest.fixture(scope="module", params=[4, 50], ids=lambda n: f"{n}pts")
def dlt(request):
    return dlt_problem(request.param)


@pytest.mark.benchmark(group=GROUP_QUADS)
@pytest.mark.parametrize("name", QUADS)
def test_quads(bench, quads, name):
    bench(QUADS[name], quads, check, QUAD_ROUNDS[QUADS[name].peer])


@pytest.mark.parametrize("name", DLT)
def test_dlt(bench, dlt, name):
    # One group per problem size (a marker cannot see the fixture's param).
    group = f"10,000 DLT problems of {dlt['n']} points -> H (f32)"
    bench(DLT[name], dlt, check, DLT_ROUNDS[DLT[name].peer], group)


def main():
    args = common.script_args(__doc__.split("\n")[0], full_rounds=5)
    batch = 1_000 if args.quick else BATCH  # --quick: a tenth of the problems
    opencv = "loop of `cv2.getPerspectiveTransform`"
    title = f"{batch:,} quads → H (float32)"
    lines = common.compare(title, quads_problem(batch), QUADS, check, rounds=args.rounds, baseline=opencv)
    for n in (4, 50):
        title = f"{batch:,} DLT problems of {n} points → H (float32)"
        opencv = "loop of `cv2.findHomography(method=0)`"
        lines += common.compare(title, dlt_problem(n, batch), DLT, check, rounds=args.rounds, baseline=opencv)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
