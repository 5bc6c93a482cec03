"""Pose fits from image points: `fit_camera_pose`, `fit_cylinder`, `fit_sphere`.

Synthetic problems with a known answer: a camera looking at the origin from
about 5 units sees a cylinder (or sphere, or a cloud of world points); the
observed pixels are the true projections, plus noise or outliers where a
test says so; the fit starts from a perturbed pose.

Compile time dominates: every fit is jitted once at module level with its
options static, and all problems have N = 24 points and explicit weights, so
tests share the few compiled programs.
"""

import functools
import re

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import (
    assert_dtype,
    assert_eager_matches_jit,
    assert_vmap_matches_loop,
    frame,
    host_callbacks,
    numerical_grad,
)

import jaxtex

# Documented internals, tested on their own: the rotation chart and the closed-form start.
from jaxtex._rotations import rotation_exp
from jaxtex._surface_fit import closed_form_pose

RESULTS = jaxtex.FitResult  # formerly optx.RESULTS (see `jaxtex.FitResult` on migrating)
N = 24
SHAPE = (240, 320)  # (height, width)
STATIC = ("robust", "max_steps", "throw")

_cylinder = jax.jit(jaxtex.fit_cylinder, static_argnames=STATIC)
_sphere = jax.jit(jaxtex.fit_sphere, static_argnames=STATIC)
_camera = jax.jit(jaxtex.fit_camera_pose, static_argnames=STATIC)


# The test camera, by numpy (OpenCV axes: x right, y down, looking along +z).
EYE = np.array([3.0, -4.0, 1.5])
_z = -EYE / np.linalg.norm(EYE)
_x = np.cross(_z, [0.0, 0.0, 1.0])
_x /= np.linalg.norm(_x)
# world_from_camera = [R | c], the columns of R the camera axes in the world
POSE = np.concatenate([np.stack([_x, np.cross(_z, _x), _z], axis=1), EYE[:, None]], axis=1)
FOCAL = (SHAPE[0] / 2) / np.tan(np.radians(20.0))  # a 40° vertical field of view
PRINCIPAL = np.array([(SHAPE[1] - 1) / 2, (SHAPE[0] - 1) / 2])


def camera(dtype=np.float64, pose=POSE):
    focal = np.array([FOCAL, FOCAL], dtype)
    return jaxtex.PinholeCamera(focal, PRINCIPAL.astype(dtype), np.asarray(pose, dtype))


def project(points, pose=POSE):
    """numpy pinhole projection of `(n, 3)` world points (independent of jaxtex), and whether in front."""
    p = (points - pose[:, 3]) @ pose[:, :3]  # camera coordinates, Rᵀ(X − c) for each row
    return FOCAL * p[:, :2] / p[:, 2:] + PRINCIPAL, p[:, 2] > 0


CYLINDER = dict(center=np.array([0.1, -0.2, 0.05]), radius=0.4, height=1.0, frame=frame(0.3, -0.2, 0.1))
SPHERE = dict(center=np.array([0.1, -0.2, 0.05]), radius=0.5, frame=frame(-0.2, 0.3, 0.2))


def cylinder(dtype=np.float64, *, center=None, radius=None, frame=None):
    """The test cylinder, or one with the given center, radius and frame."""
    given = (center, radius, CYLINDER["height"], frame)
    defaults = (CYLINDER["center"], CYLINDER["radius"], CYLINDER["height"], CYLINDER["frame"])
    values = [np.asarray(d if g is None else g, dtype) for g, d in zip(given, defaults)]
    return jaxtex.Cylinder(*values)


def sphere(dtype=np.float64, *, center=SPHERE["center"], frame=SPHERE["frame"]):
    center, radius, frame = (np.asarray(a, dtype) for a in (center, SPHERE["radius"], frame))
    return jaxtex.Sphere(center, radius, frame)


