"""Environment maps: reflect, lat-long, cube and sphere maps.

Oracles: `jaxtex.Sphere`'s uv convention (lat-long maps are built from
`Sphere.point`, not from the module under test, and mirrored left-right: a
panorama is the sphere's texture seen from inside); the GL spec's sc/tc/ma
table written out literally (the GL-frame tests pass `convention="gl"`; the
default z-up frame is tested against cameras looking at each face); a
mirror sphere traced in closed form with numpy; an orthographic mirror
ball for the sphere map; the limits of the lookup on both sides of every
cube edge and around every corner. Maps are small (8 × 16
lat-long, 6 × 8 × 8 cube) except the one of the accuracy tests, and every
jitted function is jitted once here.
"""

import functools
import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_dtype, numerical_grad
from hypothesis import given
from hypothesis import strategies as st

import jaxtex

PinholeCamera, Sphere = jaxtex.PinholeCamera, jaxtex.Sphere

OPTIONS = ("filter", "max_anisotropy")
reflect = jax.jit(jaxtex.reflect)
latlong_uv = jax.jit(jaxtex.latlong_uv, static_argnames=("convention",))
sample_latlong = jax.jit(jaxtex.sample_latlong, static_argnames=OPTIONS + ("convention",))
# The cube tests below check GL's own table, in GL's frame; `test_cube_default_*` the z-up default.
cube_face_uv_z_up = jax.jit(jaxtex.cube_face_uv)
sample_cube_z_up = jax.jit(jaxtex.sample_cube, static_argnames=("filter",))
cube_face_uv = jax.jit(functools.partial(jaxtex.cube_face_uv, convention="gl"))
sample_cube = jax.jit(functools.partial(jaxtex.sample_cube, convention="gl"), static_argnames=("filter",))
spheremap_uv = jax.jit(jaxtex.spheremap_uv)
sample_spheremap = jax.jit(jaxtex.sample_spheremap, static_argnames=OPTIONS)
sample_mipmap = jax.jit(jaxtex.sample_mipmap, static_argnames=OPTIONS + ("wrap",))
sample = jax.jit(jaxtex.sample, static_argnames=("filter", "wrap"))
uv_jacobian = jax.jit(jaxtex.uv_jacobian, static_argnums=0)

RNG = np.random.default_rng(0)


def unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# Inverses of the maps, the oracles of the round trips: numpy, from the formulas.


def latlong_direction(uv):
    """The unit direction at panorama uv: φ = 2π(1 − u) about z from x, θ = πv from +z."""
    uv = np.asarray(uv, np.float64)
    phi, theta = 2 * math.pi * (1 - uv[..., 0]), math.pi * uv[..., 1]
    return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=-1)


def spheremap_direction(uv):
    """The reflection direction (GL eye space) at sphere-map uv inside the disc.

    The map is an orthographic picture of a mirror ball: its normal at uv is
    n = (2u − 1, 1 − 2v, √(1 − n_x² − n_y²)), and the eye ray (0, 0, −1)
    reflects to r = (0, 0, −1) − 2 (n·(0, 0, −1)) n.
    """
    uv = np.asarray(uv, np.float64)
    nx, ny = 2 * uv[..., 0] - 1, 1 - 2 * uv[..., 1]
    n = np.stack([nx, ny, np.sqrt(np.clip(1 - nx * nx - ny * ny, 0, None))], axis=-1)
    return np.array([0, 0, -1.0]) + 2 * n[..., 2:] * n


