"""Homography fits in bulk: 1,000 independent 50-point problems, noisy inliers and 30% gross outliers.

    .venv/bin/python benchmarks/test_bench_fit.py [--quick]   # markdown tables (run.py)
    .venv/bin/python -m pytest benchmarks/test_bench_fit.py --benchmark-only

Noisy inliers (0.5 px Gaussian noise, float32): time and final geometric
error of each estimator on the same data —

- `jax.vmap(jaxtex.fit_homography)`: normalized DLT start, then
  Levenberg–Marquardt on the transfer error (optimistix), all problems in one
  jitted program;
- `jax.vmap(jaxtex.homography_from_points)`: the normalized DLT alone (the start);
- a loop of `cv2.findHomography(method=0)`: least squares over all points,
  then Levenberg–Marquardt refinement of the transfer error (OpenCV's own);
- kornia's batched `find_homography_dlt` (`"lu"`, its default, and `"svd"`)
  and `find_homography_dlt_iterated` (5 rounds of reweighted DLT).

The error is the RMS transfer error |H src − dst| in pixels, computed in
float64 numpy for every peer alike: its mean over the 1,000 problems, and
its mean excess over the better of the two geometric fits (jaxtex's,
OpenCV's) on each problem: about 0 = reaches the least-squares optimum.

30% outliers (15 of the 50 destinations replaced by uniform points in the
image): jaxtex's Cauchy-robust fit against `cv2.findHomography(RANSAC, 3 px)`;
the error is that of the worst image corner against the true H.
"""

import common
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from common import Case

import jaxtex

BATCH = 1_000
POINTS = 50
NOISE_PX = 0.5
GROUP = "1,000 fits of 50 noisy points -> H (f32)"
GROUP_ROBUST = "1,000 fits of 50 points, 30% outliers -> H (f32)"
CORNERS = np.array([[0.0, 0.0], [639.0, 0.0], [639.0, 479.0], [0.0, 479.0]])


def _noisy_problems(rng, batch):
    """`batch` random mild homographies, POINTS source points each, and their noisy images."""
    src = rng.uniform(0, [640, 480], (batch, POINTS, 2))
    H = np.eye(3) + rng.normal(0, 0.05, (batch, 3, 3))
    H[:, 2, :2] = rng.uniform(-2e-4, 2e-4, (batch, 2))
    H[:, :2, 2] = rng.uniform(-40, 40, (batch, 2))
    H[:, 2, 2] = 1
    return src, H, common.map_points(H, src) + rng.normal(0, NOISE_PX, (batch, POINTS, 2))


def _rms(H, src, dst):
    """(B,) RMS transfer error in pixels, float64."""
    return np.sqrt(np.mean(np.sum((common.map_points(H, src) - dst) ** 2, axis=-1), axis=-1))


def _opencv_loop(src, dst, ransac_px=None):
    """A loop of `cv2.findHomography`: least squares + LM (`method=0`), or RANSAC with a threshold."""
    import cv2

    args = (0,) if ransac_px is None else (cv2.RANSAC, ransac_px)
    return lambda: np.stack([cv2.findHomography(s, d, *args)[0] for s, d in zip(src, dst)])


def _fit(**options):
    return jax.jit(jax.vmap(lambda s, d: jaxtex.fit_homography(s, d, **options)))


# ---------------------------------------------------------------- noisy inliers


def problem(batch=BATCH):
    src, _, dst = _noisy_problems(np.random.default_rng(11), batch)
    src32, dst32 = src.astype(np.float32), dst.astype(np.float32)
    p = dict(src=src32, dst=dst32, src64=src32.astype(np.float64), dst64=dst32.astype(np.float64),
             src_j=jnp.asarray(src32), dst_j=jnp.asarray(dst32), fit=_fit())  # fmt: skip
    fitted = p["fit"](p["src_j"], p["dst_j"])
    assert bool(jnp.all(fitted.result == jaxtex.FitResult.successful))
    # The best of the two geometric fits on each problem: the least-squares optimum, as far as we know.
    best = _rms(fitted.H, p["src64"], p["dst64"])
    if common.have("opencv"):
        best = np.minimum(best, _rms(_opencv_loop(src32, dst32)(), p["src64"], p["dst64"]))
    p["best"] = best
    return p


def check(problem, H):
    """The mean RMS error (finite, below twice the noise) and its mean excess over the best fit."""
    rms = _rms(np.asarray(H), problem["src64"], problem["dst64"])
    assert np.all(np.isfinite(rms)) and rms.mean() < 2 * NOISE_PX, rms.mean()
    return {"RMS (px)": f"{rms.mean():.4f}", "excess (px)": f"{np.mean(rms - problem['best']):.1e}"}


def _kornia(solver=None):
    def build(p):
        import kornia
        import torch

        src, dst = torch.from_numpy(p["src"]), torch.from_numpy(p["dst"])
        weights = torch.ones(src.shape[:2])

        def run():
            with torch.inference_mode():
                if solver is None:
                    return kornia.geometry.homography.find_homography_dlt_iterated(src, dst, weights)
                return kornia.geometry.homography.find_homography_dlt(src, dst, solver=solver)

        return run

    return build


