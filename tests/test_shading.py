"""Shading: `phong`, `height_gradient`, `bump_normal`.

Oracles: Phong's formula evaluated directly in numpy; Blinn's perturbed normal
against the exact normal of the displaced surface P + B N̂ (by autodiff,
`displaced_normal`) — exact on a plane, error O(B²) on the sphere and
cylinder, with the rate fitted; Blinn's formula as published, and the
lecture's simplified orthogonal form; texture partials against the analytic
gradient of the function that made the texture. Every jitted function is
jitted once here; batches have the fixed size N.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import (
    assert_dtype,
    assert_eager_matches_jit,
    assert_raises_wrong_shape,
    assert_vmap_matches_loop,
    frame,
    numerical_grad,
)
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import jaxtex

N = 16
RNG = np.random.default_rng(0)

phong = jax.jit(jaxtex.phong)
bump_normal = jax.jit(jaxtex.bump_normal)
texture_gradient = jax.jit(
    lambda texture, uv, wrap: jax.vmap(lambda q: jaxtex.height_gradient(texture, q, wrap=wrap))(uv),
    static_argnames="wrap",
)


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle(a, b):
    """Angle between vectors (last axis), accurate for tiny angles."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


# --- Phong ------------------------------------------------------------------------


def reference_phong(normal, to_viewer, to_lights, intensity, ambient, k_a, k_d, k_s, shininess):
    """I = k_a I_a + Σ_i I_i (k_d max(N·L_i, 0) + k_s [N·L_i > 0] max(V·R_i, 0)^n), R_i = 2(N·L_i) N − L_i."""
    n, v = unit(np.asarray(normal)), unit(np.asarray(to_viewer))
    total = np.asarray(k_a) * np.asarray(ambient)
    for light, i_light in zip(unit(np.asarray(to_lights)), intensity):
        n_dot_l = n @ light
        r = 2 * n_dot_l * n - light
        specular = max(r @ v, 0.0) ** shininess if n_dot_l > 0 else 0.0
        total = total + i_light * (np.asarray(k_d) * max(n_dot_l, 0.0) + np.asarray(k_s) * specular)
    return total


NORMAL = np.array([0.2, -0.1, 1.7])  # not unit: normalized by phong
VIEWER = np.array([0.3, 0.4, 1.0])
LIGHTS = np.array([[0.5, 0.2, 1.0], [0.9, 0.9, 0.2], [0.3, 0.1, -1.0], [-0.36, -0.5, 1.0]])
INTENSITY = np.array([[1.0, 0.9, 0.8], [0.5, 0.5, 0.6], [2.0, 2.0, 2.0], [0.7, 0.2, 0.1]])
MATERIAL = {
    "ambient": np.array([0.1, 0.2, 0.3]),
    "k_a": np.array([0.9, 0.8, 0.7]),
    "k_d": np.array([0.6, 0.5, 0.4]),
    "k_s": np.array([0.3, 0.35, 0.4]),
    "shininess": 7.0,
}


def test_phong_matches_the_formula_for_several_lights():
    out = phong(NORMAL, VIEWER, LIGHTS, INTENSITY, **MATERIAL)
    np.testing.assert_allclose(
        out, reference_phong(NORMAL, VIEWER, LIGHTS, INTENSITY, **MATERIAL), rtol=1e-13
    )
    n = unit(NORMAL)
    n_dot_l = unit(LIGHTS) @ n
    reflected = 2 * n_dot_l[:, None] * n - unit(LIGHTS)
    v_dot_r = reflected @ unit(VIEWER)
    # The light set covers every case: lit with a highlight, behind the surface, lit beyond the highlight.
    assert (
        np.any((n_dot_l > 0) & (v_dot_r > 0))
        and np.any(n_dot_l < 0)
        and np.any((n_dot_l > 0) & (v_dot_r < 0))
    )