@jax.jit
def g(d):
    """A smooth function of a unit direction, different in each channel (the test environment)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return jnp.stack([x + 0.5 * y * z, y - 0.3 * x * x, jnp.sin(2 * z) + x * y], axis=-1)


def latlong_from_function(f, height, width):
    """A lat-long panorama texel by texel through `Sphere.point` (the S-mapping, independent of _envmap).

    The sphere's texture is seen from outside; the panorama, seen from inside,
    is its mirror image: column j of the panorama is column W − 1 − j of the sphere's.
    """
    j, i = np.meshgrid(np.arange(width), np.arange(height))
    uv = np.stack([(j + 0.5) / width, (i + 0.5) / height], axis=-1).reshape(-1, 2)
    return np.asarray(f(SPHERE_POINT(jnp.asarray(uv)))).reshape(height, width, -1)[:, ::-1]


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q * np.linalg.det(q)  # det +1


SPHERE_POINT = jax.jit(jax.vmap(Sphere(jnp.zeros(3), 1.0).point))
build_mipmap = jax.jit(jaxtex.build_mipmap)
LL = RNG.normal(size=(8, 16, 3))  # H ≠ W, random: every texel distinct
LL_MIP = build_mipmap(LL)
G_LL = latlong_from_function(g, 32, 64)  # smooth, fine enough for accuracy checks
FACES = np.asarray(jaxtex.cube_from_function(g, 8, dtype=jnp.float64, convention="gl"))
SPHERE_MAP = RNG.normal(size=(8, 12, 3))
ROTATION = random_rotation(RNG)

N = 16  # directions per call, so that compiled code is shared between tests
DIRS = unit(RNG.normal(size=(N, 3)))
DD = 0.05 * RNG.normal(size=(N, 3, 2))  # a footprint ∂d/∂pixel for each direction


def in_chunks(fn, *arrays):
    """`fn` over the rows of `arrays`, N rows per call (the last chunk padded), concatenated."""
    rows = len(arrays[0])
    pad = -rows % N
    padded = [np.concatenate([a, np.repeat(a[-1:], pad, axis=0)]) for a in arrays]
    out = [fn(*(a[k : k + N] for a in padded)) for k in range(0, rows + pad, N)]
    return jax.tree_util.tree_map(lambda *xs: np.concatenate(xs)[:rows], *out)


# --- reflect ------------------------------------------------------------------------


@given(
    st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda n: np.linalg.norm(n) > 0.1),
)
def test_reflect_is_a_mirror(d, n):
    d, n = np.array(d), unit(n)
    r = np.asarray(reflect(d, n))
    np.testing.assert_allclose(np.linalg.norm(r), np.linalg.norm(d), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r @ n, -(d @ n), atol=1e-12)  # normal component flipped
    np.testing.assert_allclose(np.cross(r - d, n), 0, atol=1e-11)  # tangential component kept
    np.testing.assert_allclose(reflect(r, n), d, atol=1e-11)  # an involution


def test_reflect_example_and_broadcasting():
    # A ray going down-right onto the floor (normal +y) leaves up-right.
    d = np.array([1.0, -1.0, 0.0]) / math.sqrt(2)
    np.testing.assert_allclose(reflect(d, np.array([0.0, 1.0, 0.0])), [1 / math.sqrt(2), 1 / math.sqrt(2), 0])
    # One normal for a batch of directions; the side of the normal does not matter.
    n = unit([0.2, -0.3, 0.9])
    np.testing.assert_allclose(jaxtex.reflect(DIRS, n), jaxtex.reflect(DIRS, -n), atol=1e-15)
    np.testing.assert_allclose(jaxtex.reflect(DIRS, n), [jaxtex.reflect(d, n) for d in DIRS], atol=1e-15)


# --- Lat-long -----------------------------------------------------------------------


def _circular(a, b):
    """|a − b| for u in the circle [0, 1) (u = 0 ≡ 1 at the seam)."""
    d = np.abs(np.asarray(a) - np.asarray(b)) % 1
    return np.minimum(d, 1 - d)


SPECIAL_DIRS = np.array(
    [
        [0, 0, 1],
        [0, 0, -1],
        [1, 0, 0],
        [1, -0.0, 0],
        [1, 1e-12, 0.3],
        [1, -1e-12, -0.3],
        [-1, 0, 0],
        [0, 1, 0],
        [0, -1, 0],
        [1e-9, 0, 1],
        [0, -1e-9, -1],
        [0.3, 0.4, 0.5],
        [-2, 0.5, 3],
        [0.1, 0.2, -5],
        [0, 0, 0],
        [-1, -1e-12, 0],
    ]
)


def test_latlong_uv_is_the_spheres_uv():
    # Rotated and off-centre, on the seam and at the poles: uv of the sphere
    # point centre + r·d̂ is latlong_uv(d, convention="sphere") in the same
    # frame, and the panorama's u is 1 − u.
    centre = np.array([0.5, -1.0, 2.0])
    sphere = Sphere(jnp.asarray(centre), 2.0, jnp.asarray(ROTATION))
    dirs = np.concatenate([SPECIAL_DIRS[:-2], DIRS[:2]])  # the zero vector is no point of the sphere
    points = centre + 2.0 * unit(ROTATION @ dirs.T).T  # env-frame directions, in world coordinates
    expected = jax.jit(jax.vmap(sphere.uv))(jnp.asarray(points))
    uv = latlong_uv(points - centre, world_from_env=ROTATION, convention="sphere")
    assert np.all(_circular(uv[:, 0], expected[:, 0]) < 1e-12)
    np.testing.assert_allclose(uv[:, 1], expected[:, 1], atol=1e-12)
    panorama = latlong_uv(points - centre, world_from_env=ROTATION)
    assert np.all(_circular(panorama[:, 0], 1 - expected[:, 0]) < 1e-12)
    np.testing.assert_allclose(panorama[:, 1], expected[:, 1], atol=1e-12)
    # The unrotated poles and seam, by value.
    axes = np.array([[0, 0, 1.0], [0, 0, -1.0], [1, 0, 0.0], [0, 1, 0.0], [-1, 0, 0.0]])
    uv = latlong_uv(axes, convention="sphere")
    np.testing.assert_allclose(uv, [[0, 0], [0, 1], [0, 0.5], [0.25, 0.5], [0.5, 0.5]], atol=1e-15)
    # Seen from inside, +y (to the left of a viewer facing +x, z up) is at u = ¾, not ¼.
    expected = [[1, 0], [1, 1], [1, 0.5], [0.75, 0.5], [0.5, 0.5]]
    np.testing.assert_allclose(latlong_uv(axes), expected, atol=1e-15)


def test_a_latlong_texture_on_the_sphere_is_the_environment_lookup():
    # The same (H, W, C) image sampled on jaxtex.Sphere (repeat wrap) and as an
    # environment by the direction from the centre: the same values, away from
    # the poles (where a plain `sample` has one wrap for both axes).
    centre = np.array([0.2, 0.1, -0.3])
    sphere = Sphere(jnp.asarray(centre), 1.5, jnp.asarray(ROTATION))
    uv = np.stack([RNG.uniform(0, 1, N), RNG.uniform(0.1, 0.9, N)], axis=-1)
    points = np.asarray(jax.jit(jax.vmap(sphere.point))(jnp.asarray(uv)))
    on_sphere = sample(LL, jax.jit(jax.vmap(sphere.uv))(points), filter="bilinear", wrap="repeat")
    np.testing.assert_allclose(
        sample_latlong(LL, points - centre, world_from_env=ROTATION, convention="sphere"),
        on_sphere,
        rtol=0,
        atol=1e-12,
    )
    # The sphere convention is the panorama's on the mirrored image.
    np.testing.assert_allclose(
        sample_latlong(LL[:, ::-1], points - centre, world_from_env=ROTATION), on_sphere, rtol=0, atol=1e-12
    )


@given(st.floats(0, 0.999), st.floats(0.001, 0.999))
def test_latlong_round_trip_from_uv(u, v):
    uv = np.array([u, v])
    np.testing.assert_allclose(latlong_uv(latlong_direction(jnp.asarray(uv))), uv, atol=1e-12)


def test_latlong_round_trip_from_direction():
    d = np.concatenate([DIRS, unit(SPECIAL_DIRS[:-2])])
    np.testing.assert_allclose(
        latlong_direction(latlong_uv(d, world_from_env=ROTATION)), d @ ROTATION, atol=1e-12
    )


def test_latlong_texel_centres_read_their_texel():
    h, w, _ = LL.shape
    j, i = np.meshgrid(np.arange(w), np.arange(h))
    uv = np.stack([(j + 0.5) / w, (i + 0.5) / h], axis=-1).reshape(-1, 2)
    d = 3.0 * np.asarray(latlong_direction(jnp.asarray(uv)))  # any length
    for filter in ("nearest", "bilinear", "bicubic"):
        out = in_chunks(functools.partial(sample_latlong, LL, filter=filter), d)
        np.testing.assert_allclose(out, LL.reshape(-1, 3), atol=1e-12)


def test_latlong_seam_and_poles_by_value():
    h, w, _ = LL.shape
    # On the seam (u = 0), bilinear is half-way between the last and the first column.
    row = 3
    theta = math.pi * (row + 0.5) / h
    on_seam = np.array([math.sin(theta), 0.0, math.cos(theta)])
    # Either side of it, the values converge.
    eps = np.array([1e-4, 1e-8])
    sides = [
        np.stack(
            [
                math.sin(theta) * np.cos(s * eps),
                math.sin(theta) * np.sin(s * eps),
                np.full(2, math.cos(theta)),
            ],
            axis=-1,
        )
        for s in (-1, 1)
    ]
    poles = np.array([[0, 0, 2.0], [0, 0, -1.0]])
    out = in_chunks(lambda d: sample_latlong(LL, d), np.concatenate([on_seam[None], *sides, poles]))
    np.testing.assert_allclose(out[0], (LL[row, 0] + LL[row, -1]) / 2, atol=1e-12)
    assert np.all(np.max(np.abs(out[1:3] - out[3:5]), axis=-1) < 50 * eps)
    # At the poles v = 0 and 1 clamp to the first and last row, at u = 0.
    np.testing.assert_allclose(out[5], (LL[0, 0] + LL[0, -1]) / 2, atol=1e-12)
    np.testing.assert_allclose(out[6], (LL[-1, 0] + LL[-1, -1]) / 2, atol=1e-12)
    # Nearest is the texel straight above the pole (row 0) for every azimuth.
    azimuth = np.linspace(0, 6, 7)
    near_pole = unit(np.stack([np.cos(azimuth), np.sin(azimuth), np.full(7, 1e3)], axis=-1))
    cols = (np.floor((1 - azimuth / (2 * math.pi)) * w) % w).astype(int)  # nearest: floor(u·W), u = 1 − φ/2π
    out = in_chunks(lambda d: sample_latlong(LL, d, filter="nearest"), near_pole)
    np.testing.assert_allclose(out, LL[0, cols], atol=0)


def test_latlong_mipmap_at_zero_footprint_is_bilinear():
    # The MIP path (a re-packed pyramid) and the level-0 path (a virtual
    # fetch) agree at the poles and the seam, where their wraps matter.
    d = np.concatenate([SPECIAL_DIRS, DIRS])[:N]
    bilinear = sample_latlong(LL, d)
    np.testing.assert_allclose(sample_latlong(LL_MIP, d, filter="bilinear"), bilinear, atol=1e-12)
    zero = np.zeros((N, 3, 2))
    np.testing.assert_allclose(
        sample_latlong(LL_MIP, d, d_direction=zero, filter="trilinear"), bilinear, atol=1e-12
    )
    # An image is built into a pyramid on the fly.
    np.testing.assert_allclose(
        sample_latlong(LL, d, d_direction=zero, filter="trilinear"), bilinear, atol=1e-12
    )


# A field of (unnormalized) directions d(p) = b + A p over 16 pixels, near the
# equator, with a footprint of about 2 texels of the 8 × 16 map.
FIELD_B = np.array([-0.45, -0.9, 0.12])
FIELD_A = np.array([[0.75, -0.24], [-0.36, 0.15], [0.09, 0.84]])
FIELD_PIXELS = 0.1 * np.array([[x, y] for y in range(4) for x in range(4)], np.float64)


def field(p):
    return FIELD_B + FIELD_A @ p


def test_latlong_footprint_is_the_chain_rule():
    # The footprint from d_direction equals the Jacobian of pixel → uv by
    # autodiff of the whole chain, handed to sample_mipmap directly. Near the
    # equator no level's taps reach past a pole, where the two wraps differ.
    d, dd = FIELD_PIXELS @ FIELD_A.T + FIELD_B, np.broadcast_to(FIELD_A, (N, 3, 2))  # d(p) and ∂d/∂p
    uv, J = uv_jacobian(lambda p: jaxtex.latlong_uv(field(p)), FIELD_PIXELS)
    assert np.all((uv[:, 1] > 0.3) & (uv[:, 1] < 0.7))  # levels of height ≥ 2 need v ∈ [¼, ¾]
    lam = jaxtex.mip_level(J, LL.shape[:2])
    assert np.all((lam > 1.02) & (lam < 1.2)), "the test needs minification between levels"
    expected = sample_mipmap(LL_MIP, uv, J, filter="trilinear", wrap="repeat")
    out = sample_latlong(LL_MIP, d, d_direction=dd, filter="trilinear")
    np.testing.assert_allclose(out, expected, atol=1e-12)
    assert np.max(np.abs(out - sample_latlong(LL, d))) > 0.1  # not bilinear


def test_mirror_sphere_reflects_the_environment():
    # Pixel rays of a pinhole camera onto a mirror sphere; the reflected ray
    # looks the environment up. Against: the ray–sphere intersection in
    # closed form (numpy) and the test function g of the analytic reflection.
    centre, radius = np.array([0.1, 0.2, -0.1]), 1.2
    camera = PinholeCamera.look_at(np.array([0.3, -4.0, 0.8]), centre, (6, 8), fov_y=40.0)
    sphere = Sphere(jnp.asarray(centre), radius)
    pixels = np.array([[x, y] for y in range(6) for x in range(8)], np.float64)
    envs = [(G_LL, np.eye(3)), (latlong_from_function(lambda d: g(d @ ROTATION.T), 32, 64), ROTATION)]

    def shade(p, env, world_from_env):
        origin, direction = camera.ray(p)
        t, hit = sphere.intersect(origin, direction)
        normal = sphere.normal(sphere.uv(origin + t * direction))
        return jaxtex.sample_latlong(
            env, jaxtex.reflect(direction, normal), world_from_env=world_from_env
        ), hit

    shade = jax.jit(jax.vmap(shade, in_axes=(0, None, None)))
    # numpy: |o + t d − c|² = r², the nearer root; n = (P − c)/r; r = d − 2 (d·n) n.
    o = np.asarray(camera.center)
    d = np.asarray(jax.jit(jax.vmap(camera.ray))(jnp.asarray(pixels))[1])
    oc = o - centre
    b, c = d @ oc, oc @ oc - radius**2
    disc = b * b - c
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0))
    n = (o + t[:, None] * d - centre) / radius
    r = d - 2 * np.sum(d * n, axis=-1, keepdims=True) * n
    assert 10 < hit.sum() < len(pixels), "some pixels must hit the sphere, some miss it"
    for env, world_from_env in envs:
        value, traced_hit = shade(pixels, env, world_from_env)
        np.testing.assert_array_equal(traced_hit, hit)
        # Bilinear interpolation error of the 32 × 64 map: h²/8 · |g''| ≤ (π/32)²/8 · 4 ≈ 5e-3.
        np.testing.assert_allclose(value[hit], g(r[hit]), atol=6e-3)
        # Not trivially: the unreflected view ray looks elsewhere.
        assert np.max(np.abs(g(d[hit]) - g(r[hit]))) > 0.5


def test_latlong_ewa_at_the_poles_and_seam():
    # The poles' footprint is unbounded in u; EWA clamps it (finite values).
    # Finite gradients at the singular points, for every lookup: see SINGULAR below.
    dd = np.broadcast_to(DD[0], (N, 3, 2))
    ewa = sample_latlong(LL_MIP, SPECIAL_DIRS, d_direction=dd, filter="ewa", max_anisotropy=2)
    assert np.all(np.isfinite(ewa))


# --- Cube maps ----------------------------------------------------------------------

# The GL table (OpenGL 4.6 §8.13; table 3.23 of GL 4.2 compat) exactly as printed:
# face: major axis direction, (sc, tc, ma).
GL_TABLE = {
    0: ("+rx", lambda r: (-r[2], -r[1], r[0])),
    1: ("-rx", lambda r: (r[2], -r[1], r[0])),
    2: ("+ry", lambda r: (r[0], r[2], r[1])),
    3: ("-ry", lambda r: (r[0], -r[2], r[1])),
    4: ("+rz", lambda r: (r[0], -r[1], r[2])),
    5: ("-rz", lambda r: (-r[0], -r[1], r[2])),
}


def cube_direction(face, uv):
    """The point of the cube [−1, 1]³ at uv on `face`, by inverting GL_TABLE's linear map r ↦ (sc, tc, ma)."""
    face, uv = np.asarray(face), np.asarray(uv, np.float64)
    out = np.empty(uv.shape[:-1] + (3,))
    for k, (major, table) in GL_TABLE.items():
        matrix = np.array([table(e) for e in np.eye(3)]).T  # column j: (sc, tc, ma) of axis j
        target = np.stack([2 * uv[..., 0] - 1, 2 * uv[..., 1] - 1, np.full(uv.shape[:-1], 1.0)], axis=-1)
        target[..., 2] *= -1 if major[0] == "-" else 1  # ma = ±1, the sign of the major axis
        out[face == k] = (target @ np.linalg.inv(matrix).T)[face == k]
    return out