def surface_points(surface, uv):
    """numpy S-maps of `jaxtex.Cylinder` / `jaxtex.Sphere` (their docstrings' formulas)."""
    c, r, R = (np.asarray(a, np.float64) for a in (surface.center, surface.radius, surface.world_from_local))
    phi = 2 * np.pi * uv[:, 0]
    if isinstance(surface, jaxtex.Cylinder):
        local = np.stack([r * np.cos(phi), r * np.sin(phi), float(surface.height) * (0.5 - uv[:, 1])], axis=1)
    else:
        theta = np.pi * uv[:, 1]
        local = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=1)
        local = r * local
    return c + local @ R.T


def visible_uv(surface, seed, *, n=N):
    """uv of n points on the side of `surface` facing the camera (u within ±0.18 of the camera's azimuth)."""
    rng = np.random.default_rng(seed)
    local = np.asarray(surface.world_from_local).T @ (EYE - np.asarray(surface.center))
    u0 = np.arctan2(local[1], local[0]) / (2 * np.pi)
    u = (u0 + rng.uniform(-0.18, 0.18, n)) % 1.0
    v = rng.uniform(0.2, 0.8, n)
    return np.stack([u, v], axis=1)


def observe(surface, uv, *, noise=0.0, seed=0):
    """Pixels of the surface's points at uv in the test camera (numpy), plus Gaussian noise."""
    pixels, front = project(surface_points(surface, uv))
    assert np.all(front)
    return pixels + np.random.default_rng(seed).normal(0, noise, (len(uv), 2))


def perturbed_cylinder(seed=0, dtype=np.float64):
    rng = np.random.default_rng(seed)
    return cylinder(
        dtype,
        center=CYLINDER["center"] + rng.uniform(-0.08, 0.08, 3),
        radius=CYLINDER["radius"] * 1.15,
        frame=CYLINDER["frame"] @ frame(*rng.uniform(-0.15, 0.15, 3)),
    )


# Every call passes the same keywords (a keyword given or left out is a
# different jit cache entry) with arrays of one dtype.


def fit_cyl(uv, pixels, init, weights=None, dtype=np.float64, *, robust=None, scale=1.0, throw=False):
    """The jitted cylinder fit."""
    weights = np.ones(len(uv)) if weights is None else weights
    uv, pixels, weights, scale = (jnp.asarray(a, dtype) for a in (uv, pixels, weights, scale))
    options = dict(weights=weights, robust=robust, scale=scale, throw=throw)
    return _cylinder(uv, pixels, camera(dtype), init=init, **options)


def fit_sph(uv, pixels, init, weights=None):
    """The jitted sphere fit (float64)."""
    weights = np.ones(len(uv)) if weights is None else weights
    return _sphere(jnp.asarray(uv), jnp.asarray(pixels), camera(), init=init, weights=jnp.asarray(weights))


def fit_cam(points, pixels, *, init=None, weights=None, lens=None):
    """The jitted camera-pose fit (float64); `lens` gives the intrinsics (default the test camera)."""
    weights = np.ones(len(points)) if weights is None else weights
    init = None if init is None else jnp.asarray(init)
    lens = camera() if lens is None else lens
    return _camera(jnp.asarray(points), jnp.asarray(pixels), lens, weights=jnp.asarray(weights), init=init)


def pose_error(fitted, truth):
    """(max centre error, max rotation-entry error) between two surfaces."""
    return (
        float(np.max(np.abs(np.asarray(fitted.center) - np.asarray(truth.center)))),
        float(np.max(np.abs(np.asarray(fitted.world_from_local) - np.asarray(truth.world_from_local)))),
    )


def assert_no_nan(tree):
    for leaf in jax.tree_util.tree_leaves(tree):
        if jnp.issubdtype(jnp.result_type(leaf), jnp.floating):
            assert not np.any(np.isnan(np.asarray(leaf))), "NaN in the result"


# -------------------------------------------------------------- the rotation chart


_exp = jax.jit(rotation_exp)
_exp_jacobian = jax.jit(jax.jacfwd(rotation_exp))


