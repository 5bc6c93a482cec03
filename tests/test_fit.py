"""Fits of homographies: `fit_homography` (correspondences) and `align_images` (photometric).

Peers on the same data: kornia's `find_homography_dlt` / `find_homography_dlt_iterated`
and scikit-image's `ProjectiveTransform.from_estimate` (all three minimize an
algebraic error, so the geometric fit must do at least as well in geometric
error). All three take (x, y) = (column, row) points and return `dst_from_src`
acting on column vectors, jaxtex's convention, so no conversion is needed.

Compile time dominates: every fit is jitted once here with its options
static, and tests share N = 40 points, so that the dozen compiled programs
are reused across tests.
"""

import functools
import re

import jax
import jax.numpy as jnp
import kornia
import numpy as np
import optimistix as optx
import pytest
import skimage.data
import skimage.filters
import skimage.transform
import torch
from helpers import assert_dtype, assert_grad_matches_fd, assert_vmap_matches_loop, host_callbacks

import jaxtex

# A documented internal: the pyramid-level map of `align_images`, tested on its own.
from jaxtex._alignment import base_from_level

RESULTS = jaxtex.FitResult  # formerly optx.RESULTS (see `jaxtex.FitResult` on migrating)
N = 40
SIZE = np.array([640.0, 480.0])  # (width, height) of the image the points live in
CORNERS = np.array([[0.0, 0.0], [639.0, 0.0], [639.0, 479.0], [0.0, 479.0]])
H_TRUE = np.array([[1.08, 0.06, 18.0], [-0.04, 0.93, 11.0], [1.2e-4, -6e-5, 1.0]])

_fit = jax.jit(jaxtex.fit_homography, static_argnames=("loss", "robust", "max_steps", "throw"))


def fit(src, dst, weights=None, dtype=None, **options):
    """The jitted fit, always with explicit weights so that calls share compiled code."""
    dtype = dtype or jnp.result_type(src)
    src = jnp.asarray(src, dtype)
    dst = jnp.asarray(dst, dtype)
    weights = jnp.ones((src.shape[0],), dtype) if weights is None else jnp.asarray(weights, dtype)
    return _fit(src, dst, weights=weights, **options)


def project(H, points):
    """(n, 2) points through H, in float64 numpy (independent of jaxtex)."""
    H = np.asarray(H, np.float64)
    p = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ H.T
    return p[:, :2] / p[:, 2:]


def rms_transfer(H, src, dst):
    return np.sqrt(np.mean(np.sum((project(H, src) - dst) ** 2, axis=1)))


def rms_symmetric(H, src, dst):
    back = project(np.linalg.inv(np.asarray(H, np.float64)), dst)
    return np.sqrt(
        np.mean(np.sum((project(H, src) - dst) ** 2, axis=1) + np.sum((back - src) ** 2, axis=1)) / 2
    )


def corner_error(H, reference=H_TRUE, corners=CORNERS):
    return np.abs(project(H, corners) - project(reference, corners)).max()


def data(seed, *, noise=0.0, outliers=0, n=N):
    rng = np.random.default_rng(seed)
    src = rng.uniform(0, SIZE, (n, 2))
    dst = project(H_TRUE, src) + rng.normal(0, noise, (n, 2))
    bad = rng.permutation(n)[:outliers]
    dst[bad] = rng.uniform(0, SIZE, (outliers, 2))
    return src, dst, bad


# ---------------------------------------------------------------- accuracy


@pytest.mark.parametrize("dtype, tol", [(np.float32, 2e-3), (np.float64, 1e-8)])
def test_noiseless_correspondences_give_the_exact_homography(dtype, tol):
    src, dst, _ = data(0)
    result = fit(src, dst, dtype=dtype)
    assert result.result == RESULTS.successful
    assert_dtype((result.H, result.rms_error), dtype)
    assert result.H[2, 2] == 1
    assert corner_error(result.H) < tol
    assert float(result.rms_error) < tol
    np.testing.assert_allclose(result.H, H_TRUE, rtol=100 * tol, atol=tol)


def _kornia(fn, src, dst, **kw):
    s, d = (torch.from_numpy(a[None]) for a in (src, dst))
    return fn(s, d, **kw)[0].numpy()


