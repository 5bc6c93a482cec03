"""Footprints: exact screen-space Jacobians and the MIP level they select.

Hand-computed oracles: for an affine `src_from_dst` with upper-left block A,
the footprint in texels of level 0 is A itself (texels are source pixels), so

- scaling by s:                 gl = singular = log2 s,    pbrt = log2 2s;
- x by 4, y by 1 (A = diag(4, 1)): gl = singular = 2,      pbrt = 3;
- A = diag(4, 1) · R(30°):      columns (4 cos 30°, sin 30°), (−4 sin 30°, cos 30°)
  of norms 3.5 and √4.75, σ₁ = 4: gl = log2 3.5, singular = 2,
  pbrt = log2(2 · 4 cos 30°) — the GL rule is not rotation invariant.

All levels are clamped to [0, num_levels − 1] = [0, 4] for the 12×16 texture.
"""

import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import (
    assert_dtype,
    assert_eager_matches_jit,
    assert_grad_matches_fd,
    assert_vmap_matches_loop,
)
from hypothesis import given
from hypothesis import strategies as st

import jaxtex
from jaxtex._footprint import hit_uv_jacobian, singular_values
from jaxtex._rotations import rotation_exp
from jaxtex._scene import _footprint, _hit

SHAPE = (12, 16)  # (H, W) of the texture: non-square, so rows u and v scale differently
HEIGHT, WIDTH = SHAPE
MAX_LEVEL = 4  # 12×16 → 6×8 → 3×4 → 1×2 → 1×1
MEASURES = ("gl", "singular", "pbrt")
# Pixels at which the (constant) Jacobian of an affine map is evaluated.
PIXELS = jnp.array([[0.0, 0.0], [3.25, 7.5], [10.0, 2.0], [-4.0, 30.0]])
TO_UV = jnp.diag(jnp.array([1 / WIDTH, 1 / HEIGHT]))  # texels of level 0 → uv


def rotation(degrees):
    t = math.radians(degrees)
    return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])


def affine(A, shift=(0.7, -1.3)):
    """`src_from_dst` with upper-left block A (a translation does not change the footprint)."""
    H = np.eye(3)
    H[:2, :2] = A
    H[:2, 2] = shift
    return jnp.asarray(H)


def uv_of_pixel(src_from_dst):
    """The map a backward warp evaluates: destination pixel → source uv."""
    return lambda p: jaxtex.pixel_to_uv(jaxtex.apply_homography(src_from_dst, p), SHAPE)


@functools.partial(jax.jit, static_argnames="measure")
def levels_through(src_from_dst, pixels, lod_bias=0.0, *, measure):
    _, J = jaxtex.uv_jacobian(uv_of_pixel(src_from_dst), pixels)
    return jaxtex.mip_level(J, SHAPE, lod_bias=lod_bias, measure=measure)


# A perspective map (generic: nonzero projective row) and points in front of it.
PERSPECTIVE = jnp.array([[1.3, 0.2, 0.5], [-0.1, 0.9, 2.0], [0.004, -0.006, 1.0]])
POINTS = jnp.array([[0.0, 0.0], [5.5, 3.25], [10.0, 8.0], [-2.0, 11.0], [15.0, -1.0]])

COS = math.cos(math.radians(30))
KNOWN = [
    # (A of src_from_dst, {measure: λ})
    (2 * np.eye(2), {"gl": 1.0, "singular": 1.0, "pbrt": 2.0}),
    (4 * np.eye(2), {"gl": 2.0, "singular": 2.0, "pbrt": 3.0}),
    (0.5 * np.eye(2), {"gl": 0.0, "singular": 0.0, "pbrt": 0.0}),  # magnification: log2 ½ clamped
    (np.diag([4.0, 1.0]), {"gl": 2.0, "singular": 2.0, "pbrt": 3.0}),
    (np.diag([1.0, 8.0]), {"gl": 3.0, "singular": 3.0, "pbrt": 4.0}),
    (np.diag([4.0, 1.0]) @ rotation(30), {"gl": math.log2(3.5), "singular": 2.0, "pbrt": math.log2(8 * COS)}),
    (64 * np.eye(2), {"gl": 4.0, "singular": 4.0, "pbrt": 4.0}),  # clamped at the 1×1 level
]