def test_rotation_exp_is_rodrigues_and_smooth_at_zero():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(0)
    for w in [rng.normal(size=3), 1e-3 * rng.normal(size=3), 0.009 * np.array([1.0, 0, 0]), np.zeros(3)]:
        R = np.asarray(_exp(jnp.asarray(w)))
        np.testing.assert_allclose(R, Rotation.from_rotvec(w).as_matrix(), atol=1e-15)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    # At zero (the start of every fit) the derivative is the cross-product
    # matrix of each axis: finite, exact, from the Taylor branch.
    J = np.asarray(_exp_jacobian(jnp.zeros(3)))
    v = np.array([0.2, -0.3, 0.5])
    for i in range(3):
        np.testing.assert_allclose(J[:, :, i] @ v, np.cross(np.eye(3)[i], v), atol=1e-15)
    # Both branches agree where they meet (θ² = 1e-4), in value and derivative,
    # and the derivative away from zero matches central differences.
    a, b = jnp.array([0.01 * (1 - 1e-9), 0, 0]), jnp.array([0.01 * (1 + 1e-9), 0, 0])
    np.testing.assert_allclose(_exp(a), _exp(b), atol=1e-10)
    np.testing.assert_allclose(_exp_jacobian(a), _exp_jacobian(b), atol=1e-10)
    w = np.array([0.3, -0.2, 0.1])
    numeric = np.stack([(_exp(w + e) - _exp(w - e)) / 2e-6 for e in 1e-6 * np.eye(3)], axis=-1)
    np.testing.assert_allclose(_exp_jacobian(jnp.asarray(w)), numeric, atol=1e-9)


# ---------------------------------------------------------------- accuracy


@pytest.mark.parametrize("dtype, tol", [(np.float32, 2e-4), (np.float64, 1e-9)])
def test_noiseless_cylinder_is_recovered_from_a_perturbed_start(dtype, tol):
    truth = cylinder()
    uv = visible_uv(truth, 0)
    # float32 runs with throw=True, sharing the program of the throw test.
    throw = dtype == np.float32
    result = fit_cyl(uv, observe(truth, uv), perturbed_cylinder(1, dtype), dtype=dtype, throw=throw)
    assert result.result == RESULTS.successful
    assert_dtype((result.value, result.rms_error), dtype)
    assert isinstance(result.value, jaxtex.Cylinder)
    assert abs(float(result.value.radius) - CYLINDER["radius"]) < tol
    assert max(pose_error(result.value, truth)) < tol
    assert float(result.value.height) == 1.0  # kept from init
    assert float(result.rms_error) < (5e-3 if dtype == np.float32 else 1e-8)


def test_throw_raises_with_a_message_and_passes_good_fits():
    # In float32, so that `throw=True` adds no compilation of its own to the suite.
    truth = cylinder()
    uv = visible_uv(truth, 0)
    init = perturbed_cylinder(1, np.float32)
    good = fit_cyl(uv, observe(truth, uv), init, dtype=np.float32, throw=True)
    assert good.result == RESULTS.successful
    ring = uv.copy()
    ring[:, 1] = 0.5
    with pytest.raises(Exception, match="do not determine the cylinder"):
        jax.block_until_ready(fit_cyl(ring, observe(truth, ring), init, dtype=np.float32, throw=True))
    bad = observe(truth, uv)
    bad[0, 0] = np.nan
    with pytest.raises(Exception, match="non-finite"):
        jax.block_until_ready(fit_cyl(uv, bad, init, dtype=np.float32, throw=True))


def test_noiseless_sphere_is_recovered_from_a_perturbed_start():
    truth = sphere()
    uv = visible_uv(truth, 2)
    turned = SPHERE["frame"] @ frame(0.1, -0.1, 0.1)
    init = sphere(center=SPHERE["center"] + [0.06, -0.05, 0.04], frame=turned)
    result = fit_sph(uv, observe(truth, uv), init)
    assert result.result == RESULTS.successful
    assert isinstance(result.value, jaxtex.Sphere)
    assert max(pose_error(result.value, truth)) < 1e-9
    assert float(result.value.radius) == SPHERE["radius"]  # kept: it fixes the scale
    assert float(result.rms_error) < 1e-8