def test_geometric_error_is_at_most_that_of_kornia_and_scikit_image():
    src, dst, _ = data(1, noise=1.0)
    ours = fit(src, dst)
    assert ours.result == RESULTS.successful
    peers = {
        "kornia find_homography_dlt": _kornia(kornia.geometry.homography.find_homography_dlt, src, dst),
        "kornia find_homography_dlt (svd)": _kornia(
            kornia.geometry.homography.find_homography_dlt, src, dst, solver="svd"
        ),
        "kornia find_homography_dlt_iterated": _kornia(
            kornia.geometry.homography.find_homography_dlt_iterated,
            src,
            dst,
            weights=torch.ones(1, N, dtype=torch.float64),
        ),
        "skimage ProjectiveTransform": skimage.transform.ProjectiveTransform.from_estimate(src, dst).params,
        "jaxtex DLT": np.asarray(jaxtex.homography_from_points(src, dst)),
    }
    e_ours = rms_transfer(ours.H, src, dst)
    np.testing.assert_allclose(float(ours.rms_error), e_ours, rtol=1e-9)
    for name, H in peers.items():
        # The peers are all near the truth: the comparison is between good fits.
        assert corner_error(H) < 5, name
        assert e_ours <= rms_transfer(H, src, dst) + 1e-9, name
    # ... and strictly better than the algebraic DLT they share.
    assert e_ours < rms_transfer(peers["skimage ProjectiveTransform"], src, dst) - 1e-6


def test_exact_data_agree_with_the_peers():
    src, dst, _ = data(2)
    ours = np.asarray(fit(src, dst).H)
    np.testing.assert_allclose(
        ours, _kornia(kornia.geometry.homography.find_homography_dlt, src, dst), atol=1e-8
    )
    np.testing.assert_allclose(
        ours, skimage.transform.ProjectiveTransform.from_estimate(src, dst).params, atol=1e-8
    )


def test_symmetric_loss_minimizes_the_symmetric_error():
    src, dst, _ = data(3, noise=1.0)
    transfer = fit(src, dst)
    symmetric = fit(src, dst, loss="symmetric")
    assert symmetric.result == RESULTS.successful
    np.testing.assert_allclose(float(symmetric.rms_error), rms_symmetric(symmetric.H, src, dst), rtol=1e-9)
    # Each fit is the better one at its own objective.
    assert rms_symmetric(symmetric.H, src, dst) < rms_symmetric(transfer.H, src, dst)
    assert rms_transfer(transfer.H, src, dst) < rms_transfer(symmetric.H, src, dst)
    assert rms_symmetric(symmetric.H, src, dst) < rms_symmetric(
        np.asarray(jaxtex.homography_from_points(src, dst)), src, dst
    )


# -------------------------------------------------------------- robustness


def test_robust_fit_with_30_percent_outliers_puts_the_corners_within_1_px():
    # 0.5 px inlier noise, 12 of 40 points anywhere in the image.
    src, dst, _ = data(4, noise=0.5, outliers=12)
    src, dst = src.astype(np.float32), dst.astype(np.float32)
    plain = fit(src, dst)
    robust = fit(src, dst, robust="cauchy")
    assert robust.result == RESULTS.successful
    assert corner_error(robust.H) < 1.0
    assert corner_error(plain.H) > 20  # what the robust loss and start are for


def test_huber_is_robust_but_keeps_a_bias():
    # Huber's ρ grows linearly: each outlier still pulls with force c, so the
    # fit is far better than least squares but biased, unlike Cauchy's.
    src, dst, _ = data(4, noise=0.5, outliers=12)
    src, dst = src.astype(np.float32), dst.astype(np.float32)
    huber = fit(src, dst, robust="huber")
    assert huber.result == RESULTS.successful
    assert corner_error(huber.H) < 3.0
    assert corner_error(huber.H) < corner_error(fit(src, dst).H) / 10


def test_zero_weights_drop_points():
    src, dst, bad = data(5, outliers=8)
    weights = np.ones(N)
    weights[bad] = 0
    result = fit(src, dst, weights)
    assert result.result == RESULTS.successful
    assert corner_error(result.H) < 1e-8
    assert float(result.rms_error) < 1e-8  # over the weighted points only


# ------------------------------------------------------- batching, gradients