def test_cube_face_uv_is_gls_table():
    dirs = 2.5 * RNG.normal(size=(N, 3))
    face, uv = cube_face_uv(dirs)
    for r, k, st_ in zip(dirs, np.asarray(face), np.asarray(uv)):
        axis = int(np.argmax(np.abs(r)))
        major = ("+" if r[axis] > 0 else "-") + "r" + "xyz"[axis]
        assert GL_TABLE[k][0] == major
        sc, tc, ma = GL_TABLE[k][1](r)
        np.testing.assert_allclose(st_, [(sc / abs(ma) + 1) / 2, (tc / abs(ma) + 1) / 2], atol=1e-12)
    # The axes are the face centres; ties go to x, then y; zero → centre of +X.
    axes = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float64)
    face, uv = cube_face_uv(axes)
    np.testing.assert_array_equal(face, np.arange(6))
    np.testing.assert_allclose(uv, 0.5, atol=0)
    face, _ = cube_face_uv(np.array([[1, 1, 1], [0, -1, 1], [-1, 1, 0], [0, 0, 0.0]]))
    np.testing.assert_array_equal(face, [0, 3, 1, 0])
    # Faces are top-down images: on the side faces row 0 looks up (+y).
    for k in (0, 1, 4, 5):
        _, (u, v) = cube_face_uv(axes[k] + np.array([0, 0.5, 0]))
        assert v < 0.5 and abs(u - 0.5) < 1e-12