def cloud(seed):
    """N world points around the origin and their pixels in the test camera."""
    points = np.random.default_rng(seed).uniform(-1, 1, (N, 3))
    pixels, front = project(points)
    assert np.all(front)
    return points, pixels


def perturbed_pose(seed=0):
    rng = np.random.default_rng(seed)
    rotation = POSE[:, :3] @ frame(*rng.uniform(-0.1, 0.1, 3))
    return np.concatenate([rotation, POSE[:, 3:] + rng.uniform(-0.3, 0.3, (3, 1))], axis=1)


def test_camera_pose_is_recovered_from_the_closed_form_start_and_from_init():
    points, _ = cloud(3)
    planar = points.copy()
    planar[:, 2] = -0.2 * points[:, 0] + 0.4 * points[:, 1]
    lens = camera(pose=np.eye(3, 4))  # its pose is ignored
    for X, init in [(points, None), (planar, None), (points, perturbed_pose(4))]:
        pixels = project(X)[0]
        result = fit_cam(X, pixels, init=init, lens=lens)
        assert result.result == RESULTS.successful
        np.testing.assert_allclose(result.value.world_from_camera, POSE, atol=1e-9)
        np.testing.assert_array_equal(result.value.focal, lens.focal)
        assert float(result.rms_error) < 1e-8
        if init is None:  # the closed form alone is exact on exact data: nothing left to do
            assert int(result.num_steps) <= 2


def test_noisy_points_give_an_rms_error_at_the_noise_level():
    truth = cylinder()
    uv = visible_uv(truth, 5)
    sigma = 0.5
    pixels = observe(truth, uv, noise=sigma, seed=6)
    result = fit_cyl(uv, pixels, perturbed_cylinder(7))
    assert result.result == RESULTS.successful
    # Expected squared error per point 2σ²(1 − p/2N) for p = 7 fitted parameters.
    expected = sigma * np.sqrt(2 * (1 - 7 / (2 * N)))
    assert 0.6 * expected < float(result.rms_error) < 1.4 * expected
    # It is the minimum: no worse than the truth itself.
    at_truth = np.sqrt(np.mean(np.sum((observe(truth, uv) - pixels) ** 2, axis=1)))
    assert float(result.rms_error) <= at_truth
    assert abs(float(result.value.radius) - CYLINDER["radius"]) < 0.02
    assert pose_error(result.value, truth)[0] < 0.05


def test_robust_fit_ignores_outliers():
    truth = cylinder()
    uv = visible_uv(truth, 8)
    pixels = observe(truth, uv, noise=0.3, seed=9)
    pixels[:4] += np.array([[40.0, -25.0], [-30.0, 35.0], [25.0, 30.0], [-45.0, -20.0]])  # 4 mis-clicks of 24
    plain = fit_cyl(uv, pixels, perturbed_cylinder(10))
    robust = fit_cyl(uv, pixels, perturbed_cylinder(10), robust="cauchy", scale=1.0)
    assert robust.result == RESULTS.successful
    e_plain, e_robust = pose_error(plain.value, truth)[0], pose_error(robust.value, truth)[0]
    assert e_robust < 0.01 < e_plain
    assert abs(float(robust.value.radius) - CYLINDER["radius"]) < 0.01
    # The inliers' own error is at the noise level.
    inlier = np.linalg.norm(observe(robust.value, uv[4:]) - pixels[4:], axis=1)
    assert np.sqrt(np.mean(inlier**2)) < 0.6


# ------------------------------------------------------- batching, modes, gradients


def test_vmap_over_problems_matches_a_loop():
    truth = cylinder()
    uv = np.stack([visible_uv(truth, 20 + k) for k in range(3)])
    pixels = np.stack([observe(truth, uv[k], noise=0.3, seed=k) for k in range(3)])
    inits = [perturbed_cylinder(30 + k) for k in range(3)]
    init = jax.tree_util.tree_map(lambda *xs: np.stack(xs), *inits)

    def one(uv, pixels, init):
        return fit_cyl(uv, pixels, init)

    assert_vmap_matches_loop(one, uv, pixels, init, rtol=1e-7, atol=1e-7)
    batched = jax.vmap(one)(uv, pixels, init)
    assert batched.value.radius.shape == (3,)
    assert bool(jnp.all(batched.result == RESULTS.successful))