@pytest.mark.parametrize("measure", MEASURES)
@pytest.mark.parametrize("case", range(len(KNOWN)))
def test_mip_level_of_known_maps(case, measure):
    A, expected = KNOWN[case]
    levels = levels_through(affine(A), PIXELS, measure=measure)
    np.testing.assert_allclose(levels, np.full(len(PIXELS), expected[measure]), rtol=0, atol=1e-12)


def test_gl_and_singular_differ_for_a_rotated_anisotropic_map():
    A = np.diag([4.0, 1.0]) @ rotation(30)
    gl, singular = (levels_through(affine(A), PIXELS, measure=m) for m in ("gl", "singular"))
    assert np.all(np.asarray(singular) - np.asarray(gl) > 0.19)  # 2 − log2 3.5 = 0.1926


def test_singular_measure_is_rotation_invariant_and_gl_is_not():
    # A screen-space rotation J → J R mixes the columns GL measures; the
    # singular values do not change. A texture-space rotation R J keeps the
    # column norms, so GL is invariant under that one.
    J = TO_UV @ jnp.diag(jnp.array([8.0, 2.0]))
    for degrees in (45.0, 30.0, 117.0):
        R = jnp.asarray(rotation(degrees))
        screen = TO_UV @ jnp.diag(jnp.array([8.0, 2.0])) @ R
        texture = TO_UV @ R @ jnp.diag(jnp.array([8.0, 2.0]))
        for rotated in (screen, texture):
            np.testing.assert_allclose(
                jaxtex.mip_level(rotated, SHAPE, measure="singular"), 3.0, rtol=0, atol=1e-12
            )
        np.testing.assert_allclose(jaxtex.mip_level(texture, SHAPE, measure="gl"), 3.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(jaxtex.mip_level(J, SHAPE, measure="gl"), 3.0, rtol=0, atol=1e-12)
    screen45 = TO_UV @ jnp.diag(jnp.array([8.0, 2.0])) @ jnp.asarray(rotation(45))
    # Both columns of diag(8, 2) R(45°) have norm √34.
    gl = jaxtex.mip_level(screen45, SHAPE, measure="gl")
    np.testing.assert_allclose(gl, math.log2(math.sqrt(34)), atol=1e-12)


@pytest.mark.parametrize("measure", MEASURES)
def test_lod_bias_shifts_then_clamps(measure):
    A = 2 * np.eye(2)  # gl = singular = 1, pbrt = 2
    base = {"gl": 1.0, "singular": 1.0, "pbrt": 2.0}[measure]
    for bias in (0.5, -0.75, -5.0, 10.0, 1.25):
        got = levels_through(affine(A), PIXELS, jnp.asarray(bias), measure=measure)
        np.testing.assert_allclose(got, np.full(len(PIXELS), np.clip(base + bias, 0, MAX_LEVEL)), atol=1e-12)


def test_lod_bias_has_unit_gradient_inside_the_range():
    J = TO_UV @ jnp.diag(jnp.array([3.0, 1.5]))
    grad = jax.grad(lambda b: jaxtex.mip_level(J, SHAPE, lod_bias=b))(0.25)
    assert float(grad) == 1.0


def test_num_levels_sets_the_clamp():
    J = TO_UV @ (64 * jnp.eye(2))
    assert float(jaxtex.mip_level(J, SHAPE, num_levels=3)) == 2.0
    assert float(jaxtex.mip_level(J, SHAPE, num_levels=1)) == 0.0
    # Unclamped: 64 texels. (log2 of a power of two is not exactly an integer in XLA.)
    np.testing.assert_allclose(jaxtex.mip_level(jnp.eye(2) * 64 / 4096, (4096, 4096)), 6.0, rtol=1e-14)


@pytest.mark.parametrize("measure", MEASURES)
@pytest.mark.parametrize("J", [np.zeros((2, 2)), np.diag([0.0, 1e-300]), np.diag([0.2, 0.0])])
def test_zero_and_degenerate_jacobians_are_finite_with_finite_gradient(J, measure):
    # Pure magnification (J = 0), a subnormal-sized footprint and a rank-1 one: no log2(0).
    J = jnp.asarray(J)
    level = jaxtex.mip_level(J, SHAPE, measure=measure)
    grad = jax.grad(lambda J: jaxtex.mip_level(J, SHAPE, measure=measure))(J)
    assert np.isfinite(float(level)) and np.all(np.isfinite(np.asarray(grad)))
    if float(jnp.max(jnp.abs(J))) < 1e-100:
        assert float(level) == 0.0
        np.testing.assert_array_equal(grad, 0.0)  # flat: clamped at level 0


@pytest.mark.parametrize("measure", MEASURES)
def test_mip_level_gradient_matches_finite_differences(measure):
    # λ strictly inside (0, 4), distinct column norms, distinct singular
    # values, a unique largest |J_ij|: a smooth point for every measure.
    J = TO_UV @ jnp.array([[3.1, -0.7], [1.2, 1.9]])
    level = jax.jit(functools.partial(jaxtex.mip_level, texture_shape=SHAPE, measure=measure))
    assert 0.5 < float(level(J)) < 3.5
    assert_grad_matches_fd(level, J, rtol=1e-6)


@pytest.mark.parametrize("measure", MEASURES)
def test_mip_level_eager_jit_vmap_and_batch_shapes(measure):
    rng = np.random.default_rng(0)
    Js = jnp.asarray(rng.normal(size=(3, 2, 2, 2)) * 0.3)
    f = jax.jit(functools.partial(jaxtex.mip_level, texture_shape=SHAPE, measure=measure))
    assert_eager_matches_jit(f, Js, rtol=1e-12, atol=1e-12)
    assert_vmap_matches_loop(f, Js, rtol=1e-12, atol=1e-12)
    assert f(Js).shape == (3, 2)
    assert f(Js[0, 0]).shape == ()


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_dtypes_are_kept(dtype):
    # Output dtypes are fixed at trace time: `eval_shape` tells without compiling.
    J = jnp.asarray(TO_UV @ jnp.diag(jnp.array([3.0, 1.5])), dtype)
    for measure in MEASURES:
        f = functools.partial(jaxtex.mip_level, texture_shape=SHAPE, measure=measure, lod_bias=0.5)
        assert_dtype(jax.eval_shape(f, J), dtype)
    f = functools.partial(jaxtex.uv_jacobian, uv_of_pixel(PERSPECTIVE.astype(dtype)))
    assert_dtype(jax.eval_shape(f, POINTS.astype(dtype)), dtype)
    assert_dtype(jax.eval_shape(singular_values, J), dtype)


# --- uv_jacobian and the homography closed form ---------------------------------


def closed_form(src_from_dst, points):
    # The closed form: diag(1/W, 1/H) · ∂(source pixel)/∂(destination pixel).
    return jnp.einsum("ij,...jk->...ik", TO_UV, jaxtex.homography_jacobian(src_from_dst, points))


@jax.jit
def jacobians_three_ways(src_from_dst, points):
    uv, J = jaxtex.uv_jacobian(uv_of_pixel(src_from_dst), points)
    by_jacfwd = jax.vmap(jax.jacfwd(uv_of_pixel(src_from_dst)))(points)
    return uv, J, by_jacfwd, closed_form(src_from_dst, points)


def test_uv_jacobian_of_a_homography_equals_closed_form_and_jacfwd():
    uv, J, by_jacfwd, by_formula = jacobians_three_ways(PERSPECTIVE, POINTS)
    np.testing.assert_allclose(uv, uv_of_pixel(PERSPECTIVE)(POINTS), rtol=1e-14)
    np.testing.assert_allclose(J, by_jacfwd, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(J, by_formula, rtol=1e-12, atol=1e-15)
    assert not np.allclose(J[0], J[2])  # perspective: the footprint varies over the image


@given(st.integers(0, 2**32 - 1))
def test_uv_jacobian_closed_form_property(seed):
    rng = np.random.default_rng(seed)
    H = np.eye(3) + rng.normal(size=(3, 3)) * np.array([[0.4, 0.4, 3], [0.4, 0.4, 3], [0.01, 0.01, 0]])
    points = rng.uniform(-5, 20, size=POINTS.shape)
    _, J, by_jacfwd, by_formula = jacobians_three_ways(jnp.asarray(H), jnp.asarray(points))
    scale = np.max(np.abs(by_jacfwd), axis=(-2, -1), keepdims=True)
    np.testing.assert_allclose(J / scale, by_jacfwd / scale, atol=1e-12)
    np.testing.assert_allclose(J / scale, by_formula / scale, atol=1e-11)


def test_homography_jacobian_matches_autodiff():
    # `homography_jacobian` is ∂(H p)/∂p itself, in pixels.
    auto = jax.vmap(jax.jacfwd(lambda p: jaxtex.apply_homography(PERSPECTIVE, p)))(POINTS)
    np.testing.assert_allclose(jaxtex.homography_jacobian(PERSPECTIVE, POINTS), auto, rtol=1e-12, atol=1e-15)


def test_uv_jacobian_batch_shapes_eager_jit_vmap():
    g = jax.jit(functools.partial(jaxtex.uv_jacobian, uv_of_pixel(PERSPECTIVE)))
    for leading in ((), (1,), (3, 1, 2)):
        uv, J = jax.eval_shape(g, jnp.zeros(leading + (2,)))
        assert uv.shape == leading + (2,) and J.shape == leading + (2, 2)
    assert_eager_matches_jit(g, POINTS, rtol=1e-12, atol=1e-12)
    assert_vmap_matches_loop(g, POINTS[:, None], rtol=1e-12, atol=1e-12)


def test_uv_jacobian_is_differentiable_in_the_map():
    # Gradients flow through the footprint into the map's parameters (no stop_gradient).
    @jax.jit
    def level(H):
        _, J = jaxtex.uv_jacobian(uv_of_pixel(H), POINTS[1])
        return jaxtex.mip_level(J, SHAPE, measure="singular")

    H = affine(np.diag([3.0, 1.3]) @ rotation(20))
    assert_grad_matches_fd(level, H, rtol=1e-6)
    assert np.abs(np.asarray(jax.grad(level)(H))).max() > 0.1


# --- singular values -----------------------------------------------------------


@given(st.integers(0, 2**32 - 1))
def test_singular_values_match_numpy(seed):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(8, 2, 2)) * 10.0 ** rng.uniform(-3, 3, size=(8, 1, 1))
    s1, s2 = singular_values(jnp.asarray(J))
    expected = np.linalg.svd(J, compute_uv=False)
    scale = expected[:, :1]
    np.testing.assert_allclose(np.stack([s1, s2], -1) / scale, expected / scale, atol=1e-13)
    assert np.all(np.asarray(s1) >= np.asarray(s2)) and np.all(np.asarray(s2) >= 0)


def test_singular_values_at_extreme_anisotropy():
    for ratio in (1e3, 1e6, 1e9):
        J = rotation(20) @ np.diag([ratio, 1.0]) @ rotation(-65)
        s1, s2 = singular_values(jnp.asarray(J))
        np.testing.assert_allclose([s1, s2], [ratio, 1.0], rtol=1e-6)


def test_singular_values_float32_cancellation_regression():
    # Bug (fixed): σ₂ = √((‖J‖²_F − √(‖J‖⁴_F − 4 det²))/2) lost half the
    # digits; for a rotated diag(1e4, 1) in float32 it returned σ₂ = 0.
    J = jnp.asarray(rotation(17) @ np.diag([1e4, 1.0]) @ rotation(-17), jnp.float32)
    s1, s2 = singular_values(J)
    expected = np.linalg.svd(np.asarray(J, np.float64), compute_uv=False)
    np.testing.assert_allclose(s1, expected[0], rtol=1e-6)
    np.testing.assert_allclose(s2, expected[1], atol=1e4 * 2e-7 * 4)  # rounding × σ₁, as an SVD


def test_singular_values_float32_overflow_regression():
    # Bug (fixed): ‖J‖⁴_F overflowed float32 for entries beyond ~4e9 (the
    # footprint of a pixel just below the horizon), giving σ₁ = inf and
    # non-finite gradients in the anisotropic filter's singular axes.
    J = jnp.asarray(np.diag([1e10, 1.0]) @ rotation(30), jnp.float32)
    s1, s2 = singular_values(J)
    expected = np.linalg.svd(np.asarray(J, np.float64), compute_uv=False)
    np.testing.assert_allclose(s1, expected[0], rtol=1e-6)
    assert float(s2) <= 1e10 * 1e-6  # rounding × σ₁: σ₂ is not resolvable in float32 here
    grad = jax.grad(lambda J: singular_values(J)[0] + singular_values(J)[1])(J)
    assert np.all(np.isfinite(np.asarray(grad)))
    J_uv = J / jnp.array([[WIDTH], [HEIGHT]], jnp.float32)  # so that J is the texel footprint
    level = jaxtex.mip_level(J_uv, SHAPE, measure="singular", num_levels=64)
    np.testing.assert_allclose(level, math.log2(1e10), rtol=1e-6)


def test_singular_values_gradient():
    J = jnp.array([[3.1, -0.7], [1.2, 1.9]])
    assert_grad_matches_fd(lambda J: singular_values(J)[0], J, rtol=1e-6)
    assert_grad_matches_fd(lambda J: singular_values(J)[1], J, rtol=1e-6)
    for degenerate in (jnp.zeros((2, 2)), jnp.eye(2), jnp.array([[1.0, 2.0], [2.0, 4.0]])):
        for k in (0, 1):
            assert np.all(np.isfinite(np.asarray(jax.grad(lambda J: singular_values(J)[k])(degenerate))))


# --- bad input -----------------------------------------------------------------


def test_unknown_measure_lists_the_supported_ones():
    with pytest.raises(ValueError, match="'gl', 'singular', 'pbrt'"):
        jaxtex.mip_level(jnp.eye(2), SHAPE, measure="max")


def test_bad_shapes_and_dtypes_are_refused():
    with pytest.raises(ValueError, match=r"\(\.\.\., 2, 2\)"):
        jaxtex.mip_level(jnp.ones((2, 3)), SHAPE)
    with pytest.raises(ValueError, match=r"\(\.\.\., 2, 2\)"):
        jaxtex.mip_level(jnp.ones((4,)), SHAPE)
    with pytest.raises(TypeError, match="floating"):
        jaxtex.mip_level(jnp.ones((2, 2), jnp.int32), SHAPE)
    with pytest.raises(TypeError, match="half precision"):
        jaxtex.mip_level(jnp.ones((2, 2), jnp.float16), SHAPE)
    with pytest.raises(ValueError, match="texture_shape"):
        jaxtex.mip_level(jnp.eye(2), (12,))
    with pytest.raises(ValueError, match=r"\(\.\.\., 2\)"):
        jaxtex.uv_jacobian(uv_of_pixel(PERSPECTIVE), jnp.ones((3, 3)))


# --- footprints at a ray's hit ----------------------------------------------------

HIT_CAMERA = jaxtex.PinholeCamera.look_at([0.3, -3.0, 2.0], [0.0, 0.5, 0.0], (48, 64), fov_y=50.0)
TILTED = rotation_exp(jnp.array([0.3, -0.2, 0.5]))
HIT_PIXELS = jnp.array([[28.5, 16.25], [36.5, 20.25], [24.5, 32.25], [20.5, 36.25]])


def _hit_object(surface):
    surfaces = {
        "sphere": jaxtex.Sphere([0.0, 0.5, 0.0], 1.5, TILTED),
        "cylinder": jaxtex.Cylinder([0.0, 0.5, -2.0], 1.5, 4.0, TILTED),
    }
    return jaxtex.SceneObject(surfaces[surface], jaxtex.Material(filter="trilinear"))


@jax.jit
def _tangent_plane_and_autodiff(obj, pixel):
    """(J from the tangent plane at the hit, J by jacfwd through ray, intersection and uv), hit."""
    hit = _hit(HIT_CAMERA, obj, pixel)
    autodiff = jaxtex.uv_jacobian(lambda p: _hit(HIT_CAMERA, obj, p).uv, pixel)[1]
    return _footprint(HIT_CAMERA, obj, pixel, hit)[1], autodiff, hit.hit


@pytest.mark.parametrize("surface", ["sphere", "cylinder"])
def test_the_tangent_plane_footprint_is_the_derivative_of_the_whole_hit(surface):
    obj = _hit_object(surface)
    closed, autodiff, hit = jax.vmap(_tangent_plane_and_autodiff, in_axes=(None, 0))(obj, HIT_PIXELS)
    assert np.all(hit)  # every pixel sees the surface, so the comparison is not vacuous
    scale = np.abs(np.asarray(autodiff)).max(axis=(-2, -1), keepdims=True)
    np.testing.assert_allclose(np.asarray(closed) / scale, np.asarray(autodiff) / scale, atol=1e-12)


@pytest.mark.parametrize("surface", ["sphere", "cylinder"])
def test_the_tangent_plane_footprint_is_differentiable_in_the_surface(surface):
    # ∂J/∂radius: the closed form's derivative, against finite differences and autodiff's.
    obj = _hit_object(surface)

    @jax.jit
    def both(radius):  # J[0, 1], closed form and autodiff, scaled to order 1
        moved = eqx.tree_at(lambda o: o.surface.radius, obj, radius)
        closed, autodiff, _ = _tangent_plane_and_autodiff(moved, HIT_PIXELS[1])
        return 100 * jnp.stack([closed[0, 1], autodiff[0, 1]])

    radius, step = 1.5, 1e-6
    closed, autodiff = np.asarray(jax.jit(jax.jacfwd(both))(jnp.asarray(radius)))
    numeric = (np.asarray(both(radius + step)) - np.asarray(both(radius - step))) / (2 * step)
    assert abs(closed) > 1e-3  # the entry depends on the radius: the comparison is not vacuous
    np.testing.assert_allclose(closed, numeric[0], rtol=1e-6)
    np.testing.assert_allclose(closed, autodiff, rtol=1e-10)


def _random_hit_inputs(rng, n):
    p_u, p_v, w = (rng.normal(size=(n, 3)) for _ in range(3))
    depth = rng.uniform(0.5, 5.0, size=n)
    steps = rng.normal(size=(n, 2, 3)) * 1e-2
    return tuple(jnp.asarray(a) for a in (p_u, p_v, w, depth, steps))


def _hit_jacobian(p_u, p_v, w, depth, steps):
    return hit_uv_jacobian((p_u, p_v), w, depth, (steps[0], steps[1]))


def test_hit_uv_jacobian_inverts_the_tangents():
    # J maps each pixel axis's move of the hit, ∂P/∂p_j, back to uv: P_u J[0, j] + P_v J[1, j] = ∂P/∂p_j,
    # and ∂P/∂p_j lies in the tangent plane.
    p_u, p_v, w, depth, steps = _random_hit_inputs(np.random.default_rng(3), 16)
    J = np.asarray(jax.vmap(_hit_jacobian)(p_u, p_v, w, depth, steps))
    moves = np.asarray(p_u)[:, :, None] * J[:, None, 0] + np.asarray(p_v)[:, :, None] * J[:, None, 1]
    m = np.cross(p_u, p_v)
    np.testing.assert_allclose(np.einsum("nij,ni->nj", moves, m), 0.0, atol=1e-12)
    # Each move is the offset ray's: depth · e_j plus a multiple of w (the ray's own direction).
    for j in range(2):
        rest = moves[:, :, j] - np.asarray(depth)[:, None] * np.asarray(steps)[:, j]
        np.testing.assert_allclose(np.cross(rest, w), 0.0, atol=1e-12)


def test_hit_uv_jacobian_eager_jit_vmap_and_gradient():
    args = _random_hit_inputs(np.random.default_rng(4), 4)
    f = jax.jit(_hit_jacobian)
    assert_eager_matches_jit(f, *(a[0] for a in args), rtol=1e-12, atol=1e-12)
    assert_vmap_matches_loop(f, *args, rtol=1e-12, atol=1e-12)
    for k in range(len(args)):
        def entry(x, k=k):
            return f(*(x if i == k else a[0] for i, a in enumerate(args))).sum()

        assert_grad_matches_fd(entry, args[k][0], rtol=1e-6)


@pytest.mark.parametrize("singular", ["pole", "grazing"])
def test_hit_uv_jacobian_is_finite_where_the_footprint_is_not_defined(singular):
    # A sphere's pole (∂P/∂u = 0: m = 0) and a ray along the tangent plane (m · w = 0):
    # values and gradients finite.
    p_u, p_v, w = jnp.array([1.0, 0.0, 0.0]), jnp.array([0.0, 1.0, 0.0]), jnp.array([0.5, 0.5, 2.0])
    if singular == "pole":
        p_u = jnp.zeros(3)
    else:
        w = jnp.array([0.5, 0.5, 0.0])
    steps = jnp.array([[1e-2, 0.0, 0.0], [0.0, 1e-2, 0.0]])
    J = _hit_jacobian(p_u, p_v, w, 2.0, steps)
    grads = jax.grad(lambda *a: _hit_jacobian(*a).sum(), argnums=(0, 1, 2, 3, 4))(p_u, p_v, w, 2.0, steps)
    assert np.all(np.isfinite(np.asarray(J)))
    assert all(np.all(np.isfinite(np.asarray(g))) for g in grads)
