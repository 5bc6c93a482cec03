"""`render` against independent computations, pixel for pixel.

Each scene is rendered by `jaxtex.render` and computed a second way that
shares no code with the renderer's ray casting: a textured plane is the
projective warp of its texture (`jaxtex.warp_backward` through a homography
built here from the camera and the plane), a mirror sphere in a lat-long
environment and a Phong-lit sphere are traced by the small numpy ray tracer
below. Images are small (24 × 32) and float64, so each program compiles in
seconds and agreement is to 1e-9.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import jaxtex

SHAPE = (24, 32)  # (height, width)
FOCAL = np.array([40.0, 38.0])
PRINCIPAL = np.array([15.2, 11.7])


def rotation(axis, angle):
    """Rodrigues' rotation about a unit `axis` by `angle` radians (numpy)."""
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def camera(world_from_camera_rotation, centre):
    pose = np.concatenate([world_from_camera_rotation, np.asarray(centre, np.float64)[:, None]], axis=1)
    return jaxtex.PinholeCamera(jnp.asarray(FOCAL), jnp.asarray(PRINCIPAL), jnp.asarray(pose))


# Camera axes in world coordinates for a view along +y with z up: x right, y (image down) = −z.
LOOK_ALONG_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

render = eqx.filter_jit(jaxtex.render)


# --- A numpy ray tracer ---------------------------------------------------------------


def pixel_rays(rotation_, shape):
    """Unit world directions of the rays through every pixel centre (x, y) = (column, row): (H, W, 3)."""
    height, width = shape
    ys, xs = np.meshgrid(
        np.arange(height, dtype=np.float64), np.arange(width, dtype=np.float64), indexing="ij"
    )
    d_camera = np.stack(
        [(xs - PRINCIPAL[0]) / FOCAL[0], (ys - PRINCIPAL[1]) / FOCAL[1], np.ones_like(xs)], -1
    )
    d = d_camera @ rotation_.T
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def hit_sphere(origin, d, center, radius):
    """Nearest t > 0 of |origin + t d − center| = radius for unit d, whether it hit, and how far from grazing.

    t = −b − √(b² − c) with b = (o − center)·d, c = |o − center|² − r² (the
    camera is outside the sphere, so the near root is the visible one).
    """
    oc = np.asarray(origin) - np.asarray(center)
    b = d @ oc
    disc = b * b - (oc @ oc - radius**2)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    return t, (disc >= 0) & (t > 0), np.abs(disc)


def latlong_uv(d):
    """`jaxtex.latlong_uv`'s documented formula.

    u = 1 − φ/2π, φ = atan2(y, x) ∈ [0, 2π) (a panorama seen from inside);  v = θ/π, θ = atan2(√(x² + y²), z).
    """
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    phi = np.mod(np.arctan2(y, x), 2 * np.pi)
    theta = np.arctan2(np.hypot(x, y), z)
    return np.stack([1 - phi / (2 * np.pi), theta / np.pi], -1)


def bilinear_latlong(env, uv):
    """Bilinear lookup at uv: x = u·W − ½, y = v·H − ½; columns repeat, rows clamp to the edge."""
    height, width, _ = env.shape
    x, y = uv[..., 0] * width - 0.5, uv[..., 1] * height - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    c0, c1 = np.mod(x0, width).astype(int), np.mod(x0 + 1, width).astype(int)
    r0, r1 = np.clip(y0, 0, height - 1).astype(int), np.clip(y0 + 1, 0, height - 1).astype(int)
    top = (1 - fx) * env[r0, c0] + fx * env[r0, c1]
    bottom = (1 - fx) * env[r1, c0] + fx * env[r1, c1]
    return (1 - fy) * top + fy * bottom


# --- (a) A textured plane is a homography warp of its texture --------------------------

TEXTURE = np.random.default_rng(0).random((12, 16, 3))
PLANE_ORIGIN = np.array([-0.9, 0.4, -0.6])
PLANE_U = np.array([1.7, 0.3, 0.2])  # uv (1, 0) at origin + U
PLANE_V = np.array([-0.2, 0.4, 1.3])
PLANE_CAMERA_ROTATION = rotation([0.3, 0.1, 1.0], 0.35) @ LOOK_ALONG_Y
PLANE_CAMERA_CENTRE = np.array([0.1, -3.0, 0.2])