_closed_form = jax.jit(closed_form_pose)


def test_closed_form_start_and_eager_matches_jit():
    # jaxtex's own pieces of the fits, eagerly and jitted: the rotation chart
    # and the closed-form start. (A whole fit outside any jit against one in
    # the caller's jit: `test_a_whole_fit_outside_any_jit_equals_one_inside_the_callers_jit`.)
    assert_eager_matches_jit(_exp, jnp.array([0.3, -0.2, 0.1]), rtol=1e-14, atol=1e-15)
    rng = np.random.default_rng(12)
    points, _ = cloud(11)
    planar = points.copy()
    planar[:, 2] = 0.3 * points[:, 0] - 0.2 * points[:, 1] + 0.1  # a tilted chessboard, say
    for name, X in {"general": points, "planar": planar}.items():
        normalized = (project(X)[0] - PRINCIPAL) / FOCAL
        # Exact data: the exact pose, from the DLT or from the plane's homography.
        np.testing.assert_allclose(_closed_form(X, normalized, np.ones(N)), POSE, atol=1e-12, err_msg=name)
        noisy = normalized + rng.normal(0, 1e-3, normalized.shape)
        start = np.asarray(_closed_form(X, noisy, np.ones(N)))
        np.testing.assert_allclose(start[:, :3] @ start[:, :3].T, np.eye(3), atol=1e-12)  # a rotation
        assert np.linalg.det(start[:, :3]) > 0 and np.abs(start - POSE).max() < 0.05, name


_radius_grad = jax.jit(jax.grad(lambda pixels, uv, init: fit_cyl(uv, pixels, init).value.radius))


def test_gradient_of_the_radius_with_respect_to_the_pixels():
    # Through optimistix's implicit adjoint at the solution, in float64.
    truth = cylinder()
    uv = visible_uv(truth, 14)
    pixels = observe(truth, uv, noise=0.3, seed=15)
    init = perturbed_cylinder(16)
    g = np.asarray(_radius_grad(jnp.asarray(pixels), jnp.asarray(uv), init))
    assert g.shape == (N, 2) and np.all(np.isfinite(g)) and np.any(g != 0)

    def radius(moved):
        p = pixels.copy()
        p[:2] = moved
        return fit_cyl(uv, p, init).value.radius

    # Two of the points against central differences; a 0.05 px step, as the fit is converged to
    # ~1e-10 relative (a smaller step would see the solver's noise).
    np.testing.assert_allclose(g[:2], numerical_grad(radius, pixels[:2], step=5e-2), rtol=1e-4, atol=1e-9)


# --------------------------------------------------------------- hard cases


def test_non_finite_input_is_reported_not_propagated():
    truth = cylinder()
    uv = visible_uv(truth, 17)
    pixels = observe(truth, uv)
    bad_pixels = pixels.copy()
    bad_pixels[3, 1] = np.nan
    bad_uv = uv.copy()
    bad_uv[5, 0] = np.inf
    bad_init = eqx_replace_radius(perturbed_cylinder(18), np.nan)
    for name, (u, p, init) in {
        "NaN pixel": (uv, bad_pixels, perturbed_cylinder(18)),
        "inf uv": (bad_uv, pixels, perturbed_cylinder(18)),
        "NaN init": (uv, pixels, bad_init),
    }.items():
        result = fit_cyl(u, p, init)
        assert result.result == RESULTS.nonfinite_input, name
        assert float(result.rms_error) == np.inf, name
        assert np.all(np.asarray(result.value.center) == 0) and float(result.value.radius) == 0, name
        assert_no_nan(result.value)
    points, pix = cloud(19)
    pix[0, 0] = np.nan
    result = fit_cam(points, pix)
    assert result.result == RESULTS.nonfinite_input
    assert np.all(np.asarray(result.value.world_from_camera) == 0)
    sph = sphere()
    uv = visible_uv(sph, 2)
    pix = observe(sph, uv)
    pix[1] = np.nan
    result = fit_sph(uv, pix, sph)
    assert result.result == RESULTS.nonfinite_input