def test_cube_round_trip():
    face, uv = cube_face_uv(DIRS, world_from_env=ROTATION)
    back = unit(np.asarray(cube_direction(face, uv)))
    np.testing.assert_allclose(back, DIRS @ ROTATION, atol=1e-12)


def test_cube_from_function_samples_texel_centres():
    size = FACES.shape[1]
    k, i, j = (a.ravel() for a in np.meshgrid(np.arange(6), np.arange(size), np.arange(size), indexing="ij"))
    uv = np.stack([(j + 0.5) / size, (i + 0.5) / size], axis=-1)
    centres = unit(np.asarray(cube_direction(jnp.asarray(k), jnp.asarray(uv))))
    np.testing.assert_allclose(FACES.reshape(-1, 3), g(centres), atol=1e-12)
    for filter in ("nearest", "bilinear"):  # the lookup at a texel centre reads the texel
        out = in_chunks(functools.partial(sample_cube, FACES, filter=filter), 5 * centres)
        np.testing.assert_allclose(out, FACES.reshape(-1, 3), atol=1e-12)
    # Scalar-valued functions get one channel; dtype as asked.
    grey = jaxtex.cube_from_function(lambda d: d[2], 3)
    assert grey.shape == (6, 3, 3, 1) and grey.dtype == jnp.float32


def _edges():
    """(point on the edge, step into face a, step into face b, face a, face b) for the 12 edges."""
    out = []
    for i, j in itertools.combinations(range(3), 2):
        k = 3 - i - j
        for si, sj in itertools.product((1, -1), repeat=2):
            p = np.zeros(3)
            p[i], p[j] = si, sj
            into_a, into_b = -sj * np.eye(3)[j], -si * np.eye(3)[i]  # away from the other face
            out.append((p, np.eye(3)[k], into_a, into_b, 2 * i + (si < 0), 2 * j + (sj < 0)))
    return out


EDGES = _edges()
STEPS = (1e-3, 1e-5, 1e-7)