def pixel_from_texel():
    """The homography from texture pixels (x, y) to image pixels, from the camera and the plane.

    texel (x, y) → uv = ((x + ½)/W, (y + ½)/H) → world o + u U + v V →
    camera Rᵀ (P − c) → pixel K (·): so H = K Rᵀ [U | V | o − c] · A, A the
    texel → uv affine map, K = [[f_x, 0, c_x], [0, f_y, c_y], [0, 0, 1]].
    """
    height, width, _ = TEXTURE.shape
    uv_from_texel = np.array([[1 / width, 0, 0.5 / width], [0, 1 / height, 0.5 / height], [0, 0, 1]])
    camera_from_uv = PLANE_CAMERA_ROTATION.T @ np.stack(
        [PLANE_U, PLANE_V, PLANE_ORIGIN - PLANE_CAMERA_CENTRE], 1
    )
    k = np.array([[FOCAL[0], 0, PRINCIPAL[0]], [0, FOCAL[1], PRINCIPAL[1]], [0, 0, 1]])
    return k @ camera_from_uv @ uv_from_texel


@pytest.mark.parametrize("filter", ["bilinear", "trilinear"])
def test_textured_plane_equals_the_warp_of_its_texture(filter):
    plane = jaxtex.Plane(jnp.asarray(PLANE_ORIGIN), jnp.asarray(PLANE_U), jnp.asarray(PLANE_V))
    material = jaxtex.Material(texture=jnp.asarray(TEXTURE), filter=filter, wrap="repeat")
    scene = jaxtex.Scene(
        camera(PLANE_CAMERA_ROTATION, PLANE_CAMERA_CENTRE), (jaxtex.SceneObject(plane, material),)
    )
    image = np.asarray(render(scene, SHAPE))

    homography = pixel_from_texel()
    warped = np.asarray(
        jaxtex.warp_backward(
            jnp.asarray(TEXTURE), jnp.asarray(homography), SHAPE, filter=filter, wrap="repeat"
        )
    )
    # The plane fills the view (every ray hits it in front of the camera) and
    # the texture repeats, so every pixel is an interior pixel of the plane.
    corners = np.array(
        [[0, 0, 1], [SHAPE[1] - 1, 0, 1], [0, SHAPE[0] - 1, 1], [SHAPE[1] - 1, SHAPE[0] - 1, 1]]
    )
    preimages = np.linalg.inv(homography) @ corners.T
    assert np.all(preimages[2] > 0)
    # The texture's centre is in view, and so is texture space beyond its
    # square (the repeat is exercised).
    centre = homography @ [TEXTURE.shape[1] / 2, TEXTURE.shape[0] / 2, 1]
    assert 0 < centre[0] / centre[2] < SHAPE[1] - 1 and 0 < centre[1] / centre[2] < SHAPE[0] - 1
    texel = preimages[:2] / preimages[2]
    assert texel[0].min() < 0 and texel[1].max() > TEXTURE.shape[0]
    assert image.shape == (*SHAPE, 3) and image.std() > 0.05
    np.testing.assert_allclose(image, warped, rtol=0, atol=1e-9)


# --- (b) A mirror sphere in a lat-long environment --------------------------------------

ENVIRONMENT = np.random.default_rng(1).random((8, 16, 3))
SPHERE_CENTER = np.array([0.15, 0.0, 0.1])
SPHERE_RADIUS = 1.0
SPHERE_CAMERA_ROTATION = rotation([0.0, 0.0, 1.0], 0.2) @ rotation([1.0, 0.0, 0.0], 0.15) @ LOOK_ALONG_Y
SPHERE_CAMERA_CENTRE = np.array([0.8, -3.6, 0.7])


def sphere_scene(material, **scene):
    sphere = jaxtex.Sphere(jnp.asarray(SPHERE_CENTER), SPHERE_RADIUS)
    cam = camera(SPHERE_CAMERA_ROTATION, SPHERE_CAMERA_CENTRE)
    return jaxtex.Scene(cam, (jaxtex.SceneObject(sphere, material),), **scene)