def eqx_replace_radius(surface, radius):
    return eqx.tree_at(lambda s: s.radius, surface, jnp.asarray(radius, surface.radius.dtype))


def test_degenerate_configurations_are_singular():
    truth = cylinder()
    uv = visible_uv(truth, 21)
    ring = uv.copy()
    ring[:, 1] = 0.5  # all at one v: the scale is undetermined again
    line = uv.copy()
    line[:, 0] = uv[0, 0]  # all at one u: a segment of the axis direction
    one = np.repeat(uv[:1], N, axis=0)
    three = np.zeros(N)
    three[:3] = 1
    cases = {"one uv": (one, None), "one v": (ring, None), "one u": (line, None), "3 weighted": (uv, three)}
    for name, (u, w) in cases.items():
        result = fit_cyl(u, observe(truth, u), perturbed_cylinder(22), w)
        assert result.result == RESULTS.singular, name
        assert float(result.value.radius) == 0, name
        assert not np.isnan(float(result.rms_error)), name
    zero = fit_cyl(uv, observe(truth, uv), perturbed_cylinder(22), np.zeros(N))
    assert zero.result == RESULTS.singular and float(zero.rms_error) == np.inf
    # A camera from collinear points: the roll about their line is free.
    t = np.linspace(-1, 1, N)[:, None]
    points = np.array([0.1, 0.2, -0.1]) + t * np.array([0.3, 0.5, 0.4])
    result = fit_cam(points, project(points)[0], init=perturbed_pose(23))
    assert result.result == RESULTS.singular


def test_points_behind_the_camera_give_no_nan():
    points, pixels = cloud(24)
    points[0] = EYE - 2 * POSE[:, 2]  # 2 units behind the camera
    pixels[0] = [10.0, 20.0]
    weights = np.ones(N)
    weights[0] = 0.0
    result = fit_cam(points, pixels, init=perturbed_pose(25), weights=weights)
    assert result.result == RESULTS.successful
    np.testing.assert_allclose(result.value.world_from_camera, POSE, atol=1e-9)
    # With its weight, the point behind pulls the fit, but nothing becomes NaN.
    result = fit_cam(points, pixels, init=perturbed_pose(25))
    assert np.all(np.isfinite(np.asarray(result.value.world_from_camera)))
    assert np.isfinite(float(result.rms_error))


def test_bad_values_are_a_returned_status_and_raise_with_throw():
    # A start of radius ≤ 0 and a negative weight are the caller's mistakes, returned as
    # `invalid_init` / `invalid_weights` (zeros fitted, nothing raised): no host callback.
    truth = cylinder()
    uv = visible_uv(truth, 26)
    negative_init = fit_cyl(uv, observe(truth, uv), eqx_replace_radius(truth, -1.0))
    assert negative_init.result == RESULTS.invalid_init
    assert float(negative_init.value.radius) == 0 and not np.any(np.asarray(negative_init.inliers))
    assert "radius must be positive" in negative_init.result.message
    weights = np.ones(N)
    weights[2] = -1
    negative_weight = fit_cyl(uv, observe(truth, uv), truth, weights)
    assert negative_weight.result == RESULTS.invalid_weights
    assert float(negative_weight.value.radius) == 0 and float(negative_weight.rms_error) == np.inf
    # With `throw=True` (the float32 program of the throw test) they raise, in call syntax.
    init32 = perturbed_cylinder(1, np.float32)
    with pytest.raises(Exception, match=r"init=Cylinder\(radius=...\)\)` must be positive"):
        bad_init = eqx_replace_radius(init32, -1.0)
        jax.block_until_ready(fit_cyl(uv, observe(truth, uv), bad_init, dtype=np.float32, throw=True))
    with pytest.raises(Exception, match="non-negative"):
        jax.block_until_ready(fit_cyl(uv, observe(truth, uv), init32, weights, dtype=np.float32, throw=True))