def test_cube_edges_are_continuous():
    # Both sides of all 12 edges, at three places along each, at shrinking
    # distances: the two faces' values converge (linearly in the distance)
    # to one value, close to g there.
    assert len(EDGES) == 12
    rows = []
    for p, along, into_a, into_b, fa, fb in EDGES:
        for w in (-0.6, 0.0, 0.35):
            for eps in STEPS:
                rows.append(
                    (p + w * along + eps * into_a, p + w * along + eps * into_b, fa, fb, eps, p + w * along)
                )
    a, b = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    (fa, uv_a), (fb, uv_b) = in_chunks(cube_face_uv, a), in_chunks(cube_face_uv, b)
    np.testing.assert_array_equal(fa, [r[2] for r in rows])
    np.testing.assert_array_equal(fb, [r[3] for r in rows])
    va, vb = (in_chunks(lambda d: sample_cube(FACES, d), x) for x in (a, b))
    eps = np.array([r[4] for r in rows])
    jump = np.max(np.abs(va - vb), axis=-1)
    assert np.all(jump <= 20 * eps), np.max(jump / eps)
    edge_point = unit(np.array([r[5] for r in rows]))
    np.testing.assert_allclose(va, g(edge_point), atol=0.05)
    # The test has teeth: each face on its own (clamp-to-edge) jumps at an edge.
    closest = eps == STEPS[-1]
    assert np.max(jump[closest]) < 1e-5
    own_a = np.array([sample(FACES[f], u, filter="bilinear") for f, u in zip(fa[closest], uv_a[closest])])
    own_b = np.array([sample(FACES[f], u, filter="bilinear") for f, u in zip(fb[closest], uv_b[closest])])
    assert np.max(np.abs(own_a - own_b)) > 0.05


def test_cube_corners_are_continuous():
    # Near each of the 8 corners, from inside each of the 3 faces that meet
    # there: the three values converge to one.
    corners = np.array(list(itertools.product((1.0, -1.0), repeat=3)))
    eps = np.array(STEPS)
    # (corner, step, face i): into face i, by shrinking the other two coordinates.
    d = corners[:, None, None, :] * (1 - eps[None, :, None, None] * (1 - np.eye(3))[None, None])
    face, _ = in_chunks(cube_face_uv, d.reshape(-1, 3))
    expected_face = 2 * np.arange(3) + (corners < 0)  # (corner, i)
    np.testing.assert_array_equal(face.reshape(8, 3, 3), np.broadcast_to(expected_face[:, None], (8, 3, 3)))
    v = in_chunks(lambda d: sample_cube(FACES, d), d.reshape(-1, 3)).reshape(8, len(STEPS), 3, 3)
    spread = np.max(np.abs(v - v[:, :, :1]), axis=(2, 3))  # (corner, step)
    assert np.all(spread <= 20 * eps), spread
    np.testing.assert_allclose(v[:, -1, 0], g(unit(corners)), atol=0.05)


