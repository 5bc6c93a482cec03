"""Two-part texture mapping: the four O-mappings of `o_map` (Bier & Sloan 1986).

Oracles are hand computations in numpy, written from the definitions: the
line from the object point (or the centroid) is intersected with the
intermediate cylinder or sphere by the quadratic formula in the surface's
local frame, and the hit's uv is u = atan2(y, x)/2π (mod 1) with v = ½ − z/h
(cylinder) or v = arccos(z/|p|)/π (sphere). The objects: a small sphere
inside the intermediate surface, an ellipsoid (a quadric) and a displaced
sphere. Every method compiles once per surface type.
"""

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_dtype, assert_eager_matches_jit, assert_raises_wrong_shape, frame, numerical_grad

import jaxtex

N = 16
METHODS = ("centroid", "object_normal", "reflection", "surface_normal")


FRAME = frame(0.5, -0.3, 0.8)
CENTRE = np.array([0.2, 0.1, -0.3])
CYLINDER = jaxtex.Cylinder(CENTRE, 2.0, 6.0, FRAME)
SPHERE = jaxtex.Sphere(CENTRE, 2.5, FRAME)
INTERMEDIATE = {"cylinder": CYLINDER, "sphere": SPHERE}

# The object: a small sphere off the intermediate surface's centre.
OBJECT_CENTRE = CENTRE + FRAME @ np.array([0.3, -0.2, 0.25])
OBJECT_RADIUS = 0.6
RNG = np.random.default_rng(4)
DIRECTIONS = RNG.normal(size=(N, 3))
DIRECTIONS /= np.linalg.norm(DIRECTIONS, axis=-1, keepdims=True)
POINTS = OBJECT_CENTRE + OBJECT_RADIUS * DIRECTIONS
NORMALS = 2.5 * DIRECTIONS  # not unit: o_map normalizes
EYE = CENTRE + FRAME @ np.array([0.4, -1.3, 0.2])  # inside the intermediate surface, outside the object
VIEWS = POINTS - EYE


@functools.partial(jax.jit, static_argnames="method")
def o_maps(surface, points, normals, centroid, views, *, method):
    """`o_map` over a batch of object points (one compilation per method and surface type)."""
    return jax.vmap(lambda p, n, v: jaxtex.o_map(surface, p, n, method=method, centroid=centroid, view=v))(
        points, normals, views
    )


# --- Hand computations ------------------------------------------------------------


def local(surface, p):
    return (np.asarray(p) - np.asarray(surface.center)) @ np.asarray(surface.world_from_local)


def hand_uv(kind, surface, p):
    x, y, z = local(surface, p)
    u = (math.atan2(y, x) / (2 * math.pi)) % 1.0
    if kind == "cylinder":
        return np.array([u, 0.5 - z / float(surface.height)])
    return np.array([u, math.acos(z / math.sqrt(x * x + y * y + z * z)) / math.pi])


def hand_hit(kind, surface, origin, direction):
    """The first point origin + t·d, t > 0, on the intermediate surface, or None."""
    o = local(surface, origin)
    d = np.asarray(direction) @ np.asarray(surface.world_from_local)
    r = float(surface.radius)
    if kind == "cylinder":
        a, b, c = d[0] ** 2 + d[1] ** 2, 2 * (o[0] * d[0] + o[1] * d[1]), o[0] ** 2 + o[1] ** 2 - r * r
    else:
        a, b, c = d @ d, 2 * (o @ d), o @ o - r * r
    disc = b * b - 4 * a * c
    if a == 0 or disc < 0:
        return None
    for t in sorted([(-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)]):
        if t > 0 and (kind == "sphere" or abs(o[2] + t * d[2]) <= float(surface.height) / 2):
            return np.asarray(origin) + t * np.asarray(direction)
    return None


def hand_o_map(kind, surface, method, point, normal, centroid, view):
    """(uv, hit) of Bier & Sloan's O-mapping, by hand; a miss gives the uv of the point itself."""
    n = normal / np.linalg.norm(normal)
    if method == "surface_normal":
        return hand_uv(kind, surface, point), True
    if method == "centroid":
        q = hand_hit(kind, surface, centroid, (point - centroid) / np.linalg.norm(point - centroid))
    elif method == "object_normal":
        q = hand_hit(kind, surface, point, n)
        q = hand_hit(kind, surface, point, -n) if q is None else q
    else:
        v = view / np.linalg.norm(view)
        q = hand_hit(kind, surface, point, v - 2 * (v @ n) * n)
    return (hand_uv(kind, surface, point), False) if q is None else (hand_uv(kind, surface, q), True)