@given(
    arrays(np.float64, 3, elements=st.floats(-1, 1)),
    arrays(np.float64, 3, elements=st.floats(-1, 1)),
    arrays(np.float64, (4, 3), elements=st.floats(-1, 1)),
    st.floats(1.0, 200.0),
)
def test_phong_matches_the_formula_for_drawn_directions(normal, viewer, lights, shininess):
    normal, viewer, lights = normal + [0, 0, 1.5], viewer + [0, 0, 1.5], lights + [0.1, 0, 0.05]
    material = {**MATERIAL, "shininess": shininess}
    out = phong(normal, viewer, lights, INTENSITY, **material)
    np.testing.assert_allclose(
        out, reference_phong(normal, viewer, lights, INTENSITY, **material), rtol=1e-11, atol=1e-14
    )


def test_phong_specular_is_zero_where_the_light_is_behind_or_grazing():
    """N·L < 0 or = 0 makes no highlight, even where the viewer sits on the mirror direction R."""
    n = np.array([0.0, 0.0, 1.0])
    ambient_only = MATERIAL["k_a"] * MATERIAL["ambient"]
    for light in (np.array([0.0, 0.6, -0.8]), np.array([1.0, 0.0, 0.0])):
        mirror = 2 * (n @ light) * n - light  # V = R: (V·R)^n = 1 if it were not masked
        out = phong(n, mirror, light[None], INTENSITY[:1], **MATERIAL)
        np.testing.assert_allclose(out, ambient_only, rtol=1e-15)
    # In front, on the mirror direction: the full highlight k_s + k_d (N·L).
    light = unit(np.array([0.0, 0.6, 0.8]))
    out = phong(n, 2 * (n @ light) * n - light, light[None], INTENSITY[:1], **MATERIAL)
    expected = ambient_only + INTENSITY[0] * (MATERIAL["k_d"] * 0.8 + MATERIAL["k_s"])
    np.testing.assert_allclose(out, expected, rtol=1e-14)


GRAD_PHONG = jax.jit(jax.grad(lambda *a, **k: jnp.sum(jaxtex.phong(*a, **k)), argnums=(0, 1, 2, 3)))
GRAD_PHONG_MATERIAL = jax.jit(jax.grad(lambda m, *a: jnp.sum(jaxtex.phong(*a, **m))))


@pytest.mark.parametrize("shininess", [1e3, 1.0, 0.5])
def test_phong_gradients_are_finite_for_large_shininess_and_at_the_clamps(shininess):
    n = np.array([0.0, 0.0, 1.0])
    light = unit(np.array([0.0, 0.6, 0.8]))
    mirror = 2 * (n @ light) * n - light
    cases = {
        "V = R": (mirror, light),
        "V·R = 1 − 1e-9": (unit(mirror + [1e-4, 0, 0]), light),
        "V·R = 0": (np.array([1.0, 0.0, 0.0]), light),
        "V·R < 0": (unit(np.array([0.0, -0.6, 0.1])), light),
        "N·L = 0": (mirror, np.array([1.0, 0.0, 0.0])),
        "N·L < 0": (mirror, np.array([0.0, 0.6, -0.8])),
    }
    for name, (viewer, light) in cases.items():
        args = (n, viewer, np.stack([light, light]), INTENSITY[:2])
        material = {**MATERIAL, "shininess": shininess}
        for leaf in jax.tree_util.tree_leaves(
            (GRAD_PHONG(*args, **material), GRAD_PHONG_MATERIAL(material, *args))
        ):
            assert np.all(np.isfinite(leaf)), (name, shininess)


def test_phong_without_specular_traces_no_power_and_equals_k_s_zero():
    args = (NORMAL, VIEWER, LIGHTS, INTENSITY)
    material = {k: v for k, v in MATERIAL.items() if k != "k_s"}
    without = str(jax.make_jaxpr(lambda *a: jaxtex.phong(*a, **material))(*args))
    with_ = str(jax.make_jaxpr(lambda *a: jaxtex.phong(*a, **MATERIAL))(*args))
    assert "pow" not in without
    assert "pow" in with_, "the check must be able to see the specular term"
    np.testing.assert_allclose(
        phong(*args, **material), phong(*args, **{**material, "k_s": np.zeros(3)}), rtol=1e-15
    )


