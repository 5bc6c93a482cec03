"""Displacement mapping: `displace`, `displaced_point`, `displaced_normal`, `intersect_displaced`.

Oracles: P + B N̂ written out; the normal of a displaced plane in closed form
(a graph over an orthogonal frame); the residual f(p) = height_above(p) −
B(uv(p)) at the returned hit, which is zero exactly on the displaced surface;
the first sign change of f along the ray, found by dense sampling; the base
surface's own intersection (silhouettes of outward bumps lie outside it);
finite differences for the implicit-function gradient.

The height is one smooth function of uv with traced parameters (bumps,
one outward Gaussian, a constant), so every surface type compiles once.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_dtype, assert_eager_matches_jit, assert_vmap_matches_loop, frame, numerical_grad

import jaxtex

N = 16
K = 4001  # samples of the brute-force march along each ray


FRAME = frame(-0.6, 0.5, 0.9)
CENTRE = np.array([0.3, -0.2, 0.1])
SPHERE = jaxtex.Sphere(CENTRE, 1.2, FRAME)
CYLINDER = jaxtex.Cylinder(CENTRE, 0.9, 2.0, FRAME)
PLANE = jaxtex.Plane(CENTRE, 3.0 * FRAME[:, 0], 2.0 * FRAME[:, 1])  # orthogonal, non-unit axes
SURFACES = {"plane": PLANE, "cylinder": CYLINDER, "sphere": SPHERE}
BUMP_AT = np.array([0.0, 1.0, 0.0])  # local direction (u, v) = (¼, ½) of the Gaussian bump
WIDTH = 0.35


def direction_of(uv):
    """The sphere's local direction for uv: smooth in uv everywhere, periodic in u."""
    phi, theta = 2 * math.pi * uv[0], math.pi * uv[1]
    return jnp.stack([jnp.sin(theta) * jnp.cos(phi), jnp.sin(theta) * jnp.sin(phi), jnp.cos(theta)])


def height_of(params):
    """B(uv) = a·(0.6 x y + 0.4 sin 3z) + b·exp(−|d − d₀|²/w²) + c, d = direction_of(uv).

    |B| ≤ 0.7|a| + |b| + |c|.
    """
    a, b, c = params[0], params[1], params[2]

    def height(uv):
        d = direction_of(uv)
        bumps = 0.6 * d[0] * d[1] + 0.4 * jnp.sin(3 * d[2])
        return a * bumps + b * jnp.exp(-jnp.sum((d - jnp.asarray(BUMP_AT, d.dtype)) ** 2) / WIDTH**2) + c

    return height


def bound_of(params):
    a, b, c = np.abs(np.asarray(params))
    return float(0.7 * a + b + c)


BUMPY = np.array([0.15, 0.0, 0.0])  # bumps in and out, |B| ≤ 0.105
UV = np.stack(
    [np.random.default_rng(1).uniform(0, 1, N), np.random.default_rng(2).uniform(0.1, 0.9, N)], axis=-1
)


def intersect(surface, params, bound, origin, direction):
    return jaxtex.intersect_displaced(surface, height_of(params), bound, origin, direction)


def residual(surface, params, point):
    """f(p) = height_above(p) − B(uv(p)): zero on the displaced surface, negative inside it."""
    return surface.height_above(point) - height_of(params)(surface.uv(point))


INTERSECT = jax.jit(jax.vmap(intersect, in_axes=(None, None, None, 0, 0)))
BASE_INTERSECT = jax.jit(jax.vmap(lambda s, o, d: s.intersect(o, d), in_axes=(None, 0, 0)))
_RESIDUAL = jax.jit(
    jax.vmap(lambda s, params, p: (residual(s, params, p), s.height_above(p)), in_axes=(None, None, 0))
)
_ON_SURFACE = jax.jit(jax.vmap(lambda s, uv: (s.point(uv), s.normal(uv)), in_axes=(None, 0)))


def residual_and_height(surface, params, points):
    """(f, height_above) at up to K points, padded to K so that one compilation serves all."""
    n = len(points)
    padded = np.concatenate([points, np.zeros((K - n, 3))]) if n < K else points
    f, height = _RESIDUAL(surface, params, padded)
    return np.asarray(f)[:n], np.asarray(height)[:n]