def assert_uv_close(actual, expected, atol):
    actual, expected = np.asarray(actual), np.asarray(expected)
    np.testing.assert_allclose((actual[..., 0] - expected[..., 0] + 0.5) % 1.0 - 0.5, 0.0, atol=atol)
    np.testing.assert_allclose(actual[..., 1], expected[..., 1], atol=atol)


def check_against_hand(kind, method, points, normals, centroid, views):
    surface = INTERMEDIATE[kind]
    uv, hit = o_maps(surface, points, normals, centroid, views, method=method)
    expected = [
        hand_o_map(kind, surface, method, *a, centroid, v) for a, v in zip(zip(points, normals), views)
    ]
    np.testing.assert_array_equal(hit, [h for _, h in expected])
    assert_uv_close(uv, np.stack([e for e, _ in expected]), atol=1e-11)
    return np.asarray(hit)


# --- Each method against the hand computation ---------------------------------------


@pytest.mark.parametrize("kind", INTERMEDIATE)
@pytest.mark.parametrize("method", METHODS)
def test_o_map_of_a_small_sphere_matches_the_hand_computation(kind, method):
    hit = check_against_hand(kind, method, POINTS, NORMALS, OBJECT_CENTRE, VIEWS)
    if kind == "sphere":
        assert np.all(hit), "every line from inside a closed surface meets it"
    else:  # the open cylinder lets steep lines out through its ends
        assert hit.sum() >= N - 3, hit


def test_centroid_mapping_is_the_radial_projection_from_the_centroid():
    """With the object centred on the intermediate sphere, "centroid" and "object_normal" agree
    and equal "surface_normal": all three are the radial projection."""
    concentric = CENTRE + OBJECT_RADIUS * DIRECTIONS
    uvs = [
        o_maps(SPHERE, concentric, NORMALS, CENTRE, VIEWS, method=m)[0] for m in METHODS if m != "reflection"
    ]
    assert_uv_close(uvs[0], uvs[1], atol=1e-12)
    assert_uv_close(uvs[0], uvs[2], atol=1e-12)
    # And the projection of a direction d is the lat-long uv of d in the sphere's frame.
    local_d = DIRECTIONS @ FRAME
    expected = np.stack(
        [
            (np.arctan2(local_d[:, 1], local_d[:, 0]) / (2 * math.pi)) % 1.0,
            np.arccos(local_d[:, 2]) / math.pi,
        ],
        axis=-1,
    )
    assert_uv_close(uvs[0], expected, atol=1e-12)


def test_reflection_mapping_follows_the_mirror_ray():
    """Viewed head-on (view = −normal), the reflected ray runs back along the normal."""
    uv_reflect, hit = o_maps(CYLINDER, POINTS, NORMALS, OBJECT_CENTRE, -NORMALS, method="reflection")
    uv_normal, _ = o_maps(CYLINDER, POINTS, NORMALS, OBJECT_CENTRE, VIEWS, method="object_normal")
    hit = np.asarray(hit)
    assert hit.sum() >= N - 2, hit  # steep normals leave the open cylinder through its ends
    assert_uv_close(np.asarray(uv_reflect)[hit], np.asarray(uv_normal)[hit], atol=1e-12)


@pytest.mark.parametrize("method", ["centroid", "object_normal"])
def test_o_map_of_a_quadric_object_matches_the_hand_computation(method):
    """An ellipsoid (x/a)² + (y/b)² + (z/c)² = 1: normal ∝ (x/a², y/b², z/c²)."""
    axes = np.array([0.9, 0.5, 0.3])
    offsets = DIRECTIONS * axes
    points = OBJECT_CENTRE + offsets
    normals = offsets / axes**2
    check_against_hand("sphere", method, points, normals, OBJECT_CENTRE, VIEWS)
    check_against_hand("cylinder", method, points, normals, OBJECT_CENTRE, VIEWS)


def test_o_map_of_a_displaced_object_matches_the_hand_computation():
    """A bumpy sphere (real displacement) mapped through the cylinder by its true normal."""
    base = jaxtex.Sphere(OBJECT_CENTRE, OBJECT_RADIUS)

    def height(uv):
        return 0.1 * jnp.sin(2 * math.pi * uv[0]) * jnp.sin(math.pi * uv[1]) ** 2

    uv = np.stack([RNG.uniform(0, 1, N), RNG.uniform(0.1, 0.9, N)], axis=-1)
    points, normals = jax.jit(
        jax.vmap(
            lambda q: (jaxtex.displaced_point(base, height, q), jaxtex.displaced_normal(base, height, q))
        )
    )(uv)
    radial = np.asarray(points) - OBJECT_CENTRE
    radial /= np.linalg.norm(radial, axis=-1, keepdims=True)
    assert np.max(np.arccos(np.clip(np.sum(radial * np.asarray(normals), -1), -1, 1))) > 0.05, (
        "the normals must be bumped"
    )
    check_against_hand(
        "cylinder", "object_normal", np.asarray(points), np.asarray(normals), OBJECT_CENTRE, VIEWS
    )


