"""Hard cases of `fit_homography` that are not bad input: a minimal or near-minimal problem that has
a solution gets it, in float32, however badly conditioned; the truly undetermined ones stay `singular`.

The case: 4 (and 5) points in general position whose dst corner 2 lies within a sine of 3·10⁻⁴ of
the line through corners 1 and 3, with 0.01 px of noise on dst. The Jacobian's σ_min/σ_max is then
about 2.6·10⁻⁴, below float32's √ε = 3.45·10⁻⁴ (the rcond rule of N > 8 would call it singular),
while float64 and OpenCV's `findHomography` fit it. Exact: for N ≤ 8 points the fit asks whether
some 4 weighted points have no three collinear (`quad_to_quad`'s test, 64 ε).

One float32 program per point count (4 and 5), shared by every case of that count.

The robust start draws as many hypotheses as RANSAC's bound for its `confidence` at the best
inlier ratio seen (at most `num_hypotheses`): tested on the start itself (`msac_start`, no
solver to compile) and against OpenCV's RANSAC at a strict threshold.
"""

import cv2
import jax
import jax.numpy as jnp
import numpy as np

import jaxtex

# Documented internals of the robust start, tested on their own.
from jaxtex._fit import hypotheses_needed, msac_start

RESULTS = jaxtex.FitResult
_fit = jax.jit(jaxtex.fit_homography)

SRC4 = np.array([[10.0, 20.0], [300.0, 15.0], [320.0, 260.0], [5.0, 240.0]])
EXTRA = np.array([150.0, 130.0])
H_TRUE = np.array([[1.08, 0.06, 18.0], [-0.04, 0.93, 11.0], [1.2e-4, -6e-5, 1.0]])


def fit32(src, dst, weights=None):
    weights = np.ones(len(src)) if weights is None else weights
    return _fit(*(jnp.asarray(a, jnp.float32) for a in (src, dst)), weights=jnp.asarray(weights, jnp.float32))


def project(H, points):
    p = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ np.asarray(H, np.float64).T
    return p[:, :2] / p[:, 2:]


def badly_conditioned(n, sine=3e-4, noise=0.01, seed=0):
    """n = 4 or 5 correspondences in general position, badly conditioned, 0.01 px noise on dst."""
    rng = np.random.default_rng(seed)
    dst = np.array([[50.0, 40.0], [400.0, 60.0], [0.0, 0.0], [60.0, 380.0]])
    d = dst[3] - dst[1]
    normal = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    dst[2] = (dst[1] + dst[3]) / 2 + sine * np.linalg.norm(d) * normal
    exact = cv2.getPerspectiveTransform(SRC4.astype(np.float32), dst.astype(np.float32))
    src = SRC4 if n == 4 else np.vstack([SRC4, EXTRA])
    return src, project(exact, src) + rng.normal(0, noise, (n, 2))


def test_a_badly_conditioned_minimal_float32_fit_gets_its_homography():
    for n in (4, 5):
        src, dst = badly_conditioned(n)
        H_cv, _ = cv2.findHomography(src, dst, 0)  # OpenCV's least-squares fit of all points
        assert H_cv is not None
        fit = fit32(src, dst)
        assert fit.result == RESULTS.successful, (n, fit)
        assert np.any(np.asarray(fit.H) != 0)
        # The fit reaches the data as well as OpenCV's does (float32 rounding, amplified by the
        # conditioning, allows a few hundredths of a pixel at these coordinates).
        err = np.sqrt(np.mean(np.sum((project(fit.H, src) - dst) ** 2, axis=1)))
        err_cv = np.sqrt(np.mean(np.sum((project(H_cv, src) - dst) ** 2, axis=1)))
        assert err < max(2 * err_cv, 0.05), (n, err, err_cv)
        assert int(fit.num_inliers) == n


def test_truly_undetermined_minimal_problems_stay_singular():
    src4, dst4 = badly_conditioned(4)
    collinear = SRC4.copy()
    collinear[2] = (collinear[1] + collinear[3]) / 2  # corners 1, 2, 3 on one line
    repeated = SRC4.copy()
    repeated[3] = repeated[0]
    three = np.array([1.0, 1.0, 1.0, 0.0])
    src5, dst5 = badly_conditioned(5)
    line5 = np.vstack([SRC4[:1] + np.outer(np.linspace(0, 1, 4), SRC4[2] - SRC4[0]), EXTRA[None]])
    cases = {
        "three collinear src": (collinear, dst4, None),
        "three collinear dst": (src4, collinear, None),
        "repeated point": (repeated, dst4, None),
        "3 of 4 weighted": (src4, dst4, three),
        "4 of 5 collinear": (line5, dst5, None),
        "2 of 5 weighted": (src5, dst5, np.array([1.0, 1.0, 0.0, 0.0, 0.0])),
    }
    for name, (s, d, w) in cases.items():
        fit = fit32(s, d, w)
        assert fit.result == RESULTS.singular, (name, fit)
        assert np.all(np.asarray(fit.H) == 0), name