def test_cube_trilinear():
    # Zero footprint: seamless bilinear. Inside a face, away from its edges
    # on levels 0 and 1: trilinear on that face's own pyramid.
    zero = np.zeros((N, 3, 2))
    d = np.concatenate([DIRS[: N // 2], unit(SPECIAL_DIRS[: N // 2] + 1e-3)])
    out = sample_cube(FACES, d, d_direction=zero, filter="trilinear", lod_bias=0.0)
    np.testing.assert_allclose(out, sample_cube(FACES, d), atol=1e-12)
    # A camera looking at the middle of the +Z face; lod_bias puts λ between levels 0 and 1,
    # and the taps of levels 0, 1 and 2 stay on the face (|uv − ½| < ¼).
    target, up = np.array([0.05, 0.03, 1.0]), np.array([0, -1.0, 0])
    camera = PinholeCamera.look_at(np.zeros(3), target, (4, 4), fov_y=50.0, up=up)
    pixels = np.array([[x, y] for y in range(4) for x in range(4)], np.float64)

    def ray(p):
        return camera.ray(p)[1]

    d, dd = jax.jit(jax.vmap(lambda p: (ray(p), jax.jacfwd(ray)(p))))(pixels)
    face, uv = cube_face_uv(d)
    assert np.all(np.asarray(face) == 4) and np.all(np.abs(np.asarray(uv) - 0.5) < 0.25)
    uv, J = uv_jacobian(lambda p: jaxtex.cube_face_uv(ray(p), convention="gl")[1], pixels)
    bias = 0.9
    lam = jaxtex.mip_level(J, (8, 8), lod_bias=bias)
    assert np.all((lam > 0.2) & (lam < 1.0)), lam
    expected = sample_mipmap(build_mipmap(FACES[4]), uv, J, filter="trilinear", lod_bias=bias)
    out = sample_cube(FACES, d, d_direction=dd, filter="trilinear", lod_bias=bias)
    np.testing.assert_allclose(out, expected, atol=1e-12)
    assert np.max(np.abs(out - sample_cube(FACES, d))) > 1e-3  # and it is not bilinear


# The default, z-up cube frame: each face an upright, unmirrored view from the centre.
# (look direction, up) of the camera that sees face k as it is stored.
RAYS = jax.jit(jax.vmap(lambda camera, p: camera.ray(p)[1], in_axes=(None, 0)))  # camera → ray directions
FACE_VIEWS = [
    ([1.0, 0, 0], [0, 0, 1.0]),  # GL's +X: world +x
    ([-1.0, 0, 0], [0, 0, 1.0]),  # −X: world −x
    ([0, 0, 1.0], [0, -1.0, 0]),  # +Y, a cube map's top: the sky, its top row towards −y
    ([0, 0, -1.0], [0, 1.0, 0]),  # −Y, the ground, its top row towards +y
    ([0, 1.0, 0], [0, 0, 1.0]),  # +Z: world +y
    ([0, -1.0, 0], [0, 0, 1.0]),  # −Z: world −y
]


def test_cube_default_faces_are_what_a_camera_at_the_centre_sees():
    # A 90° pinhole camera of N × N pixels at the centre sees its pixel centres
    # exactly at a face's texel centres (f = N/2, principal point (N − 1)/2):
    # looking along each face's axis with the world's +z up (the side faces),
    # the picture is the face image itself, not mirrored, not upside down. So
    # a cube map exported as six camera views (posx … negz) reads as it is.
    n = 8
    faces = RNG.normal(size=(6, n, n, 2))
    pixels = np.stack(np.meshgrid(np.arange(n), np.arange(n)), axis=-1).reshape(-1, 2).astype(np.float64)
    for k, (look, up) in enumerate(FACE_VIEWS):
        camera = PinholeCamera.look_at(np.zeros(3), np.array(look), (n, n), fov_y=90.0, up=np.array(up))
        d = np.asarray(RAYS(camera, pixels))
        face, _ = in_chunks(cube_face_uv_z_up, d)
        np.testing.assert_array_equal(face, k)
        seen = in_chunks(lambda d: sample_cube_z_up(faces, d, filter="nearest"), d).reshape(n, n, 2)
        np.testing.assert_array_equal(seen, faces[k])
    # The top face is the sky: cube_from_function of the height z is positive on it.
    heights = np.asarray(jaxtex.cube_from_function(lambda d: d[2], 4))
    assert np.all(heights[2] > 0) and np.all(heights[3] < 0)
    assert np.all(heights[[0, 1, 4, 5], :2] > 0) and np.all(heights[[0, 1, 4, 5], 2:] < 0)  # top rows up


def test_cube_default_is_gls_table_on_x_z_y():
    swapped = DIRS[:, [0, 2, 1]]
    for ours, gl in zip(cube_face_uv_z_up(DIRS), cube_face_uv(swapped)):
        np.testing.assert_array_equal(ours, gl)
    rotated = cube_face_uv_z_up(DIRS, world_from_env=ROTATION)
    for ours, gl in zip(rotated, cube_face_uv((DIRS @ ROTATION)[:, [0, 2, 1]])):
        np.testing.assert_allclose(ours, gl, atol=1e-12)
    np.testing.assert_allclose(sample_cube_z_up(FACES, DIRS), sample_cube(FACES, swapped), atol=1e-15)
    # cube_from_function's texel centres are the same directions: f(x, y, z) in z-up is f(x, z, y) in GL's.
    ours = jaxtex.cube_from_function(g, 2, dtype=jnp.float64)
    swap = jnp.array([0, 2, 1])
    gl = jaxtex.cube_from_function(lambda d: g(d[swap]), 2, dtype=jnp.float64, convention="gl")
    np.testing.assert_allclose(ours, gl, atol=1e-15)


def test_panorama_reads_unmirrored_and_upright():
    # A viewer at the centre looking horizontally (z up) sees the panorama as
    # published: u grows to the right of the picture, the top rows are above.
    # The camera looks along −x (u = ½, away from the seam).
    camera = PinholeCamera.look_at(np.zeros(3), np.array([-1.0, 0, 0]), (5, 7), fov_y=60.0)
    pixels = np.stack(np.meshgrid(np.arange(7.0), np.arange(5.0)), axis=-1).reshape(-1, 2)
    d = np.asarray(RAYS(camera, pixels))
    uv = np.asarray(latlong_uv(d)).reshape(5, 7, 2)
    assert np.all(np.diff(uv[..., 0], axis=1) > 0) and np.all(np.diff(uv[..., 1], axis=0) > 0)
    sphere = np.asarray(latlong_uv(d, convention="sphere")).reshape(5, 7, 2)
    assert np.all(np.diff(sphere[..., 0], axis=1) < 0)  # the texture seen from outside reads mirrored


def test_unknown_conventions_are_refused():
    with pytest.raises(ValueError, match=r"Unknown convention='inside'; supported: 'panorama', 'sphere'"):
        jaxtex.latlong_uv(np.ones(3), convention="inside")
    with pytest.raises(ValueError, match=r"Unknown convention='y_up'; supported: 'z_up', 'gl'"):
        jaxtex.sample_cube(FACES, np.ones(3), convention="y_up")
    with pytest.raises(ValueError, match=r"Unknown convention='sphere'"):
        jaxtex.cube_from_function(g, 2, convention="sphere")


# --- Sphere maps --------------------------------------------------------------------


def test_spheremap_is_a_photograph_of_a_mirror_ball():
    # An orthographic eye looking down −z at a mirror ball sees, at the ball's
    # point with normal n, the direction reflect((0, 0, −1), n); a top-down
    # picture of the ball puts that point at (½ + n_x/2, ½ − n_y/2).
    n = unit(np.concatenate([RNG.normal(size=(N, 2)) * 0.4, np.ones((N, 1))], axis=-1))
    r = reflect(np.array([0.0, 0.0, -1.0]), n)
    np.testing.assert_allclose(spheremap_uv(r), 0.5 + np.stack([n[:, 0], -n[:, 1]], axis=-1) / 2, atol=1e-12)
    # By value: back to the eye at the centre, +x right, +y up (top rows).
    s = 0.5 / math.sqrt(2)
    uv = in_chunks(spheremap_uv, np.array([[0, 0, 1.0], [1, 0, 0], [0, 1, 0], [0, -2, 0]]))
    np.testing.assert_allclose(uv, [[0.5, 0.5], [0.5 + s, 0.5], [0.5, 0.5 - s], [0.5, 0.5 + s]], atol=1e-15)


def test_spheremap_round_trip():
    d = np.concatenate([DIRS, unit(SPECIAL_DIRS[[0, 2, 6, 7, 8, 11, 12, 13]])])
    uv = in_chunks(lambda d: spheremap_uv(d, world_from_env=ROTATION), d)
    assert np.all(np.linalg.norm(uv - 0.5, axis=-1) <= 0.5 + 1e-12)
    np.testing.assert_allclose(spheremap_direction(jnp.asarray(uv)), d @ ROTATION, atol=1e-9)


SPHERE_MIP = build_mipmap(SPHERE_MAP)


def test_spheremap_singular_direction():
    # (0, 0, −1) is the whole rim; it reads the rim point straight below,
    # which is the limit from −y; from any side the limit is on the rim.
    azimuth = np.linspace(0, 2 * math.pi, 7)
    near = np.stack([np.cos(azimuth), np.sin(azimuth), np.full(7, -1e6)], axis=-1)
    d = np.concatenate([[[0, 0, -1.0], [0, -1e-7, -1.0], [0, 0, -3.0]], near, DIRS[:6]])
    uv = spheremap_uv(d)
    np.testing.assert_allclose(uv[0], [0.5, 1.0], atol=0)
    np.testing.assert_allclose(uv[1], [0.5, 1.0], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(uv[3:10] - 0.5, axis=-1), 0.5, atol=1e-9)
    np.testing.assert_allclose(
        sample_spheremap(SPHERE_MAP, d)[0], SPHERE_MAP[-1, 5:7].mean(axis=0), atol=1e-12
    )
    # Finite gradients there: see SINGULAR below.


def test_spheremap_frame_of_a_pinhole_camera():
    # The documented GL eye frame of an OpenCV-axes camera: the direction back
    # to the camera is the centre, world up is up in the map, camera right is right.
    camera = PinholeCamera.look_at(np.array([1.0, -3.0, 0.5]), np.zeros(3), (4, 4))
    eye = camera.world_from_camera[:, :3] @ jnp.diag(jnp.array([1.0, -1.0, -1.0]))
    forward = np.asarray(camera.world_from_camera[:, 2])
    right = np.asarray(camera.world_from_camera[:, 0])
    uv = in_chunks(lambda d: spheremap_uv(d, world_from_env=eye), np.array([-forward, [0, 0, 1.0], right]))
    np.testing.assert_allclose(uv[0], [0.5, 0.5], atol=1e-12)
    assert uv[1, 1] < 0.5 and uv[2, 0] > 0.5


def test_sample_spheremap_reads_the_image():
    # At texel centres inside the disc, every filter reads the texel.
    h, w, _ = SPHERE_MAP.shape
    j, i = np.meshgrid(np.arange(w), np.arange(h))
    uv = np.stack([(j + 0.5) / w, (i + 0.5) / h], axis=-1).reshape(-1, 2)
    inside = np.linalg.norm(uv - 0.5, axis=-1) < 0.45
    uv, texels = uv[inside][:N], SPHERE_MAP.reshape(-1, 3)[inside][:N]
    assert len(uv) == N
    d = np.asarray(spheremap_direction(jnp.asarray(uv)))
    for filter in ("nearest", "bilinear", "bicubic"):
        np.testing.assert_allclose(sample_spheremap(SPHERE_MAP, d, filter=filter), texels, atol=1e-12)
    zero = np.zeros((N, 3, 2))
    np.testing.assert_allclose(
        sample_spheremap(SPHERE_MIP, d, d_direction=zero, filter="trilinear"), texels, atol=1e-12
    )


# --- Every public function: eager vs jit, vmap vs loop, float32, gradients ----------

NORMAL = unit([0.2, -0.5, 0.8])
# The batch of the per-function checks: generic directions (gradients
# checked against finite differences there), then each map's singular
# points (values and gradients must be finite there): the lat-long poles and
# seam, cube edges and corners, the zero vector, the sphere map's (0, 0, −1).
GENERIC = 8
SINGULAR = np.array(
    [[0, 0, 1], [0, 0, -1], [1, 0, 0], [1, -1e-12, -0.3], [1, 1, 0], [-1, 1, -1], [0, 0, 0], [0, -1e-7, -1]],
    np.float64,
)
BATCH = np.concatenate([DIRS[:GENERIC], SINGULAR])
BATCH_DD = 10 * DD  # footprints of 1–3 texels: λ between levels
LOOP_ROWS = (0, 1, GENERIC + 1)  # compared one at a time, op by op


def _cases():
    """name → (function of one direction and its footprint, whether to run it op by op too).

    The MIP variants are not run eagerly (thousands of ops, each compiled on
    its own); their functions are, through the level-0 variants.
    """

    def cast(tree, like):
        return jax.tree_util.tree_map(lambda b: jnp.asarray(b, like.dtype), tree)

    def mip(lookup, env):
        return lambda d, dd: lookup(cast(env, d), d, d_direction=dd, filter="trilinear")

    return {
        "reflect": (lambda d, dd: jaxtex.reflect(d, cast(NORMAL, d)), True),
        "latlong_uv": (lambda d, dd: jaxtex.latlong_uv(d, world_from_env=cast(ROTATION, d)), True),
        "sample_latlong": (lambda d, dd: jaxtex.sample_latlong(cast(LL, d), d), True),
        "sample_latlong/trilinear": (mip(jaxtex.sample_latlong, LL_MIP), False),
        "cube_face_uv": (lambda d, dd: jaxtex.cube_face_uv(d)[1], True),
        "sample_cube": (lambda d, dd: jaxtex.sample_cube(cast(FACES, d), d), True),
        "sample_cube/trilinear": (mip(jaxtex.sample_cube, FACES), False),
        "spheremap_uv": (lambda d, dd: jaxtex.spheremap_uv(d), True),
        "sample_spheremap": (lambda d, dd: jaxtex.sample_spheremap(cast(SPHERE_MAP, d), d), True),
        "sample_spheremap/trilinear": (mip(jaxtex.sample_spheremap, SPHERE_MIP), False),
    }


CASES = _cases()


@pytest.mark.parametrize("name", CASES)
def test_eager_jit_vmap_loop_float32(name):
    # jax.vmap over a batch of directions, jitted, against directions alone
    # (op by op where `eager`): vmap vs loop and jit vs eager at once.
    f, eager = CASES[name]
    batched = jax.jit(jax.vmap(f))
    out = np.asarray(batched(BATCH, BATCH_DD))
    assert np.all(np.isfinite(out))
    one = f if eager else jax.jit(f)
    with jax.disable_jit(eager):
        looped = np.stack([one(BATCH[i], BATCH_DD[i]) for i in LOOP_ROWS])
    np.testing.assert_allclose(out[list(LOOP_ROWS)], looped, rtol=1e-10, atol=1e-10)
    # float32 in, float32 out (x64 is on in the tests), close to float64.
    out32 = batched(BATCH[:GENERIC].astype(np.float32), BATCH_DD[:GENERIC].astype(np.float32))
    assert_dtype(out32, jnp.float32)
    np.testing.assert_allclose(out32, out[:GENERIC], rtol=0, atol=2e-4)


@pytest.mark.parametrize("name", CASES)
def test_gradients_are_finite_and_match_finite_differences(name):
    f, _ = CASES[name]
    weights = jnp.asarray(RNG.normal(size=3))  # a generic linear functional of the output

    def loss(d, dd):
        out = f(d, dd)
        return jnp.sum(out * weights[: out.shape[-1]])

    value_and_grad = jax.jit(jax.vmap(jax.value_and_grad(loss)))
    auto = np.asarray(value_and_grad(BATCH, BATCH_DD)[1])
    assert np.all(np.isfinite(auto)), SINGULAR[~np.all(np.isfinite(auto[GENERIC:]), axis=-1)]
    assert np.all(np.any(auto[:GENERIC] != 0, axis=-1))
    # Central differences of all rows at once, one coordinate at a time (float64).
    step = 1e-6
    numeric = np.stack(
        [
            (value_and_grad(BATCH + step * e, BATCH_DD)[0] - value_and_grad(BATCH - step * e, BATCH_DD)[0])
            / (2 * step)
            for e in np.eye(3)
        ],
        axis=-1,
    )
    np.testing.assert_allclose(auto[:GENERIC], numeric[:GENERIC], rtol=1e-5, atol=1e-7)


def test_gradients_in_the_maps_and_the_footprint():
    # The lookups are linear in the map: the derivative along a random map E
    # is the lookup of E itself.
    maps = (LL, FACES, SPHERE_MAP)
    e = tuple(RNG.normal(size=m.shape) for m in maps)

    def lookups(ll, faces, spheremap):
        return (
            jaxtex.sample_latlong(ll, DIRS),
            jaxtex.sample_cube(faces, DIRS, convention="gl"),
            jaxtex.sample_spheremap(spheremap, DIRS),
        )

    _, tangents = jax.jit(lambda m, t: jax.jvp(lookups, m, t))(maps, e)
    expected = (sample_latlong(e[0], DIRS), sample_cube(e[1], DIRS), sample_spheremap(e[2], DIRS))
    for tangent, value in zip(tangents, expected):
        np.testing.assert_allclose(tangent, value, atol=1e-12)
    # The trilinear lookup is differentiable in the footprint (through λ).
    d, dd = DIRS[5], 10 * DD[5]
    value_and_grad = jax.jit(
        jax.value_and_grad(
            lambda dd: jnp.sum(jaxtex.sample_latlong(LL_MIP, d, d_direction=dd, filter="trilinear"))
        )
    )
    auto = np.asarray(value_and_grad(dd)[1])
    assert np.max(np.abs(auto)) > 1e-3  # λ is between levels, not clamped
    np.testing.assert_allclose(
        auto, numerical_grad(lambda dd: value_and_grad(dd)[0], dd), rtol=1e-5, atol=1e-7
    )


def test_cube_from_function_under_jit_and_float32():
    faces = jax.jit(lambda: jaxtex.cube_from_function(g, 4, dtype=jnp.float64))()
    np.testing.assert_allclose(faces, jaxtex.cube_from_function(g, 4, dtype=jnp.float64), atol=1e-15)
    assert_dtype(jaxtex.cube_from_function(g, 4), jnp.float32)


# --- Structural mistakes fail at trace time, naming expected and actual -------------


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda: jaxtex.reflect(np.ones(2), np.ones(3)),
            r"`d` must have shape \(\.\.\., 3\), got shape \(2,\)",
        ),
        (
            lambda: jaxtex.latlong_uv(np.ones((4, 2))),
            r"`direction` must have shape \(\.\.\., 3\), got shape \(4, 2\)",
        ),
        (
            lambda: jaxtex.latlong_uv(np.ones(3), world_from_env=np.eye(4)),
            r"`world_from_env` must have shape \(3, 3\)",
        ),
        (
            lambda: jaxtex.sample_latlong(np.ones((8, 16)), np.ones(3)),
            r"`env` must have shape \(height, width, channels\)",
        ),
        (
            lambda: jaxtex.sample_latlong(LL, np.ones(3), filter="cubic"),
            r"Unknown filter='cubic'; supported: 'nearest'",
        ),
        (
            lambda: jaxtex.sample_latlong(LL, np.ones(3), filter="trilinear"),
            r"needs the footprint `d_direction`",
        ),
        (
            lambda: jaxtex.sample_latlong(
                LL, np.ones((2, 3)), d_direction=np.ones((3, 2)), filter="trilinear"
            ),
            r"`d_direction` must have shape \(2, 3, 2\), got shape \(3, 2\)",
        ),
        (
            lambda: jaxtex.sample_cube(np.ones((6, 8, 7, 3)), np.ones(3)),
            r"`faces` must have shape \(6, size, size, channels\), got shape \(6, 8, 7, 3\)",
        ),
        (
            lambda: jaxtex.sample_cube(FACES, np.ones(3), filter="ewa"),
            r"Unknown filter='ewa'; supported: 'nearest', 'bilinear', 'trilinear'",
        ),
        (
            lambda: jaxtex.sample_cube(FACES, np.ones(3), filter="trilinear"),
            r"needs the footprint `d_direction`",
        ),
        (lambda: jaxtex.cube_from_function(g, 0), r"`size` must be a positive int, got 0"),
        (
            lambda: jaxtex.cube_from_function(lambda d: jnp.outer(d, d), 2),
            r"got shape \(3, 3\) per direction",
        ),
        (
            lambda: jaxtex.spheremap_uv(np.ones(4)),
            r"`direction` must have shape \(\.\.\., 3\), got shape \(4,\)",
        ),
        (lambda: jaxtex.sample_spheremap(SPHERE_MAP, np.ones(3), filter="box"), r"Unknown filter='box'"),
    ],
)
def test_bad_input_raises_value_error(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_integer_and_half_precision_maps_are_refused():
    with pytest.raises(TypeError, match="floating-point"):
        jaxtex.sample_cube(np.ones((6, 2, 2, 1), np.uint8), np.ones(3))
    with pytest.raises(TypeError, match="half precision"):
        jaxtex.sample_latlong(np.ones((2, 4, 1), np.float16), np.ones(3))


def test_non_finite_directions_give_zero():
    bad = np.array([[np.nan, 0, 1], [np.inf, 0, 0], [0, -np.inf, 1]])
    for out in (sample_latlong(LL, bad), sample_cube(FACES, bad), sample_spheremap(SPHERE_MAP, bad)):
        np.testing.assert_array_equal(out, 0)


def test_environment_lookups_take_the_filter_vocabulary():
    d, dd = DIRS[:2], np.full((2, 3, 2), 0.01)
    with pytest.raises(ValueError, match="`max_anisotropy` does not apply to filter='trilinear'"):
        jaxtex.sample_latlong(LL, d, d_direction=dd, filter="trilinear", max_anisotropy=4)
    with pytest.raises(ValueError, match="`lod_bias` does not apply to filter='bilinear'"):
        jaxtex.sample_spheremap(SPHERE_MAP, d, lod_bias=0.5)
    with pytest.raises(ValueError, match="`lod_bias` does not apply to filter='nearest'"):
        jaxtex.sample_cube(FACES, d, filter="nearest", lod_bias=0.5)
    with pytest.raises(ValueError, match="not supported here"):
        jaxtex.sample_cube(FACES, d, d_direction=dd, filter=jaxtex.EWA())
    with pytest.raises(ValueError, match="'nearest', 'bilinear', 'trilinear'"):
        jaxtex.sample_cube(FACES, d, d_direction=dd, filter="ewa")
    np.testing.assert_allclose(
        jaxtex.sample_cube(FACES, d, d_direction=dd, filter=jaxtex.Trilinear(lod_bias=0.3, measure="pbrt")),
        jaxtex.sample_cube(FACES, d, d_direction=dd, filter="trilinear", lod_bias=0.3, measure="pbrt"),
        rtol=0, atol=1e-13,
    )  # fmt: skip