def on_surface(surface, uv):
    """(points, normals) of the base surface at N uvs."""
    return (np.asarray(a) for a in _ON_SURFACE(surface, uv))


def local_rays(surface, origins, directions):
    """Rays given in the surface's local frame (relative to its centre), in world coordinates."""
    return CENTRE + np.asarray(origins) @ FRAME.T, np.asarray(directions) @ FRAME.T


def aimed_rays(kind, rng, n=N):
    """Rays from outside aimed at points of the surface, of non-unit speed."""
    surface = SURFACES[kind]
    uv = np.stack([rng.uniform(0, 1, n), rng.uniform(0.2, 0.8, n)], axis=-1)
    targets, normals = on_surface(surface, uv)
    origins = targets + 4.0 * normals + rng.normal(size=(n, 3))
    directions = (targets - origins) * rng.uniform(0.5, 2.0, (n, 1))
    return origins, directions


# --- The displaced point and its normal --------------------------------------------


def test_displace_moves_along_the_unit_normal():
    p, n = np.array([0.3, -1.0, 2.0]), np.array([0.0, 3.0, 4.0])
    np.testing.assert_allclose(
        jax.jit(jaxtex.displace)(p, n, 0.5), p + 0.5 * np.array([0.0, 0.6, 0.8]), rtol=1e-15
    )
    for surface in SURFACES.values():
        points, normals = on_surface(surface, UV)
        expected = points + np.asarray(HEIGHT_AND_GRADIENT(BUMPY, UV)[0])[:, None] * normals
        np.testing.assert_allclose(DISPLACED_POINT(surface, BUMPY, UV), expected, rtol=1e-14, atol=1e-15)


HEIGHT_AND_GRADIENT = jax.jit(jax.vmap(lambda p, q: jax.value_and_grad(height_of(p))(q), in_axes=(None, 0)))
DISPLACED_POINT = jax.jit(
    jax.vmap(lambda s, p, q: jaxtex.displaced_point(s, height_of(p), q), in_axes=(None, None, 0))
)
DISPLACED_NORMAL = jax.jit(
    jax.vmap(lambda s, p, q: jaxtex.displaced_normal(s, height_of(p), q), in_axes=(None, None, 0))
)


def test_displaced_normal_of_a_plane_is_the_graph_normal():
    """P′ = O + u a ê₁ + v b ê₂ + B n̂ has normal ∝ n̂ − (B_u / a) ê₁ − (B_v / b) ê₂."""
    params = np.array([0.4, 0.3, 0.1])  # large bumps: the formula is exact
    grads = np.asarray(HEIGHT_AND_GRADIENT(params, UV)[1])
    e1, e2, n = FRAME[:, 0], FRAME[:, 1], FRAME[:, 2]
    expected = n - (grads[:, :1] / 3.0) * e1 - (grads[:, 1:] / 2.0) * e2
    expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
    np.testing.assert_allclose(DISPLACED_NORMAL(PLANE, params, UV), expected, atol=1e-14)


@pytest.mark.parametrize("kind", ["sphere", "cylinder"])
def test_displaced_normal_is_outward_and_constant_height_keeps_the_normal(kind):
    surface = SURFACES[kind]
    _, base = on_surface(surface, UV)
    constant = DISPLACED_NORMAL(surface, np.array([0.0, 0.0, 0.3]), UV)  # a parallel (offset) surface
    np.testing.assert_allclose(constant, base, atol=1e-14)
    big = np.asarray(DISPLACED_NORMAL(surface, np.array([0.5, 0.4, 0.0]), UV))
    assert np.all(np.sum(big * base, axis=-1) > 0), "the displaced normal must point outward"
    np.testing.assert_allclose(np.linalg.norm(big, axis=-1), 1.0, atol=1e-14)


GRAD_DISPLACED_NORMAL = jax.jit(
    jax.vmap(
        jax.grad(
            lambda s, p, q: jaxtex.displaced_normal(s, height_of(p), q) @ np.array([0.3, -0.5, 0.8]),
            argnums=(0, 1, 2),
        ),
        in_axes=(None, None, 0),
    )
)