# ------------------------------------------------- the robust start's adaptive count

_msac = jax.jit(msac_start, static_argnames=("max_hypotheses",))


def _inlier_problem(n, outliers, seed, noise=0.3):
    rng = np.random.default_rng(seed)
    src = rng.uniform(0, [640.0, 480.0], (n, 2))
    dst = project(H_TRUE, src) + rng.normal(0, noise, (n, 2))
    bad = rng.permutation(n)[:outliers]
    dst[bad] = rng.uniform(0, [640.0, 480.0], (outliers, 2))
    return src, dst, bad


def test_hypotheses_needed_is_the_ransac_bound():
    counts, total = jnp.array([0, 5, 14, 19, 20]), jnp.array(20)
    k = np.asarray(hypotheses_needed(counts, total, jnp.asarray(0.995)))
    w = np.array([0, 5, 14, 19, 20]) / 20
    with np.errstate(divide="ignore"):
        expected = np.log(0.005) / np.log1p(-(w**4))
    assert k[0] == np.inf and k[-1] == 0
    np.testing.assert_allclose(k[1:-1], expected[1:-1], rtol=1e-12)
    assert 1350 < k[1] < 1360 and 19 < k[2] < 20  # w = 0.25 and 0.7


def test_the_robust_start_draws_few_hypotheses_at_a_high_inlier_ratio_and_the_maximum_at_a_low_one():
    def start(src, dst):
        p, q = jnp.asarray(src, jnp.float32), jnp.asarray(dst, jnp.float32)
        weights, confidence = jnp.ones(len(src), jnp.float32), jnp.asarray(0.995, jnp.float32)
        return _msac(p, q, weights, jax.random.key(0), max_hypotheses=2000, threshold2=9.0,
                     confidence=confidence)  # fmt: skip

    # A hypothesis always fits its own 4 points: with 40, w ≥ 0.1 (k ≈ 5·10⁴) whatever the data.
    src, dst, _ = _inlier_problem(40, 0, seed=1)
    G, drawn = start(src, dst)
    assert int(drawn) <= 64  # the DLT (or one chunk) already has every point within τ
    src, dst, _ = _inlier_problem(40, 34, seed=2)  # w = 0.15: k ≈ 10⁴ > the maximum
    G, drawn = start(src, dst)
    assert int(drawn) == 2000
    src, dst, bad = _inlier_problem(40, 12, seed=3)  # w = 0.7: k ≈ 19, one chunk
    G, drawn = start(src, dst)
    assert 0 < int(drawn) <= 128
    good = np.setdiff1d(np.arange(40), bad)
    assert np.sqrt(np.mean(np.sum((project(G, src[good]) - dst[good]) ** 2, axis=1))) < 3.0


def test_a_robust_fit_finds_every_inlier_opencvs_ransac_finds_at_a_strict_threshold():
    # A check, not a discriminating case: on this problem class the fixed 128 hypotheses find
    # the same inliers as the adaptive count (searched over 12 seeds at 0.3 and 0.5 px noise);
    # where the fit misses one of OpenCV's inliers (2 of 12 seeds at 0.3 px) it is the final
    # robust fit's doing, with either count. The count itself is tested above.
    threshold = 1.0  # px: strict against the 0.3 px noise (minimal samples amplify it)
    src, dst, bad = _inlier_problem(10, 3, seed=4)
    _, mask = cv2.findHomography(src, dst, cv2.RANSAC, threshold, maxIters=2000, confidence=0.995)
    theirs = mask.ravel().astype(bool)
    p, q = jnp.asarray(src, jnp.float32), jnp.asarray(dst, jnp.float32)
    fit = jaxtex.fit_homography(p, q, robust="cauchy", scale=threshold / 3)  # τ = 3·scale = threshold
    ours = np.asarray(fit.inliers)
    assert theirs.sum() >= 6, theirs
    assert np.all(ours[theirs]), (ours, theirs)
    assert not np.any(ours[bad]), (ours, bad)