def test_the_default_surface_fits_hold_no_host_callback():
    # Lowered only: a program with a host callback (`eqx.error_if`) never enters JAX's
    # persistent compilation cache; the default fits report every failure as a status.
    truth = cylinder()
    uv = visible_uv(truth, 26)
    pixels = observe(truth, uv)
    assert host_callbacks(lambda u, p: jaxtex.fit_cylinder(u, p, camera(), init=truth), uv, pixels) == set()
    points, pix = cloud(24)
    assert host_callbacks(lambda x, p: jaxtex.fit_camera_pose(x, p, camera()), points, pix) == set()
    def thrown(u, p):
        return jaxtex.fit_cylinder(u, p, camera(), init=truth, throw=True)

    assert host_callbacks(thrown, uv, pixels)  # error_if's


def test_structural_mistakes_raise_at_trace_time():
    truth = cylinder()
    uv = visible_uv(truth, 28)
    pixels = observe(truth, uv)
    with pytest.raises(ValueError, match=r"`pixels` must have shape \(24, 2\), got shape \(23, 2\)"):
        jaxtex.fit_cylinder(uv, pixels[:23], camera(), init=truth)
    with pytest.raises(ValueError, match=r"`uv` must have shape \(n, 2\), got shape \(24, 3\)"):
        jaxtex.fit_cylinder(np.zeros((N, 3)), pixels, camera(), init=truth)
    with pytest.raises(ValueError, match="at least 4 points"):
        jaxtex.fit_cylinder(uv[:3], pixels[:3], camera(), init=truth)
    with pytest.raises(ValueError, match="at least 3 points"):
        jaxtex.fit_sphere(uv[:2], pixels[:2], camera(), init=sphere())
    with pytest.raises(ValueError, match="at least 6 points"):
        jaxtex.fit_camera_pose(np.zeros((5, 3)), pixels[:5], camera())
    with pytest.raises(ValueError, match=r"`init` must have shape \(3, 4\)"):
        jaxtex.fit_camera_pose(np.zeros((N, 3)), pixels, camera(), init=np.eye(3))
    with pytest.raises(TypeError, match=r"must be a jaxtex\.Cylinder"):
        jaxtex.fit_cylinder(uv, pixels, camera(), init=sphere())
    with pytest.raises(TypeError, match=r"must be a jaxtex\.PinholeCamera"):
        jaxtex.fit_sphere(uv, pixels, POSE, init=sphere())
    with pytest.raises(ValueError, match="supported: None, 'huber', 'cauchy'"):
        jaxtex.fit_sphere(uv, pixels, camera(), init=sphere(), robust="tukey")
    with pytest.raises(TypeError, match="floating-point"):
        jaxtex.fit_camera_pose(np.zeros((N, 3), np.int32), pixels, camera())


def test_public_api():
    for name in ("fit_camera_pose", "fit_cylinder", "fit_sphere", "PoseFit"):
        assert getattr(jaxtex, name).__module__ == "jaxtex._surface_fit"
    for fn in (jaxtex.fit_camera_pose, jaxtex.fit_cylinder, jaxtex.fit_sphere):
        doc = fn.__doc__
        assert "{outcomes}" not in doc and "{options}" not in doc  # the shared parts filled in
        assert "**Arguments:**" in doc and "`singular`" in doc