@pytest.mark.parametrize(
    "colour, reflectivity", [((1.0, 1.0, 1.0), 1.0), ((0.2, 0.5, 0.9), 0.3)], ids=["mirror", "tinted"]
)
def test_mirror_sphere_matches_a_numpy_ray_tracer(colour, reflectivity):
    material = jaxtex.Material(colour=jnp.asarray(colour), reflectivity=jnp.asarray(reflectivity))
    scene = sphere_scene(material, environment=jnp.asarray(ENVIRONMENT))
    image = np.asarray(render(scene, SHAPE))

    d = pixel_rays(SPHERE_CAMERA_ROTATION, SHAPE)
    t, hit, margin = hit_sphere(SPHERE_CAMERA_CENTRE, d, SPHERE_CENTER, SPHERE_RADIUS)
    normal = (SPHERE_CAMERA_CENTRE + t[..., None] * d - SPHERE_CENTER) / SPHERE_RADIUS
    mirrored = d - 2 * np.sum(d * normal, -1, keepdims=True) * normal  # r = d − 2 (d·n) n
    # The documented formula is what jaxtex.latlong_uv computes today.
    np.testing.assert_allclose(
        np.asarray(jaxtex.latlong_uv(jnp.asarray(mirrored))), latlong_uv(mirrored), atol=1e-12
    )
    sphere_colour = np.asarray(colour) + reflectivity * (
        bilinear_latlong(ENVIRONMENT, latlong_uv(mirrored)) - colour
    )
    expected = np.where(hit[..., None], sphere_colour, bilinear_latlong(ENVIRONMENT, latlong_uv(d)))

    assert 100 < hit.sum() < hit.size - 100  # sphere and background both in view
    interior = margin > 1e-3  # rays that graze the silhouette could go either way
    assert interior.mean() > 0.95
    np.testing.assert_allclose(image[interior], expected[interior], rtol=0, atol=1e-9)


# --- (c) A Phong-lit sphere under a point light and a directional light -----------------


def test_phong_sphere_matches_the_formula():
    k_d, k_s, k_a, shininess = np.array([0.8, 0.5, 0.3]), np.array([0.4, 0.4, 0.6]), 0.5, 12.0
    ambient, background = np.array([0.1, 0.2, 0.15]), np.array([0.05, 0.1, 0.2])
    point_position, point_intensity = np.array([2.5, -3.0, 2.0]), np.array([0.9, 0.8, 0.7])
    towards_sun, sun_intensity = np.array([-0.6, -0.3, 0.74]), np.array([0.3, 0.35, 0.4])
    material = jaxtex.Material(
        colour=jnp.asarray(k_d), specular=jnp.asarray(k_s), shininess=shininess, k_a=k_a
    )
    lights = (
        jaxtex.PointLight(jnp.asarray(point_position), jnp.asarray(point_intensity)),
        jaxtex.DirectionalLight(jnp.asarray(towards_sun), jnp.asarray(sun_intensity)),
    )
    scene = sphere_scene(
        material, lights=lights, ambient=jnp.asarray(ambient), background=jnp.asarray(background)
    )
    image = np.asarray(render(scene, SHAPE))

    # I = k_a k_d I_a + Σ_i I_i (k_d max(N·L_i, 0) + k_s max(V·R_i, 0)^n [N·L_i > 0]),
    # R_i = 2 (N·L_i) N − L_i, V = −d: Phong (1975), the ambient reflectance
    # k_a scaling the (here untextured) diffuse colour, as `Material` says.
    d = pixel_rays(SPHERE_CAMERA_ROTATION, SHAPE)
    t, hit, margin = hit_sphere(SPHERE_CAMERA_CENTRE, d, SPHERE_CENTER, SPHERE_RADIUS)
    point = SPHERE_CAMERA_CENTRE + t[..., None] * d
    n = (point - SPHERE_CENTER) / SPHERE_RADIUS
    shaded = k_a * k_d * ambient
    for to_light, intensity in ((point_position - point, point_intensity), (towards_sun, sun_intensity)):
        unit = to_light / np.linalg.norm(to_light, axis=-1, keepdims=True)
        n_dot_l = np.sum(n * unit, -1, keepdims=True)
        r = 2 * n_dot_l * n - unit
        v_dot_r = np.sum(-d * r, -1, keepdims=True)
        highlight = np.where((n_dot_l > 0) & (v_dot_r > 0), np.maximum(v_dot_r, 0) ** shininess, 0.0)
        shaded = shaded + intensity * (k_d * np.maximum(n_dot_l, 0) + k_s * highlight)
    expected = np.where(hit[..., None], shaded, background)

    lit = hit & (np.sum(n * (point_position - point), -1) > 0)
    assert lit.sum() > 50 and (hit & ~lit).sum() > 0  # lit and unlit sides both seen
    interior = margin > 1e-3
    np.testing.assert_allclose(image[interior], expected[interior], rtol=0, atol=1e-9)