# --- Misses ---------------------------------------------------------------------------

AXIS = FRAME[:, 2]


def test_misses_are_flagged_with_the_surface_normal_uv():
    """Lines that leave the open, finite cylinder through its ends: hit False, uv = uv(point), finite."""
    # Points straight above and below the centroid (the centroid's line runs along the axis),
    # with normals along the axis (both ways miss) and viewed head-on (the mirror ray runs
    # back along the axis); then object points with axial normals.
    points = np.stack([OBJECT_CENTRE + 0.5 * AXIS, OBJECT_CENTRE - 0.5 * AXIS, *POINTS[2 : N - 2]])
    normals = np.stack([AXIS, -AXIS] + [AXIS] * (N - 4))
    views = -normals
    foot, _ = o_maps(CYLINDER, points, normals, OBJECT_CENTRE, views, method="surface_normal")
    for method in ("centroid", "object_normal", "reflection"):
        uv, hit = (
            np.asarray(a) for a in o_maps(CYLINDER, points, normals, OBJECT_CENTRE, views, method=method)
        )
        assert not np.any(hit[:2]), method
        if method != "centroid":
            assert not np.any(hit), method
        expected = [
            hand_o_map("cylinder", CYLINDER, method, p, n, OBJECT_CENTRE, v)
            for p, n, v in zip(points, normals, views)
        ]
        np.testing.assert_array_equal(hit, [h for _, h in expected])
        np.testing.assert_allclose(uv[~hit], np.asarray(foot)[~hit], atol=0)
        assert np.all(np.isfinite(uv))