def test_displaced_normal_is_finite_with_finite_gradients_at_the_poles_and_seam():
    uv = np.array([[0.3, 0.0], [0.7, 1.0], [0.0, 0.5], [1.0, 0.5]] * (N // 4))
    for kind in ("sphere", "cylinder"):
        values = np.asarray(DISPLACED_NORMAL(SURFACES[kind], BUMPY, uv))
        assert np.all(np.isfinite(values))
        np.testing.assert_allclose(np.linalg.norm(values, axis=-1), 1.0, atol=1e-12)
        np.testing.assert_allclose(values[2], values[3], atol=1e-12)  # u = 0 and u = 1 are one point
    # The poles, where ∂P/∂u = 0 (the cylinder's derivatives are smooth everywhere).
    for leaf in jax.tree_util.tree_leaves(GRAD_DISPLACED_NORMAL(SPHERE, BUMPY, uv)):
        assert np.all(np.isfinite(leaf))


# --- Intersection with the displaced surface -------------------------------------


def brute_force_first_hit(surface, params, origin, direction, t_max):
    """The first sample t along the ray where f ≤ 0 (inside the displaced surface), or None."""
    ts = np.linspace(0.0, t_max, K)
    f, _ = residual_and_height(surface, params, origin + ts[:, None] * direction)
    inside = np.nonzero(f <= 0)[0]
    return (ts[inside[0]], ts[1] - ts[0]) if len(inside) else (None, ts[1] - ts[0])


@pytest.mark.parametrize("kind", SURFACES)
def test_intersect_displaced_hits_the_displaced_surface_first(kind):
    surface = SURFACES[kind]
    origins, directions = aimed_rays(kind, np.random.default_rng(7))
    t, hit = INTERSECT(surface, BUMPY, bound_of(BUMPY), origins, directions)
    assert np.all(hit)
    points = origins + np.asarray(t)[:, None] * directions
    f, height = residual_and_height(surface, BUMPY, points)
    np.testing.assert_allclose(f, 0.0, atol=1e-10)
    # Displaced, not the base surface: the hit lies off it by the bump height there.
    assert np.max(np.abs(height)) > 0.03
    for i in range(4):  # the first crossing, not a later one
        t_brute, step = brute_force_first_hit(surface, BUMPY, origins[i], directions[i], 2 * float(t[i]))
        assert t_brute is not None and t_brute - step <= float(t[i]) <= t_brute + 1e-12, (i, t[i], t_brute)


def test_intersect_displaced_finds_silhouette_hits_outside_the_base_surface():
    """A ray passing the sphere at radius r + ½A meets an outward bump of height A there."""
    r, amplitude = float(SPHERE.radius), 0.2
    params = np.array([0.0, amplitude, 0.0])
    passing = (r + 0.5 * amplitude) * BUMP_AT
    origins, directions = local_rays(SPHERE, [passing - [3.0, 0, 0]] * 2, [[1.0, 0, 0], [0.5, 0, 0]])
    origins, directions = np.concatenate([origins] * (N // 2)), np.concatenate([directions] * (N // 2))
    t, hit = INTERSECT(SPHERE, params, amplitude, origins, directions)
    _, base_hit = BASE_INTERSECT(SPHERE, origins, directions)
    assert np.all(hit) and not np.any(base_hit)
    points = origins + np.asarray(t)[:, None] * directions
    f, height = residual_and_height(SPHERE, params, points)
    assert np.all(height > 0.4 * amplitude), "outside the base sphere"
    np.testing.assert_allclose(f, 0.0, atol=1e-10)
    np.testing.assert_allclose(t[1], 2 * t[0], rtol=1e-9)  # half the speed, twice the t
    # An inward bump (a dent) there: the same rays miss.
    t, hit = INTERSECT(SPHERE, -params, amplitude, origins, directions)
    assert not np.any(hit) and np.all(np.asarray(t) == 0)


@jax.jit
def t_hit_and_gradients(surface, params, bound, origin, direction):
    """(t, hit, ∂t/∂(surface, height parameters, origin, direction)) for one ray."""
    t, hit = intersect(surface, params, bound, origin, direction)
    grads = jax.grad(lambda *a: intersect(*a[:2], bound, *a[2:])[0], argnums=(0, 1, 2, 3))(
        surface, params, origin, direction
    )
    return t, hit, grads


def test_intersect_displaced_reports_misses_with_zero_t_and_zero_gradient():
    r = float(SPHERE.radius)
    rays = [  # (local origin, local direction, height parameters, bound)
        ([-3.0, 0.0, r + 0.2], [1.0, 0.0, 0.0], BUMPY, 0.105),  # outside the shell
        ([-3.0, 0.0, r + 0.05], [1.0, 0.0, 0.0], np.array([0.01, 0.0, 0.0]), 0.1),  # in the shell, above B
        ([3.0, 0.0, 0.0], [1.0, 0.0, 0.0], BUMPY, 0.105),  # from beside the sphere, pointing away
    ]
    for o, d, params, bound in rays:
        origin, direction = (a[0] for a in local_rays(SPHERE, [o], [d]))
        t, hit, grads = t_hit_and_gradients(SPHERE, params, bound, origin, direction)
        assert not bool(hit) and float(t) == 0.0, (o, t)
        for leaf in jax.tree_util.tree_leaves(grads):
            assert np.all(np.asarray(leaf) == 0.0), (o, grads)


def test_regression_constant_height_at_the_bound_is_hit():
    """Regression (bug: a constant height −max_height was missed by about half the rays): f at
    the inner shell is +rounding there, and the march saw no sign change."""
    params, bound = np.array([0.0, 0.0, -0.1]), 0.1
    for kind, surface in SURFACES.items():
        origins, directions = aimed_rays(kind, np.random.default_rng(3))
        t, hit = INTERSECT(surface, params, bound, origins, directions)
        t_inner, _ = BASE_INTERSECT(surface.offset(-bound), origins, directions)
        assert np.all(hit), kind
        np.testing.assert_allclose(t, t_inner, rtol=1e-9)


def test_intersect_displaced_gradient_matches_finite_differences():
    """The implicit-function gradient dt/dθ = −(∂f/∂θ)/(∂f/∂t), θ the ray origin and direction.

    The value is exact to O(bracket²) after the bisection, so the difference step
    is well above the final bracket.
    """
    o, d = (a[0] for a in local_rays(SPHERE, [[-3.0, 0.4, 0.5]], [[1.0, -0.1, -0.15]]))
    bound = bound_of(BUMPY)
    _, hit, grads = t_hit_and_gradients(SPHERE, BUMPY, bound, o, d)
    assert bool(hit)

    def t_of(x):  # through the batched function compiled above
        t, _ = INTERSECT(SPHERE, BUMPY, bound, np.broadcast_to(x[:3], (N, 3)), np.broadcast_to(x[3:], (N, 3)))
        return t[0]

    numeric = numerical_grad(t_of, np.concatenate([o, d]), step=1e-4)
    np.testing.assert_allclose(np.concatenate(grads[2:]), numeric, rtol=1e-5, atol=1e-7)
    assert np.all(np.isfinite(np.concatenate(grads[2:])))


def test_displaced_normal_gradient_matches_finite_differences():
    """∂/∂uv and ∂/∂(height parameters) of the autodiff normal, by differences of the normal."""
    weights = np.array([0.3, -0.5, 0.8])
    params = BUMPY + [0, 0.1, 0.05]
    _, grad_params, grad_uv = GRAD_DISPLACED_NORMAL(SPHERE, params, UV)

    def of_uv(q):
        return np.asarray(DISPLACED_NORMAL(SPHERE, params, np.concatenate([q[None], UV[1:]])))[0] @ weights

    def of_params(p):
        return np.asarray(DISPLACED_NORMAL(SPHERE, p, UV))[0] @ weights

    np.testing.assert_allclose(grad_uv[0], numerical_grad(of_uv, UV[0]), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(grad_params[0], numerical_grad(of_params, params), rtol=1e-6, atol=1e-8)


# --- Eager vs jit, vmap vs loop, dtypes -------------------------------------------


def everything(surface, params, uv, origin, direction):
    height = height_of(params)
    return {
        "displace": jaxtex.displace(surface.point(uv), 2.0 * surface.normal(uv), height(uv)),
        "point": jaxtex.displaced_point(surface, height, uv),
        "normal": jaxtex.displaced_normal(surface, height, uv),
        "intersect": jaxtex.intersect_displaced(surface, height, bound_of(BUMPY), origin, direction),
    }


EVERYTHING = jax.jit(everything)


def test_eager_matches_jit():
    origins, directions = aimed_rays("sphere", np.random.default_rng(9))
    assert_eager_matches_jit(
        EVERYTHING, SPHERE, BUMPY, UV[0], origins[0], directions[0], rtol=1e-10, atol=1e-12
    )


def test_vmap_matches_loop():
    """The batched functions compiled above against a loop of the single-point `everything`."""
    origins, directions = aimed_rays("sphere", np.random.default_rng(9))
    looped = [EVERYTHING(SPHERE, BUMPY, UV[i], origins[i], directions[i]) for i in range(N)]
    looped = jax.tree_util.tree_map(lambda *xs: np.stack(xs), *looped)
    batched = {
        "point": DISPLACED_POINT(SPHERE, BUMPY, UV),
        "normal": DISPLACED_NORMAL(SPHERE, BUMPY, UV),
        "intersect": INTERSECT(SPHERE, BUMPY, bound_of(BUMPY), origins, directions),
    }
    for name, value in batched.items():
        jax.tree_util.tree_map(
            lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12), value, looped[name]
        )
    assert_vmap_matches_loop(jaxtex.displace, *(np.asarray(a) for a in on_surface(SPHERE, UV)), UV[:, 0])


def test_float32_in_float32_out():
    f32 = np.float32
    sphere = jaxtex.Sphere(CENTRE.astype(f32), f32(1.2))
    origins, directions = aimed_rays("sphere", np.random.default_rng(9))
    out = EVERYTHING(
        sphere, BUMPY.astype(f32), UV[0].astype(f32), origins[0].astype(f32), directions[0].astype(f32)
    )
    t, hit = out.pop("intersect")
    assert hit.dtype == bool and bool(hit)
    assert_dtype((out, t), np.float32)


def test_height_keywords_are_deprecated_aliases():
    # The displacement's callable is `height_function=` and `displace`'s value
    # `distance=` (no longer `height=`); the old keyword warns and gives the same values.
    height = height_of(BUMPY)
    uv = UV[0]
    point, normal = on_surface(SPHERE, UV)
    origins, directions = aimed_rays("sphere", np.random.default_rng(9))
    calls = {
        "displace": (jaxtex.displace, (point[0], normal[0]), "distance", 0.1),
        "displaced_point": (jaxtex.displaced_point, (SPHERE,), "height_function", height),
        "displaced_normal": (jaxtex.displaced_normal, (SPHERE,), "height_function", height),
    }
    # The same program (jaxprs equal), traced, not run: the alias is a keyword, not a computation.
    for name, (fn, args, new_name, value) in calls.items():
        rest = {} if name == "displace" else {"uv": uv}
        new = jax.make_jaxpr(lambda *a, fn=fn, k=new_name, v=value, r=rest: fn(*a, **{k: v}, **r))(*args)
        with pytest.warns(DeprecationWarning, match=rf"{name}\(height=\.\.\.\).*{new_name}="):
            old = jax.make_jaxpr(lambda *a, fn=fn, v=value, r=rest: fn(*a, height=v, **r))(*args)
        assert str(old) == str(new), name
    bound = bound_of(BUMPY)
    ray = dict(max_height=bound, origin=origins[0], direction=directions[0], steps=8, refinements=2)
    new = jax.make_jaxpr(lambda s: jaxtex.intersect_displaced(s, height_function=height, **ray))(SPHERE)
    with pytest.warns(DeprecationWarning, match=r"intersect_displaced\(height=\.\.\.\)"):
        old = jax.make_jaxpr(lambda s: jaxtex.intersect_displaced(s, height=height, **ray))(SPHERE)
    assert str(old) == str(new)


def test_steps_must_be_a_positive_int():
    origin, direction = np.zeros(3), np.array([0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="`steps` must be a positive int, got 0"):
        jaxtex.intersect_displaced(SPHERE, height_of(BUMPY), 0.1, origin, direction, steps=0)