def _tensor(t):
    return t.numpy()


CASES = {
    "`vmap(fit_homography)`": Case(
        "jaxtex", lambda p: common.ready(lambda s, d: p["fit"](s, d).H, p["src_j"], p["dst_j"])
    ),
    "`vmap(homography_from_points)` (DLT)": Case(
        "jaxtex",
        lambda p: common.ready(jax.jit(jax.vmap(jaxtex.homography_from_points)), p["src_j"], p["dst_j"]),
    ),
    "loop of `cv2.findHomography(method=0)`": Case(
        "opencv", lambda p: _opencv_loop(p["src"], p["dst"]), ("cv2",)
    ),
    '`find_homography_dlt(solver="lu")`': Case("kornia", _kornia("lu"), ("kornia", "torch"), _tensor),
    '`find_homography_dlt(solver="svd")`': Case("kornia", _kornia("svd"), ("kornia", "torch"), _tensor),
    "`find_homography_dlt_iterated`": Case("kornia", _kornia(), ("kornia", "torch"), _tensor),
}
ROUNDS = {"jaxtex": 20, "opencv": 10, "kornia": 10}


# ------------------------------------------------------ 30% gross outliers


def outliers_problem(batch=BATCH):
    """The same kind of problems with 15 of the 50 destinations replaced by uniform points in the image."""
    rng = np.random.default_rng(12)
    src, H, dst = _noisy_problems(rng, batch)
    bad = np.argsort(rng.uniform(size=(batch, POINTS)), axis=1)[:, : int(0.3 * POINTS)]
    np.put_along_axis(dst[..., 0], bad, rng.uniform(0, 640, bad.shape), axis=1)
    np.put_along_axis(dst[..., 1], bad, rng.uniform(0, 480, bad.shape), axis=1)
    src, dst = src.astype(np.float32), dst.astype(np.float32)
    return dict(src=src, dst=dst, src_j=jnp.asarray(src), dst_j=jnp.asarray(dst),
                truth_corners=common.map_points(H, np.broadcast_to(CORNERS, (batch, 4, 2))))  # fmt: skip


def check_corners(problem, H):
    """The worst corner's error against the truth: mean, 99th percentile, share within 1 px (> 90 %)."""
    H = np.asarray(H)
    mapped = common.map_points(H, np.broadcast_to(CORNERS, (len(H), 4, 2)))
    err = np.abs(mapped - problem["truth_corners"]).max(axis=(1, 2))
    assert np.mean(err < 1) > 0.9, np.mean(err < 1)
    return {"corner error, mean (px)": f"{err.mean():.3f}", "p99 (px)": f"{np.percentile(err, 99):.3f}",
            "within 1 px": f"{np.mean(err < 1):.1%}"}  # fmt: skip


def _robust(p):
    fit = _fit(robust="cauchy")
    return common.ready(lambda s, d: fit(s, d).H, p["src_j"], p["dst_j"])


ROBUST = {
    '`vmap(fit_homography(robust="cauchy"))`': Case("jaxtex", _robust),
    "loop of `cv2.findHomography(RANSAC, 3.0)`": Case(
        "opencv", lambda p: _opencv_loop(p["src"], p["dst"], ransac_px=3.0), ("cv2",)
    ),
}
ROBUST_ROUNDS = {"jaxtex": 10, "opencv": 5}


# ---------------------------------------------------------------- pytest-benchmark


@pytest.fixture(scope="module")
def noisy():
    return problem()


@pytest.fixture(scope="module")
def outliers():
    return outliers_problem()


@pytest.mark.benchmark(group=GROUP)
@pytest.mark.parametrize("name", CASES)
def test_fit(bench, noisy, name):
    bench(CASES[name], noisy, check, ROUNDS[CASES[name].peer])


@pytest.mark.benchmark(group=GROUP_ROBUST)
@pytest.mark.parametrize("name", ROBUST)
def test_robust(bench, outliers, name):
    bench(ROBUST[name], outliers, check_corners, ROBUST_ROUNDS[ROBUST[name].peer])


def main():
    args = common.script_args(__doc__.split("\n")[0], full_rounds=5)
    # --quick: a fifth of the noisy problems; all the outlier ones, whose check is a share of them.
    batch = 200 if args.quick else BATCH
    opencv = "loop of `cv2.findHomography(method=0)`"
    noisy = f"{batch:,} fits of {POINTS} points with {NOISE_PX} px noise (float32)"
    lines = common.compare(noisy, problem(batch), CASES, check, rounds=args.rounds, baseline=opencv)
    robust = f"{BATCH:,} fits of {POINTS} points, 30% gross outliers (float32)"
    ransac = "loop of `cv2.findHomography(RANSAC, 3.0)`"
    lines += common.compare(
        robust, outliers_problem(), ROBUST, check_corners, rounds=args.rounds, baseline=ransac
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