def test_object_normal_uses_the_backward_line_where_the_forward_one_misses():
    """An intermediate plane behind the point: the normal's line meets it only backwards."""
    plane = jaxtex.Plane(np.zeros(3), np.array([2.0, 0.0, 0.0]), np.array([0.0, 3.0, 0.0]))
    points = np.array([[0.5, 0.6, 1.0], [1.0, 1.5, 2.0], [0.2, 0.3, 1.0], [0.1, 0.1, 1.0]] * (N // 4))
    normals = np.array([[0.0, 0.0, 1.0], [0.3, 0.0, -1.0], [1.0, 0.0, 0.0], [0.1, -0.2, 0.9]] * (N // 4))
    uv, hit = o_maps(plane, points, normals, np.zeros(3), normals, method="object_normal")
    np.testing.assert_array_equal(hit, [True, True, False, True] * (N // 4))  # the third is parallel
    # Forward (the second) or backward (the first, fourth): the foot along the line at z = 0.
    t = -points[:, 2] / (normals[:, 2] + (normals[:, 2] == 0))
    foot = points + t[:, None] * normals
    expected = np.stack([foot[:, 0] / 2.0, foot[:, 1] / 3.0], axis=-1)
    expected[2::4] = [0.1, 0.1]  # the miss: uv of the point's own foot (0.2/2, 0.3/3)
    np.testing.assert_allclose(uv, expected, atol=1e-14)


UV_WEIGHTS = {
    "centroid": [0.7, -0.4],
    "object_normal": [-0.3, 0.9],
    "reflection": [0.5, 0.6],
    "surface_normal": [0.2, -1.1],
}


def weighted_uv(surface, point, normal, centroid, view):
    """A scalar that depends on the uv of every method (with distinct weights)."""
    out = all_methods(surface, point, normal, centroid, view)
    return sum(out[m][0] @ np.array(w) for m, w in UV_WEIGHTS.items())


GRAD_WEIGHTED_UV = jax.jit(jax.grad(weighted_uv, argnums=(0, 1, 2, 3, 4)))


def test_gradients_are_finite_for_misses_grazing_and_singular_lines():
    cases = [  # (point, normal, view): along the axis (misses), grazing the rim, at the centroid itself
        (OBJECT_CENTRE + 0.5 * AXIS, AXIS, -AXIS),
        (
            CENTRE + FRAME @ np.array([1.9, 0.0, 2.9]),
            FRAME @ np.array([0.0, 1.0, 0.0]),
            FRAME @ np.array([0.0, 1.0, 0.0]),
        ),
        (OBJECT_CENTRE, DIRECTIONS[0], VIEWS[0]),
        (CENTRE, AXIS, AXIS),
    ]
    for p, n, v in cases:
        for method, (uv, _) in ALL_METHODS(CYLINDER, p, n, OBJECT_CENTRE, v).items():
            assert np.all(np.isfinite(uv)), method
        for leaf in jax.tree_util.tree_leaves(GRAD_WEIGHTED_UV(CYLINDER, p, n, OBJECT_CENTRE, v)):
            assert np.all(np.isfinite(leaf)), p


def test_gradients_match_finite_differences():
    """∂uv/∂(intermediate radius, point, normal, centroid, view) of every method (weighted
    differently, so that no error cancels), against central differences."""
    args = (POINTS[5], NORMALS[5], OBJECT_CENTRE, VIEWS[5])
    grads = GRAD_WEIGHTED_UV(CYLINDER, *args)
    auto = np.concatenate([[grads[0].radius], *grads[1:]])

    def f(x):  # through the jitted `all_methods`, which takes the surface as a pytree
        surface = jaxtex.Cylinder(CENTRE, x[0], 6.0, FRAME)
        out = ALL_METHODS(surface, x[1:4], x[4:7], x[7:10], x[10:13])
        return sum(float(out[m][0] @ np.array(w)) for m, w in UV_WEIGHTS.items())

    numeric = numerical_grad(f, np.concatenate([[float(CYLINDER.radius)], *args]))
    np.testing.assert_allclose(auto, numeric, rtol=1e-6, atol=1e-8)
    assert np.all(np.abs(auto[[0, 1, 4, 7, 10]]) > 1e-3), auto  # every input matters


# --- Eager vs jit, vmap vs loop, dtypes, bad input ---------------------------------


def all_methods(surface, point, normal, centroid, view):
    return {m: jaxtex.o_map(surface, point, normal, method=m, centroid=centroid, view=view) for m in METHODS}


ALL_METHODS = jax.jit(all_methods)


def test_eager_matches_jit():
    assert_eager_matches_jit(
        ALL_METHODS, CYLINDER, POINTS[0], NORMALS[0], OBJECT_CENTRE, VIEWS[0], rtol=1e-12, atol=1e-12
    )


def test_vmap_matches_loop():
    for method in METHODS:
        batched = o_maps(CYLINDER, POINTS, NORMALS, OBJECT_CENTRE, VIEWS, method=method)
        looped = [
            ALL_METHODS(CYLINDER, p, n, OBJECT_CENTRE, v)[method] for p, n, v in zip(POINTS, NORMALS, VIEWS)
        ]
        np.testing.assert_allclose(batched[0], np.stack([uv for uv, _ in looped]), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(batched[1], np.stack([h for _, h in looped]))


def test_float32_in_float32_out():
    f32 = np.float32
    surface = jaxtex.Cylinder(CENTRE.astype(f32), f32(2.0), f32(6.0), FRAME.astype(f32))
    out = ALL_METHODS(surface, *(a.astype(f32) for a in (POINTS[0], NORMALS[0], OBJECT_CENTRE, VIEWS[0])))
    assert_dtype({m: uv for m, (uv, _) in out.items()}, np.float32)
    assert all(hit.dtype == bool for _, hit in out.values())
    out64 = ALL_METHODS(CYLINDER, POINTS[0], NORMALS[0], OBJECT_CENTRE, VIEWS[0])
    for m in METHODS:
        assert_uv_close(out[m][0], out64[m][0], atol=1e-5)


def test_unknown_method_raises_listing_the_supported_ones():
    with pytest.raises(ValueError) as info:
        jaxtex.o_map(CYLINDER, POINTS[0], NORMALS[0], method="spherical")
    message = str(info.value)
    assert "'spherical'" in message and all(f"'{m}'" in message for m in METHODS), message


@pytest.mark.parametrize("method, missing", [("centroid", "centroid"), ("reflection", "view")])
def test_a_method_without_its_input_raises(method, missing):
    with pytest.raises(ValueError, match=f"`{missing}`"):
        jaxtex.o_map(CYLINDER, POINTS[0], NORMALS[0], method=method)


@pytest.mark.parametrize(
    "point, normal, name, actual",
    [
        (np.zeros(2), np.ones(3), "point", "(2,)"),
        (np.zeros(3), np.ones(4), "normal", "(4,)"),
        (np.zeros((2, 3)), np.ones(3), "point", "(2, 3)"),
    ],
)
def test_wrong_shapes_raise_naming_expected_and_actual(point, normal, name, actual):
    assert_raises_wrong_shape(
        lambda: jaxtex.o_map(CYLINDER, point, normal, method="surface_normal"), name, "(3,)", actual
    )