def test_a_whole_fit_outside_any_jit_equals_one_inside_the_callers_jit():
    # One whole cylinder fit called outside any jit (its own program, compiled
    # once: `jaxtex/_compile.py`) against the same fit traced into the
    # caller's `jax.jit`.
    truth = cylinder()
    uv = visible_uv(truth, 40)[:8]
    pixels = observe(truth, uv, noise=0.3, seed=40)
    init = perturbed_cylinder(41)
    weights = np.ones(len(uv))
    eager = jaxtex.fit_cylinder(
        jnp.asarray(uv), jnp.asarray(pixels), camera(), init=init, weights=jnp.asarray(weights)
    )
    jitted = fit_cyl(uv, pixels, init, weights)
    assert eager.result == jitted.result == RESULTS.successful
    # Rounding differs between the two programs: a stopping test may pass a step apart.
    assert abs(int(eager.num_steps) - int(jitted.num_steps)) <= 2
    for a, b in zip(jax.tree_util.tree_leaves(eager.value), jax.tree_util.tree_leaves(jitted.value)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(float(eager.rms_error), float(jitted.rms_error), rtol=1e-9)


# ------------------------------------------------------------ reading a fit


def test_a_robust_fit_reports_its_inliers_and_prints_one_line():
    # The data of `test_robust_fit_ignores_outliers` (the same program): 4
    # mis-clicks of 24, 40+ px off; the rest within τ = 3·scale = 3 px.
    truth = cylinder()
    uv = visible_uv(truth, 8)
    pixels = observe(truth, uv, noise=0.3, seed=9)
    pixels[:4] += np.array([[40.0, -25.0], [-30.0, 35.0], [25.0, 30.0], [-45.0, -20.0]])
    robust = fit_cyl(uv, pixels, perturbed_cylinder(10), robust="cauchy", scale=1.0)
    assert robust.result == jaxtex.FitResult.successful
    assert np.array_equal(np.asarray(robust.inliers), np.arange(N) >= 4)
    assert int(robust.num_inliers) == N - 4
    assert float(robust.inlier_rms_error) < 0.6 < 10 < float(robust.rms_error)
    text = repr(robust)
    pattern = r"PoseFit\(Cylinder, successful, \d+ steps, rms [\d.]+ px, 20/24 inliers \(rms 0\.\d+ px\)\)"
    assert re.fullmatch(pattern, text), text


def test_a_batch_of_pose_fits_prints_its_outcomes_and_compares_under_vmap():
    truth = cylinder()
    uv = np.stack([visible_uv(truth, 20 + k) for k in range(3)])
    pixels = np.stack([observe(truth, uv[k], noise=0.3, seed=k) for k in range(3)])
    init = jax.tree_util.tree_map(lambda *xs: np.stack(xs), *[perturbed_cylinder(30 + k) for k in range(3)])

    def verdict(uv, pixels, init):
        fitted = fit_cyl(uv, pixels, init)  # the batched program of `test_vmap_over_problems_matches_a_loop`
        return fitted, fitted.result == jaxtex.FitResult.successful

    batched, successful = jax.vmap(verdict)(uv, pixels, init)
    assert successful.shape == (3,) and bool(jnp.all(successful))
    assert repr(batched) == "PoseFit(Cylinder, batch of shape (3,): 3 successful)"
    assert batched.inliers.shape == (3, N) and bool(jnp.all(batched.num_inliers == N))


# The `functools.partial` form of the docstrings' jit (the `static_argnames`
# form is `_cylinder` and the others above, called with `robust=...`).
_huber_sphere = jax.jit(functools.partial(jaxtex.fit_sphere, robust="huber"))


def test_the_callers_jit_with_a_string_option_by_partial():
    truth = sphere()
    uv = visible_uv(truth, 2)
    turned = SPHERE["frame"] @ frame(0.1, -0.1, 0.1)
    init = sphere(center=SPHERE["center"] + [0.06, -0.05, 0.04], frame=turned)
    result = _huber_sphere(jnp.asarray(uv), jnp.asarray(observe(truth, uv)), camera(), init=init)
    assert result.result == RESULTS.successful
    assert max(pose_error(result.value, truth)) < 1e-9  # noiseless: Huber's minimum is the truth
    assert repr(result).startswith("PoseFit(Sphere, successful, ")
    for fn in (jaxtex.fit_camera_pose, jaxtex.fit_cylinder, jaxtex.fit_sphere):
        assert f"functools.partial(jaxtex.{fn.__name__}" in fn.__doc__ and "static_argnames" in fn.__doc__