# --- Height gradients from textures and functions ------------------------------

TWO_PI = 2 * math.pi


def periodic_height(uv):
    u, v = uv[..., 0], uv[..., 1]
    return jnp.sin(TWO_PI * u + 0.3) * jnp.cos(TWO_PI * v) + 0.3 * jnp.sin(2 * TWO_PI * v + 1.0)


def periodic_height_gradient(uv):
    u, v = uv[..., 0], uv[..., 1]
    du = TWO_PI * np.cos(TWO_PI * u + 0.3) * np.cos(TWO_PI * v)
    dv = -TWO_PI * np.sin(TWO_PI * u + 0.3) * np.sin(TWO_PI * v) + 0.3 * 2 * TWO_PI * np.cos(
        2 * TWO_PI * v + 1.0
    )
    return du, dv


def texture_of(height, shape):
    """Texel (i, j) holds the height at its centre ((j + ½)/W, (i + ½)/H)."""
    h, w = shape
    v, u = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w, indexing="ij")
    return np.asarray(height(np.stack([u, v], axis=-1)))[..., None]


POINTS_UV = RNG.uniform(0, 1, (N, 2))


def test_height_gradient_of_a_function_is_its_exact_gradient():
    b_u, b_v = jax.jit(jax.vmap(lambda q: jaxtex.height_gradient(periodic_height, q)))(POINTS_UV)
    du, dv = periodic_height_gradient(POINTS_UV)
    np.testing.assert_allclose(b_u, du, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(b_v, dv, rtol=1e-13, atol=1e-13)


def test_height_gradient_of_a_texture_converges_to_the_analytic_gradient():
    """Central differences of the bilinear texture, one texel either side.

    The error is ≤ C·texel, and it falls at least linearly.
    """
    sizes = [(10, 14), (20, 28), (40, 56)]  # H ≠ W
    errors = []
    du, dv = periodic_height_gradient(POINTS_UV)
    for shape in sizes:
        b_u, b_v = texture_gradient(texture_of(periodic_height, shape), POINTS_UV, wrap="repeat")
        errors.append(max(np.max(np.abs(b_u - du)), np.max(np.abs(b_v - dv))))
    texel = np.array([1 / s[1] for s in sizes])
    slope = np.polyfit(np.log(texel), np.log(errors), 1)[0]
    print(f"texture partials: error slope {slope:.3f}, errors {errors}")
    assert slope > 0.9, (slope, errors)
    assert np.all(np.array(errors) < 60 * texel), errors  # the constant: |∂²B| ≤ (2π)²·1.6 on this texture


def test_height_gradient_of_a_linear_texture_is_exact_inside():
    """A linear height is reproduced exactly by bilinear reconstruction and by central differences."""
    shape = (9, 13)
    texture = texture_of(lambda q: 0.7 * q[..., 0] - 1.9 * q[..., 1] + 0.25, shape)
    inside = RNG.uniform(2 / shape[0], 1 - 2 / shape[0], (N, 2))
    b_u, b_v = texture_gradient(texture, inside, wrap="clamp")
    np.testing.assert_allclose(b_u, 0.7, rtol=1e-12)
    np.testing.assert_allclose(b_v, -1.9, rtol=1e-12)
    # The sign is that of a derivative (the lecture's B_u is −∂B/∂u).
    assert np.all(np.asarray(b_u) > 0) and np.all(np.asarray(b_v) < 0)


# --- Bump mapping against the displaced surface ---------------------------------


FRAME = frame(0.4, -0.9, 1.3)
PLANE = jaxtex.Plane(np.array([0.1, 0.2, -0.3]), np.array([1.5, 0.4, -0.2]), np.array([0.3, 0.8, 0.6]))
SPHERE = jaxtex.Sphere(np.array([0.1, 0.2, -0.3]), 1.4, FRAME)
CYLINDER = jaxtex.Cylinder(np.array([0.1, 0.2, -0.3]), 0.8, 2.2, FRAME)
SURFACES = {"plane": PLANE, "sphere": SPHERE, "cylinder": CYLINDER}


def smooth_height(uv):
    """Smooth on the sphere away from the poles and periodic across the seam."""
    u, v = uv[0], uv[1]
    return jnp.sin(TWO_PI * u + 0.5) * jnp.sin(math.pi * v) ** 2 + 0.5 * jnp.cos(2 * TWO_PI * u) * jnp.cos(
        3 * v
    )


def bump_and_displaced(surface, amplitude, uv):
    """(Blinn's normal from autodiff partials, the displaced surface's true normal) for B = amplitude · h."""

    def height(q):
        return amplitude * smooth_height(q)

    p_u, p_v = surface.tangents(uv)
    bumped = jaxtex.bump_normal(surface.normal(uv), p_u, p_v, *jaxtex.height_gradient(height, uv))
    return bumped, jaxtex.displaced_normal(surface, height, uv)


BUMP_AND_DISPLACED = jax.jit(jax.vmap(bump_and_displaced, in_axes=(None, None, 0)))
NORMALS = jax.jit(jax.vmap(lambda surface, uv: surface.normal(uv), in_axes=(None, 0)))
TANGENTS = jax.jit(jax.vmap(lambda surface, uv: surface.tangents(uv), in_axes=(None, 0)))
AWAY_FROM_POLES = np.stack([RNG.uniform(0, 1, N), RNG.uniform(0.15, 0.85, N)], axis=-1)


def test_bump_normal_is_the_exact_normal_of_a_displaced_plane():
    """On a plane (N̂ constant) Blinn's normal is exact for any bump height, not only small ones."""
    bumped, displaced = BUMP_AND_DISPLACED(PLANE, 0.4, AWAY_FROM_POLES)
    assert np.max(angle(np.asarray(bumped), np.asarray(PLANE.normal(jnp.zeros(2))))) > 0.3, (
        "the bumps must tilt the normal"
    )
    np.testing.assert_allclose(bumped, displaced, atol=1e-13)


@pytest.mark.parametrize("kind", ["sphere", "cylinder"])
def test_bump_normal_error_falls_like_height_squared(kind):
    """The angle to the displaced surface's normal is O(B²): log-log slope ≈ 2 over B = 1e-1 … 1e-3."""
    surface = SURFACES[kind]
    amplitudes = np.array([1e-1, 3e-2, 1e-2, 3e-3, 1e-3])
    errors, tilts = [], []
    for a in amplitudes:
        bumped, displaced = (np.asarray(x) for x in BUMP_AND_DISPLACED(surface, a, AWAY_FROM_POLES))
        base = np.asarray(NORMALS(surface, AWAY_FROM_POLES))
        errors.append(np.max(angle(bumped, displaced)))
        tilts.append(np.max(angle(displaced, base)))
    slope = np.polyfit(np.log(amplitudes), np.log(errors), 1)[0]
    print(f"{kind}: bump-normal angle error slope {slope:.3f}, errors {errors}")
    assert 1.8 < slope < 2.2, (slope, errors)
    # The bump itself is first order: the tilt falls like B, so the error is a vanishing fraction of it.
    tilt_slope = np.polyfit(np.log(amplitudes), np.log(tilts), 1)[0]
    assert 0.9 < tilt_slope < 1.1, (tilt_slope, tilts)
    assert errors[-1] < 1e-2 * tilts[-1]


@given(
    st.tuples(*(st.floats(-math.pi, math.pi) for _ in range(3))),
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.sampled_from([1.0, -1.0]),
)
def test_bump_normal_with_orthonormal_tangents_is_the_lecture_simplified_form(angles, b_u, b_v, orientation):
    """Unit orthogonal P_u, P_v: N′ = N − ∂B/∂u P_u − ∂B/∂v P_v (the lecture's N + B_u P_u + B_v P_v,
    its B_u = −∂B/∂u), for either orientation of the given normal relative to P_u × P_v."""
    e = frame(*angles)
    p_u, p_v = e[:, 0], e[:, 1]
    n = orientation * e[:, 2]
    expected = unit(n - b_u * p_u - b_v * p_v)
    np.testing.assert_allclose(bump_normal(n, p_u, p_v, b_u, b_v), expected, atol=1e-14)


@given(
    arrays(np.float64, 3, elements=st.floats(-2, 2)),
    arrays(np.float64, 3, elements=st.floats(-2, 2)),
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.sampled_from([1.0, -1.0]),
)
def test_bump_normal_is_blinns_formula(p_u, p_v, b_u, b_v, orientation):
    """N′ = N + (B_u (N × P_v) − B_v (N × P_u)) / |N|, N = P_u × P_v, oriented along the given normal.

    Blinn's N is P_u × P_v; the given normal may point either way along it (it
    is the *outward* one), and the displacement is along the given normal, so
    N′ is Blinn's formula for the parametrization whose cross product points
    the given way: (u, v) ↦ (u, −v) flips P_v and B_v together.
    """
    p_u, p_v = p_u + [1.0, 0, 0], p_v + [0, 1.0, 0]
    cross = np.cross(p_u, p_v)
    if np.linalg.norm(cross) < 1e-2:
        p_v = p_v + [0, 0, 1.0]
        cross = np.cross(p_u, p_v)
    normal = orientation * cross / np.linalg.norm(cross)
    q_v, c_v = (p_v, b_v) if orientation > 0 else (-p_v, -b_v)  # flip v where the normal is inward
    big_n = np.cross(p_u, q_v)
    expected = unit(big_n + (b_u * np.cross(big_n, q_v) - c_v * np.cross(big_n, p_u)) / np.linalg.norm(big_n))
    np.testing.assert_allclose(bump_normal(normal, p_u, p_v, b_u, b_v), expected, atol=1e-12)


def test_bump_normal_without_bump_is_the_normal():
    for kind in ("sphere", "cylinder"):
        bumped, displaced = BUMP_AND_DISPLACED(SURFACES[kind], 0.0, AWAY_FROM_POLES)
        base = np.asarray(NORMALS(SURFACES[kind], AWAY_FROM_POLES))
        np.testing.assert_allclose(bumped, base, atol=1e-15)
        np.testing.assert_allclose(displaced, base, atol=1e-14)


GRAD_BUMP = jax.jit(  # the displaced normal's own gradients are tested with displacement
    jax.vmap(
        jax.grad(
            lambda s, a, q: bump_and_displaced(s, a, q)[0] @ np.array([0.3, -0.5, 0.8]), argnums=(0, 1, 2)
        ),
        in_axes=(None, None, 0),
    )
)


def test_bump_normal_is_finite_with_finite_gradients_at_the_poles():
    """At P_u = 0 the perturbation has no first-order form: the normal stays, finite, with finite derivatives.

    (P_u vanishes at the poles of a sphere.)
    """
    uv = np.stack([np.linspace(0, 1, N), np.where(np.arange(N) % 2 == 0, 0.0, 1.0)], axis=-1)
    bumped, displaced = (np.asarray(x) for x in BUMP_AND_DISPLACED(SPHERE, 0.05, uv))
    assert np.all(np.isfinite(bumped)) and np.all(np.isfinite(displaced))
    np.testing.assert_allclose(np.linalg.norm(bumped, axis=-1), 1.0, atol=1e-12)
    north = uv[:, 1] == 0
    np.testing.assert_allclose(bumped[north], np.broadcast_to(FRAME[:, 2], (north.sum(), 3)), atol=1e-15)
    for leaf in jax.tree_util.tree_leaves(GRAD_BUMP(SPHERE, 0.05, uv)):
        assert np.all(np.isfinite(leaf))
    # Zero partials at a pole (the height's own derivatives vanish there): finite and the polar normal.
    south = np.array([0.3, 1.0])
    out = bump_normal(
        NORMALS(SPHERE, south[None])[0], *(t[0] for t in TANGENTS(SPHERE, south[None])), 0.0, 0.0
    )
    np.testing.assert_allclose(out, -FRAME[:, 2], atol=1e-12)


# --- Gradients against finite differences, eager vs jit, vmap vs loop, dtypes -----

TEXTURE = texture_of(periodic_height, (10, 14))
TANGENT_U, TANGENT_V = np.array([1.2, 0.3, -0.1]), np.array([-0.2, 0.9, 0.4])
W3 = np.array([0.3, -0.7, 1.1])


@pytest.mark.parametrize(
    "which", ["phong", "phong_material", "bump_normal", "height_gradient_texture", "height_gradient_uv"]
)
def test_gradients_match_finite_differences(which):
    def split(x, sizes):
        return [x[a:b] for a, b in zip(np.cumsum([0, *sizes[:-1]]), np.cumsum(sizes))]

    if which == "phong":
        x = np.concatenate([NORMAL, VIEWER, LIGHTS.ravel()])

        def f(x):
            n, v, lights = split(x, [3, 3, 12])
            return jnp.sum(jaxtex.phong(n, v, lights.reshape(4, 3), INTENSITY, **MATERIAL) * W3)

    elif which == "phong_material":
        x = np.concatenate([MATERIAL["k_d"], MATERIAL["k_s"], [MATERIAL["shininess"]], INTENSITY.ravel()])

        def f(x):
            k_d, k_s, n, i = split(x, [3, 3, 1, 12])
            material = {**MATERIAL, "k_d": k_d, "k_s": k_s, "shininess": n[0]}
            return jnp.sum(jaxtex.phong(NORMAL, VIEWER, LIGHTS, i.reshape(4, 3), **material) * W3)

    elif which == "bump_normal":
        x = np.concatenate([NORMAL, TANGENT_U, TANGENT_V, [0.3, -0.4]])

        def f(x):
            n, p_u, p_v, b = split(x, [3, 3, 3, 2])
            return jaxtex.bump_normal(n, p_u, p_v, b[0], b[1]) @ W3

    elif which == "height_gradient_texture":
        x = TEXTURE.ravel()

        def f(x):
            b_u, b_v = jaxtex.height_gradient(x.reshape(TEXTURE.shape), np.array([0.37, 0.61]))
            return 0.3 * b_u - 0.7 * b_v

    else:  # piecewise smooth in uv: a point away from texel-centre lines
        x = np.array([0.37, 0.61])

        def f(q):
            b_u, b_v = jaxtex.height_gradient(TEXTURE, q)
            return 0.3 * b_u - 0.7 * b_v

    value_and_grad = jax.jit(jax.value_and_grad(f))  # one compilation for the values and the gradient
    auto = np.asarray(value_and_grad(x)[1])
    assert np.all(np.isfinite(auto))
    np.testing.assert_allclose(auto, numerical_grad(lambda x: value_and_grad(x)[0], x), rtol=1e-6, atol=1e-8)


def everything(normal, viewer, lights, intensity, p_u, p_v, uv):
    b_u, b_v = jaxtex.height_gradient(TEXTURE, uv)
    bumped = jaxtex.bump_normal(normal, p_u, p_v, b_u, b_v)
    return {
        "phong": jaxtex.phong(bumped, viewer, lights, intensity, ambient=0.1, k_s=0.4, shininess=20.0),
        "diffuse_only": jaxtex.phong(bumped, viewer, lights, intensity),
        "texture_gradient": (b_u, b_v),
        "function_gradient": jaxtex.height_gradient(periodic_height, uv),
        "bumped": bumped,
    }


EVERYTHING = jax.jit(everything)
BATCH = (
    unit(RNG.normal(size=(4, 3)) + [0, 0, 2]),
    unit(RNG.normal(size=(4, 3)) + [0, 0, 2]),
    unit(RNG.normal(size=(4, 4, 3)) + [0, 0, 1]),
    RNG.uniform(0, 1, (4, 4, 3)),
    RNG.normal(size=(4, 3)) + [1, 0, 0],
    RNG.normal(size=(4, 3)) + [0, 1, 0],
    RNG.uniform(0, 1, (4, 2)),
)


def test_eager_matches_jit():
    assert_eager_matches_jit(EVERYTHING, *(a[0] for a in BATCH), rtol=1e-12, atol=1e-12)


def test_vmap_matches_loop():
    assert_vmap_matches_loop(EVERYTHING, *BATCH, rtol=1e-12, atol=1e-12)


def test_float32_in_float32_out():
    """float32 directions, texture and materials (or Python scalars) give float32 under x64."""
    f32 = np.float32
    texture = TEXTURE.astype(f32)

    @jax.jit
    def shade(normal, viewer, lights, intensity, p_u, p_v, uv):
        partials = jaxtex.height_gradient(texture, uv)
        bumped = jaxtex.bump_normal(normal, p_u, p_v, *partials)
        return (
            partials,
            bumped,
            jaxtex.height_gradient(periodic_height, uv),
            jaxtex.phong(bumped, viewer, lights, intensity, ambient=0.1, k_s=0.4, shininess=20.0),
            jaxtex.phong(
                bumped, viewer, lights, intensity, **{k: np.asarray(v, f32) for k, v in MATERIAL.items()}
            ),
            jaxtex.phong(bumped, viewer, lights, intensity),
        )

    assert_dtype(shade(*(a[0].astype(f32) for a in BATCH)), np.float32)


# --- Bad input --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, name, expected, actual",
    [
        (lambda: jaxtex.phong(NORMAL, VIEWER, LIGHTS[0], INTENSITY[0]), "to_lights", "(n, 3)", "(3,)"),
        (lambda: jaxtex.phong(NORMAL, VIEWER, LIGHTS, INTENSITY[:3]), "light_intensity", "(4, n)", "(3, 3)"),
        (
            lambda: jaxtex.height_gradient(TEXTURE[..., 0], np.zeros(2)),
            "height_field",
            "(n, n, 1)",
            "(10, 14)",
        ),
        (lambda: jaxtex.height_gradient(TEXTURE, np.zeros(3)), "uv", "(2,)", "(3,)"),
        (lambda: jaxtex.phong(np.ones(2), VIEWER, LIGHTS, INTENSITY), "normal", "(3,)", "(2,)"),
        (lambda: jaxtex.phong(NORMAL, np.ones(2), LIGHTS, INTENSITY), "to_viewer", "(3,)", "(2,)"),
        (lambda: jaxtex.bump_normal(np.ones(3), np.ones(3), np.ones(2), 0.1, 0.2), "p_v", "(3,)", "(2,)"),
        (
            lambda: jaxtex.bump_normal(np.ones(3), np.ones(3), np.ones(3), np.ones(2), 0.2),
            "b_u",
            "()",
            "(2,)",
        ),
        (lambda: jaxtex.displace(np.ones(2), np.ones(3), 0.1), "point", "(3,)", "(2,)"),
        (lambda: jaxtex.displace(np.ones(3), np.ones(3), np.ones(3)), "distance", "()", "(3,)"),
    ],
)
def test_wrong_shapes_raise_naming_expected_and_actual(call, name, expected, actual):
    assert_raises_wrong_shape(call, name, expected, actual)


# --- Deprecated aliases -----------------------------------------------------------------


def test_height_keyword_is_a_deprecated_alias_of_height_field():
    # `height_gradient(height=...)` was renamed `height_field=` (a sampled
    # texture or a function uv ↦ B); the old keyword warns and gives the same values.
    uv = np.array([0.37, 0.61])
    new = jaxtex.height_gradient(height_field=TEXTURE, uv=uv)
    with pytest.warns(DeprecationWarning, match=r"height_gradient\(height=\.\.\.\).*height_field="):
        old = jaxtex.height_gradient(height=TEXTURE, uv=uv)
    np.testing.assert_array_equal(old, new)
    with pytest.raises(TypeError, match="both `height_field` and its deprecated alias `height`"):
        jaxtex.height_gradient(height=TEXTURE, height_field=TEXTURE, uv=uv)