def three_problems():
    """Three noisy problems stacked for `vmap`: src, dst and weights, float32."""
    problems = [data(10 + k, noise=0.5) for k in range(3)]
    src = np.stack([p[0] for p in problems]).astype(np.float32)
    dst = np.stack([p[1] for p in problems]).astype(np.float32)
    return src, dst, np.ones((3, N), np.float32)


def test_vmap_over_problems_matches_a_loop():
    src, dst, weights = three_problems()

    def one(s, d, w):
        return fit(s, d, w)

    assert_vmap_matches_loop(one, src, dst, weights, rtol=2e-4, atol=2e-4)
    batched = jax.vmap(one)(src, dst, weights)  # the same batched program, from the cache
    assert batched.H.shape == (3, 3, 3) and (batched.result == RESULTS.successful).shape == (3,)
    assert bool(jnp.all(batched.result == RESULTS.successful))


def test_a_whole_fit_outside_any_jit_equals_one_inside_the_callers_jit():
    # One whole robust fit called outside any jit (its own program, compiled
    # once: `jaxtex/_compile.py`) against the same fit traced into the
    # caller's `jax.jit`.
    src, dst, _ = data(14, noise=0.5, outliers=6)
    options = dict(robust="cauchy", scale=1.0)
    eager = jaxtex.fit_homography(jnp.asarray(src), jnp.asarray(dst), weights=jnp.ones(N), **options)
    jitted = fit(src, dst, **options)
    assert eager.result == jitted.result == RESULTS.successful
    # Rounding differs between the two programs: a stopping test may pass a step apart.
    assert abs(int(eager.num_steps) - int(jitted.num_steps)) <= 2
    np.testing.assert_allclose(np.asarray(eager.H), np.asarray(jitted.H), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(float(eager.rms_error), float(jitted.rms_error), rtol=1e-9)


def test_gradient_with_respect_to_the_points_matches_finite_differences():
    # Through optimistix's implicit adjoint at the solution, in float64, with
    # respect to three of the destination points. The fit is converged to
    # ~1e-10, so the differences take a 1e-2 px step (truncation error ~1e-8
    # here; a 1e-4 step would see the solver's noise).
    src, dst, _ = data(6, noise=0.5)
    probe = jnp.array([[100.0, 50.0], [500.0, 400.0]])
    mix = jnp.array([[1.0, -0.5], [0.25, 2.0]])

    def mapped(moved):
        H = fit(src, jnp.asarray(dst).at[:3].set(moved)).H
        return jnp.sum(jaxtex.apply_homography(H, probe) * mix)

    assert_grad_matches_fd(mapped, dst[:3], step=1e-2, rtol=1e-5, atol=1e-7)


# --------------------------------------------------------------- hard cases


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_collinear_and_too_few_points_are_reported_singular(dtype):
    rng = np.random.default_rng(7)
    t = rng.uniform(0, 1, N)
    line = np.stack([10 + 600 * t, 20 + 400 * t], axis=1)
    one_off = line.copy()
    one_off[0] = [300.0, 400.0]  # 39 on a line and 1 off it: 7 constraints for 8 unknowns
    repeated = np.repeat(line[:1], N, axis=0)
    src, dst, _ = data(8)
    three = np.zeros(N)
    three[:3] = 1
    cases = {
        "collinear": (line, project(H_TRUE, line), None),
        "39 collinear + 1": (one_off, project(H_TRUE, one_off), None),
        "repeated point": (repeated, project(H_TRUE, repeated), None),
        "3 points weighted": (src, dst, three),
        "all weights zero": (src, dst, np.zeros(N)),
    }
    for name, (s, d, w) in cases.items():
        result = fit(s, d, w, dtype=dtype)
        assert result.result == RESULTS.singular, name
        assert np.all(np.asarray(result.H) == 0), name  # the zero map: maps nothing, not a plausible H
        assert not np.isnan(float(result.rms_error)), name
    assert float(fit(src, dst, np.zeros(N), dtype=dtype).rms_error) == np.inf


@pytest.mark.parametrize(
    "dtype, thin, thick, tol",
    # relative thickness of the point cloud around a line: `thin` below the
    # default rcond = √ε, `thick` above it and then accurate
    [(np.float32, 1e-5, 1e-2, 1e-5), (np.float64, 1e-10, 1e-6, 1e-9)],
)
def test_nearly_collinear_points_are_singular_below_rcond_and_accurate_above(dtype, thin, thick, tol):
    rng = np.random.default_rng(9)
    t = rng.uniform(0, 1, N)
    line = np.stack([10 + 600 * t, 20 + 400 * t], axis=1)
    offsets = rng.normal(size=line.shape)
    flagged = line + thin * 600 * offsets
    assert fit(flagged, project(H_TRUE, flagged), dtype=dtype).result == RESULTS.singular
    fine = line + thick * 600 * offsets
    result = fit(fine, project(H_TRUE, fine), dtype=dtype)
    assert result.result == RESULTS.successful
    # Error at the bounding box's corners, relative to its size: what the data can pin down.
    box = np.array([[0, 0], [1, 0], [1, 1], [0, 1]]) * np.ptp(fine, axis=0) + fine.min(axis=0)
    assert corner_error(result.H, corners=box) / 600 < tol


@pytest.mark.parametrize("dtype, tol", [(np.float32, 3e-5), (np.float64, 1e-11)])
def test_points_at_very_different_scales(dtype, tol):
    # The same configuration at 1e-3 px and 1e4 px, and a map from one to the other.
    src, _, _ = data(11)
    for s_src, s_dst in [(1e-3, 1e-3), (1e4, 1e4), (1e-3, 1e4), (1e4, 1e-3)]:
        A, B = np.diag([s_src, s_src, 1.0]), np.diag([s_dst, s_dst, 1.0])
        H = B @ H_TRUE @ np.linalg.inv(A)
        result = fit(src * s_src, project(H, src * s_src), dtype=dtype)
        assert result.result == RESULTS.successful, (s_src, s_dst)
        err = corner_error(result.H, reference=H, corners=CORNERS * s_src) / (640 * s_dst)
        assert err < tol, (s_src, s_dst, err)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_non_finite_input_is_reported_not_propagated(dtype):
    src, dst, _ = data(12)
    cases = {"NaN in src": (0, 3, 0), "inf in dst": (1, 5, 1), "NaN weight": (2, 7, None)}
    for name, (which, row, col) in cases.items():
        arrays = [src.copy(), dst.copy(), np.ones(N)]
        if col is None:
            arrays[which][row] = np.nan
        else:
            arrays[which][row, col] = np.nan if which == 0 else np.inf
        result = fit(*arrays, dtype=dtype)
        assert result.result == RESULTS.nonfinite_input, name
        assert np.all(np.asarray(result.H) == 0), name
        assert float(result.rms_error) == np.inf, name


def test_throw_raises_with_a_message_and_passes_good_fits():
    src, dst, _ = data(13)
    good = fit(src, dst, throw=True)
    assert good.result == RESULTS.successful
    bad = dst.copy()
    bad[0, 0] = np.nan
    with pytest.raises(Exception, match="non-finite"):
        jax.block_until_ready(fit(src, bad, throw=True))
    line = np.stack([np.linspace(0, 600, N), np.linspace(0, 400, N)], axis=1)
    with pytest.raises(Exception, match="do not determine a homography"):
        jax.block_until_ready(fit(line, project(H_TRUE, line), throw=True))


def test_negative_weights_are_a_returned_status_and_raise_with_throw():
    # The caller's mistake, returned as `invalid_weights` with H = 0 (no host callback in
    # the default program); `throw=True` (the program of the throw test) raises it.
    src, dst, _ = data(14)
    weights = np.ones(N)
    weights[4] = -1
    result = fit(src, dst, weights)
    assert result.result == RESULTS.invalid_weights
    assert np.all(np.asarray(result.H) == 0) and int(result.num_inliers) == 0
    assert float(result.rms_error) == np.inf
    assert "non-negative" in result.result.message
    assert repr(result).startswith("HomographyFit(invalid_weights, ")
    with pytest.raises(Exception, match=r"`fit_homography\(..., weights=...\)` must be non-negative"):
        jax.block_until_ready(fit(src, dst, weights, throw=True))


def test_the_default_fit_holds_no_host_callback():
    # Lowered only. A program holding a host callback (`eqx.error_if`) is never written to
    # JAX's persistent compilation cache, so the default fits return every failure.
    src, dst, _ = data(14)
    for options in ({}, {"robust": "cauchy"}):
        assert host_callbacks(functools.partial(jaxtex.fit_homography, **options), src, dst) == set(), options
    assert host_callbacks(functools.partial(jaxtex.fit_homography, throw=True), src, dst)  # error_if's


def test_init_and_max_steps():
    src, dst, _ = data(15)
    exact = fit(src, dst, init=jnp.asarray(H_TRUE), max_steps=1)
    assert exact.result == RESULTS.successful  # already at the minimum: one step confirms it
    assert corner_error(exact.H) < 1e-8
    far = np.array([[0.7, 0.2, 90.0], [0.1, 1.3, -60.0], [5e-4, 3e-4, 1.0]])
    stopped = fit(src, dst, init=jnp.asarray(far), max_steps=1)
    assert stopped.result == RESULTS.nonlinear_max_steps_reached
    assert int(stopped.num_steps) == 1 and corner_error(stopped.H) > 1


def test_structural_mistakes_raise_at_trace_time():
    src, dst, _ = data(16)
    with pytest.raises(ValueError, match="N >= 4"):
        jaxtex.fit_homography(src[:3], dst[:3])
    with pytest.raises(ValueError, match=r"`dst` must have shape \(40, 2\)"):
        jaxtex.fit_homography(src, dst[:, :1])
    with pytest.raises(ValueError, match="supported: 'transfer', 'symmetric'"):
        jaxtex.fit_homography(src, dst, loss="algebraic")
    with pytest.raises(ValueError, match="supported: None, 'huber', 'cauchy'"):
        jaxtex.fit_homography(src, dst, robust="tukey")
    with pytest.raises(TypeError, match="floating-point"):
        jaxtex.fit_homography(src.astype(np.int32), dst.astype(np.int32))
    with pytest.raises(ValueError, match="same channels"):
        jaxtex.align_images(jnp.zeros((8, 8, 1)), jnp.zeros((8, 8, 3)))


# ------------------------------------------------------------ pyramid levels


def test_base_from_level_is_the_pixel_centre_rule():
    # Exact halving: level-k pixel x is centred at (x + ½)·2^k − ½ of level 0.
    for k in (1, 2, 3):
        S = np.asarray(base_from_level((96, 112), (96 // 2**k, 112 // 2**k)))
        c = 2**k
        np.testing.assert_allclose(S, [[c, 0, (c - 1) / 2], [0, c, (c - 1) / 2], [0, 0, 1]], atol=1e-12)


def _box_weights(n_fine, n_coarse, scale, offset):
    """(n_coarse, n_fine) overlap of each coarse pixel's footprint with the fine pixels, over its width.

    Fine pixel i covers [i − ½, i + ½]; coarse pixel k, centred at
    scale·k + offset in fine pixels, covers ± scale/2 around it.
    """
    centre = scale * np.arange(n_coarse) + offset
    lo, hi = centre - scale / 2, centre + scale / 2
    i = np.arange(n_fine)
    overlap = np.clip(
        np.minimum(hi[:, None], i[None] + 0.5) - np.maximum(lo[:, None], i[None] - 0.5), 0, None
    )
    return overlap / scale


@pytest.mark.parametrize("shape", [(12, 16), (13, 21)])
def test_base_from_level_matches_build_mipmap(shape):
    # Each texel of a level is the exact average of the finer level over the
    # footprint base_from_level gives it (centre and size), odd sizes too —
    # and the maps compose down the pyramid.
    fine = np.random.default_rng(17).uniform(size=shape + (1,))
    mip = jax.jit(jaxtex.build_mipmap)(jnp.asarray(fine))
    shapes = mip.shapes
    for k in range(1, len(shapes)):
        S = np.asarray(base_from_level(shapes[k - 1], shapes[k]))
        A_y = _box_weights(shapes[k - 1][0], shapes[k][0], S[1, 1], S[1, 2])
        A_x = _box_weights(shapes[k - 1][1], shapes[k][1], S[0, 0], S[0, 2])
        expected = A_y @ np.asarray(mip.level(k - 1))[..., 0] @ A_x.T
        np.testing.assert_allclose(np.asarray(mip.level(k))[..., 0], expected, atol=1e-12)
        np.testing.assert_allclose(
            base_from_level(shapes[0], shapes[k]),
            base_from_level(shapes[0], shapes[k - 1]) @ base_from_level(shapes[k - 1], shapes[k]),
            atol=1e-12,
        )


# ---------------------------------------------------------- image alignment


def _camera_pair():
    """A template cut from scikit-image's camera photo, and a view of it warped by H_align.

    Both are rendered at 4× resolution and box-downscaled (scikit-image's
    `warp` and `downscale_local_mean`, not jaxtex), the photo blurred by a
    Gaussian of one output pixel first: the aligner's bilinear resampling
    of an aliased 4×-downscaled photo otherwise shifts the optimum by
    ~0.2 px. Full resolution X and output pixels x relate by
    X = 4x + 1.5 (`base_from_level`), so a map M of output pixels is
    S M S⁻¹ at full resolution.
    """
    photo = skimage.filters.gaussian(skimage.data.camera().astype(np.float64) / 255, sigma=4)
    oy, ox, h, w = 16, 8, 96, 112
    corners = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], np.float64)
    moved = corners + np.array([[2.0, -1.5], [-1.0, 2.0], [1.5, 1.0], [-2.0, -1.0]])
    template_from_image = np.asarray(jaxtex.quad_to_quad(moved, corners), np.float64)
    S = np.asarray(base_from_level((512, 512), (128, 128)), np.float64)
    crop = np.array([[1.0, 0, ox], [0, 1, oy], [0, 0, 1]])

    def render(photo_from_out):
        full = S @ photo_from_out @ np.linalg.inv(S)  # output full-res → photo full-res
        out = skimage.transform.warp(
            photo, skimage.transform.ProjectiveTransform(full), output_shape=(4 * h, 4 * w), order=1
        )
        return skimage.transform.downscale_local_mean(out, (4, 4)).astype(np.float32)[..., None]

    return render(crop), render(crop @ template_from_image), template_from_image, moved, corners


_align = jax.jit(jaxtex.align_images, static_argnames=("levels",))


def test_align_images_recovers_a_known_homography_to_a_tenth_of_a_pixel():
    template, image, _, moved, corners = _camera_pair()
    result = _align(template, image, levels=2)
    assert result.result == RESULTS.successful
    assert_dtype((result.H, result.rms_error), np.float32)
    assert result.num_steps.shape == (2,) and bool(jnp.all(result.num_steps >= 1))
    err = np.abs(np.asarray(jaxtex.apply_homography(result.H.astype(jnp.float64), moved)) - corners).max()
    assert err < 0.1, err
    assert float(result.rms_error) < 0.01
    # A textureless image determines nothing.
    flat = _align(template, jnp.full_like(image, 0.5), levels=2)
    assert flat.result == RESULTS.singular
    assert np.all(np.asarray(flat.H) == 0)


# ------------------------------------------------------------ reading a fit


def test_fit_result_items_print_their_names_and_carry_fit_messages():
    R = jaxtex.FitResult
    names = ("successful", "nonlinear_max_steps_reached", "singular", "nonfinite_input", "nonfinite")
    for name in names + ("failed", "invalid_weights", "invalid_init"):
        item = getattr(R, name)
        assert repr(item) == f"FitResult.{name}" and item.name == name
        assert item.message == R.MESSAGES[name] and item.message.endswith(".")
        assert bool(item == item) and not bool(item != item)
    assert bool(R.successful != R.singular)
    # jaxtex's words, not optimistix's (whose `singular` advises a linear-solver option).
    assert "do not determine the fit" in R.singular.message and "solver" not in R.singular.message
    assert "max_steps" in R.nonlinear_max_steps_reached.message
    # The one mapping from optimistix's results.
    assert bool(R.from_optimistix(optx.RESULTS.nonlinear_max_steps_reached) == R.nonlinear_max_steps_reached)
    assert bool(R.from_optimistix(optx.RESULTS.successful) == R.successful)
    assert bool(R.from_optimistix(optx.RESULTS.breakdown) == R.failed)
    with pytest.raises(TypeError, match="compares with a `FitResult`"):
        R.successful == 0  # noqa: B015


def test_comparing_with_optimistix_results_still_works_for_one_release_and_warns():
    R = jaxtex.FitResult
    with pytest.warns(DeprecationWarning, match="use `jaxtex.FitResult`"):
        assert bool(R.successful == optx.RESULTS.successful)
    with pytest.warns(DeprecationWarning):
        assert bool(R.singular != optx.RESULTS.successful)
    with pytest.warns(DeprecationWarning):
        assert not bool(R.failed == optx.RESULTS.breakdown)  # no fit returns optimistix's breakdown


def test_a_robust_fit_reports_its_inliers_and_prints_one_line():
    # 28 inliers with 0.5 px noise, 12 points anywhere in the image: the
    # outliers are tens of pixels off, the inliers within τ = 3·scale = 3 px.
    src, dst, bad = data(4, noise=0.5, outliers=12)
    robust = fit(src.astype(np.float32), dst.astype(np.float32), robust="cauchy")
    truth = np.ones(N, bool)
    truth[bad] = False
    assert robust.result == jaxtex.FitResult.successful
    assert np.array_equal(np.asarray(robust.inliers), truth)
    assert int(robust.num_inliers) == N - 12
    assert float(robust.inlier_rms_error) < 1.0 < 20 < float(robust.rms_error)
    text = repr(robust)
    pattern = r"HomographyFit\(successful, \d+ steps, rms [\d.]+ px, 28/40 inliers \(rms 0\.[\d]+ px\)\)"
    assert re.fullmatch(pattern, text), text
    assert str(robust) == text


def test_a_fit_without_data_has_no_inliers():
    line = np.stack([np.linspace(0, 600, N), np.linspace(0, 400, N)], axis=1)
    flat = fit(line, project(H_TRUE, line))
    assert flat.result == RESULTS.singular
    assert not np.any(np.asarray(flat.inliers)) and int(flat.num_inliers) == 0
    assert float(flat.inlier_rms_error) == np.inf
    assert repr(flat).startswith("HomographyFit(singular, ")


def test_a_batch_prints_its_outcomes_and_compares_under_vmap():
    src, dst, weights = three_problems()

    def verdict(s, d, w):
        fitted = fit(s, d, w)  # the batched program of `test_vmap_over_problems_matches_a_loop`
        return fitted, fitted.result == jaxtex.FitResult.successful

    batched, successful = jax.vmap(verdict)(src, dst, weights)
    assert successful.shape == (3,) and bool(jnp.all(successful))
    assert repr(batched) == "HomographyFit(batch of shape (3,): 3 successful)"
    assert repr(batched.result) == "FitResult([successful, successful, successful], shape=(3,))"
    assert batched.inliers.shape == (3, N) and bool(jnp.all(batched.num_inliers == N))


def test_a_traced_fit_prints_its_shape():
    texts = []

    def traced(s, d):
        fitted = jaxtex.fit_homography(s, d)
        texts.append(repr(fitted))
        texts.append(repr(fitted.result))
        return fitted.H

    src, dst, _ = data(11)
    jax.eval_shape(traced, jnp.asarray(src, jnp.float32), jnp.asarray(dst, jnp.float32))  # tracing only
    assert texts == ["HomographyFit(traced, result shape ())", "FitResult(traced, shape=())"]


# One program per jit form with a string option: the `static_argnames` form
# is `_fit` above; this is the `functools.partial` form of the docstrings.
_cauchy = jax.jit(functools.partial(jaxtex.fit_homography, robust="cauchy"))


def test_the_callers_jit_with_a_string_option_by_partial_and_by_static_argnames():
    src, dst, _ = data(4, noise=0.5, outliers=12)
    src, dst = jnp.asarray(src, jnp.float32), jnp.asarray(dst, jnp.float32)
    weights = jnp.ones((N,), jnp.float32)
    by_partial = _cauchy(src, dst, weights=weights)
    by_static = _fit(src, dst, weights=weights, robust="cauchy")  # the program of `fit(..., robust="cauchy")`
    assert by_partial.result == by_static.result == RESULTS.successful
    np.testing.assert_allclose(np.asarray(by_partial.H), np.asarray(by_static.H), rtol=1e-5, atol=1e-5)
    doc = jaxtex.fit_homography.__doc__
    assert "static_argnames" in doc and "functools.partial" in doc


def test_an_alignment_prints_one_line():
    template, image, _, _, _ = _camera_pair()
    result = _align(template, image, levels=2)  # the program of the test above
    text = repr(result)
    assert re.fullmatch(r"AlignmentFit\(successful, \d+ steps over 2 levels, rms 0\.\d+\)", text), text
    assert not hasattr(result, "inliers")  # pixels, not points: see `AlignmentFit`
    doc = jaxtex.align_images.__doc__  # `_align` is the `static_argnames` form it shows
    assert "static_argnames" in doc and "functools.partial" in doc
