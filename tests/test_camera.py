"""The pinhole camera: `PinholeCamera`, `PinholeCamera.look_at`, `ray`, `project`.

Oracles: the projection matrix K [Rᵀ | −Rᵀc] written out in numpy (Hartley &
Zisserman eq. 6.8 with OpenCV's axes), the round trip project(ray point) =
pixel, and the geometry of `look_at` (principal point, field of view, which
way is right and up). Images are 6 × 9 (H ≠ W). Every jitted function is
jitted once here.
"""

import math

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import (
    assert_dtype,
    assert_eager_matches_jit,
    assert_grads_match_fd,
    assert_raises_wrong_shape,
    assert_vmap_matches_loop,
    numerical_grad,
)
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import jaxtex

HEIGHT, WIDTH = 6, 9
N = 16

look_at = jax.jit(jaxtex.PinholeCamera.look_at, static_argnums=2, static_argnames=("fov_y",))
ray = jax.jit(lambda camera, pixel: camera.ray(pixel))
project = jax.jit(lambda camera, point: camera.project(point))
rays = jax.jit(jax.vmap(lambda camera, pixel: camera.ray(pixel), in_axes=(None, 0)))
projects = jax.jit(jax.vmap(lambda camera, point: camera.project(point), in_axes=(None, 0)))

EYE = np.array([1.0, -6.0, 2.0])
TARGET = np.array([0.5, 0.3, 0.4])
CAMERA = look_at(EYE, TARGET, (HEIGHT, WIDTH), fov_y=50.0)


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle(a, b):
    return math.atan2(np.linalg.norm(np.cross(a, b)), a @ b)


# --- look_at: principal point, axes, field of view --------------------------------


def test_look_at_principal_point_is_the_image_centre():
    np.testing.assert_allclose(CAMERA.principal, [(WIDTH - 1) / 2, (HEIGHT - 1) / 2], rtol=0, atol=0)
    origin, direction = ray(CAMERA, CAMERA.principal)
    np.testing.assert_allclose(origin, EYE, atol=1e-15)
    np.testing.assert_allclose(direction, unit(TARGET - EYE), atol=1e-15)
    pixel, front = project(CAMERA, TARGET)
    assert bool(front)
    np.testing.assert_allclose(pixel, CAMERA.principal, atol=1e-12)


def test_look_at_has_opencv_axes_and_world_up_appears_up():
    """Camera x = right, y = down, z = forward; a right-handed rotation; world up is image up."""
    rotation = np.asarray(CAMERA.world_from_camera[:, :3])
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(rotation), 1.0, atol=1e-15)
    forward = unit(TARGET - EYE)
    up = np.array([0.0, 0.0, 1.0])
    right = unit(np.cross(forward, up))  # a viewer facing `forward`, head along `up`, has this on the right
    np.testing.assert_allclose(rotation[:, 2], forward, atol=1e-15)
    np.testing.assert_allclose(rotation[:, 0], right, atol=1e-15)
    assert rotation[:, 1] @ up < 0, "camera y must point down"
    points = TARGET + np.array([right, -right, up, -up])
    (px_right, px_left, px_up, px_down), front = projects(CAMERA, points)
    assert np.all(front)
    cx, cy = CAMERA.principal
    assert px_right[0] > cx > px_left[0], "world right must be image right (larger x)"
    assert px_up[1] < cy < px_down[1], "world up must be image up (smaller y, rows grow downward)"
    np.testing.assert_allclose([px_up[0], px_down[0]], cx, atol=1e-12)  # up ⟂ right: straight up
    # A camera looking straight down the world y axis has no roll: right is world +x.
    np.testing.assert_allclose(LEVEL.world_from_camera[:, :3], [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-15)


def test_look_at_field_of_view_spans_the_outer_edges():
    """The rays through the top and bottom outer edges (y = −½, H − ½) are fov_y apart."""
    fov = 50.0
    cx, cy = CAMERA.principal
    _, top = ray(CAMERA, np.array([cx, -0.5]))
    _, bottom = ray(CAMERA, np.array([cx, HEIGHT - 0.5]))
    np.testing.assert_allclose(angle(top, bottom), math.radians(fov), rtol=1e-12)
    # Square pixels: the horizontal half-angle follows from the aspect ratio.
    _, left = ray(CAMERA, np.array([-0.5, cy]))
    _, right = ray(CAMERA, np.array([WIDTH - 0.5, cy]))
    half_x = math.atan(WIDTH / HEIGHT * math.tan(math.radians(fov / 2)))
    np.testing.assert_allclose(angle(left, right), 2 * half_x, rtol=1e-12)
    np.testing.assert_allclose(CAMERA.focal[0], CAMERA.focal[1], rtol=0)
    np.testing.assert_allclose(CAMERA.focal[1], (HEIGHT / 2) / math.tan(math.radians(fov / 2)), rtol=1e-15)


# --- Projection: the matrix, the round trip, behind the camera ------------------


@st.composite
def cameras(draw):
    """A general camera: fx ≠ fy, an off-centre principal point, any pose."""
    coords = st.floats(-5, 5)
    eye = np.array([draw(coords) for _ in range(3)])
    direction = unit(np.array([draw(st.floats(-1, 1)) for _ in range(3)]) + np.array([0.0, 0.0, 1e-3]))
    roll = draw(st.floats(-math.pi, math.pi))
    base = look_at(eye, eye + direction, (HEIGHT, WIDTH), up=unit(np.cross(direction, [0.3, -0.5, 0.8])))
    c, s = math.cos(roll), math.sin(roll)
    pose = np.asarray(base.world_from_camera).copy()
    pose[:, :3] = pose[:, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    focal = np.array([draw(st.floats(2, 50)), draw(st.floats(2, 50))])
    principal = np.array([draw(st.floats(-2, WIDTH + 2)), draw(st.floats(-2, HEIGHT + 2))])
    return jaxtex.PinholeCamera(focal, principal, pose)


@given(cameras(), arrays(np.float64, (N, 3), elements=st.floats(-20, 20)))
def test_project_matches_the_projection_matrix(camera, points):
    """pixel = dehomogenized K [Rᵀ | −Rᵀ c] (X, 1); front = camera depth > 0."""
    pose = np.asarray(camera.world_from_camera)
    rotation, centre = pose[:, :3], pose[:, 3]
    k = np.array(
        [[camera.focal[0], 0, camera.principal[0]], [0, camera.focal[1], camera.principal[1]], [0, 0, 1]]
    )
    matrix = k @ np.concatenate([rotation.T, -rotation.T @ centre[:, None]], axis=1)
    points = points.copy()
    points[0] = centre + 7.0 * pose[:, 2]  # at least one point in front
    xyw = np.concatenate([points, np.ones((N, 1))], axis=1) @ matrix.T
    in_front = xyw[:, 2] > 1e-6 * np.linalg.norm(points - centre, axis=1)
    pixel, front = projects(camera, points)
    np.testing.assert_array_equal(np.asarray(front)[in_front], True)
    np.testing.assert_array_equal(np.asarray(front)[xyw[:, 2] < 0], False)
    expected = xyw[in_front, :2] / xyw[in_front, 2:]
    scale = np.max(np.abs(expected))
    np.testing.assert_allclose(np.asarray(pixel)[in_front], expected, rtol=1e-9, atol=1e-9 * scale)
    assert np.all(np.isfinite(pixel))


@given(
    cameras(),
    arrays(np.float64, (N, 2), elements=st.floats(-50, 50)),
    arrays(np.float64, N, elements=st.floats(0.05, 100)),
)
def test_project_of_ray_point_round_trips(camera, offsets, depth):
    """project(origin + t·direction) = pixel and front, for pixels in and well outside the image."""
    pixel = offsets + np.array([WIDTH / 2, HEIGHT / 2])
    origin, direction = rays(camera, pixel)
    np.testing.assert_allclose(np.linalg.norm(direction, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(origin, np.broadcast_to(camera.center, (N, 3)), atol=0)
    back, front = projects(camera, origin + depth[:, None] * direction)
    assert np.all(front)
    np.testing.assert_allclose(back, pixel, atol=1e-8)


LEVEL = look_at(
    np.zeros(3), np.array([0.0, 1.0, 0.0]), (HEIGHT, WIDTH)
)  # an axis-aligned pose, exact in floats


def test_point_behind_or_beside_the_camera_is_not_in_front_and_finite():
    behind = EYE - 3.0 * (TARGET - EYE)
    pixel, front = projects(CAMERA, np.stack([behind] + [TARGET] * (N - 1)))
    assert not bool(front[0]) and bool(front[1])
    assert np.all(np.isfinite(pixel))
    # Depth exactly 0 (on the camera's x axis, beside the pinhole) and the centre itself.
    beside = np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, -1.0, 3.0]] + [[0.0, 1.0, 0.0]] * (N - 3))
    pixel, front = projects(LEVEL, beside)
    np.testing.assert_array_equal(front[:4], [False, False, False, True])
    assert np.all(np.isfinite(pixel))


GRAD_PROJECT = jax.jit(jax.grad(lambda camera, point: jnp.sum(camera.project(point)[0]), argnums=(0, 1)))
GRAD_RAY = jax.jit(
    jax.grad(lambda camera, pixel: jnp.sum(camera.ray(pixel)[1] * np.array([0.3, -0.5, 0.8])), argnums=(0, 1))
)


def all_finite(tree):
    return all(bool(np.all(np.isfinite(np.asarray(x)))) for x in jax.tree_util.tree_leaves(tree))


def test_gradients_finite_behind_at_zero_depth_and_at_the_centre():
    for camera, point in [
        (CAMERA, EYE - (TARGET - EYE)),
        (CAMERA, EYE),
        (CAMERA, TARGET),
        (LEVEL, np.array([2.0, 0, 0])),
    ]:
        assert all_finite(GRAD_PROJECT(camera, point)), point
    for pixel in (np.zeros(2), np.array([1e6, -1e6]), CAMERA.principal):
        assert all_finite(GRAD_RAY(CAMERA, pixel))
    # Behind the camera the pixel is a fallback, constant: its gradient is zero.
    grads = GRAD_PROJECT(CAMERA, EYE - (TARGET - EYE))
    assert float(np.max(np.abs(grads[1]))) == 0.0


@pytest.mark.parametrize("which", ["project_point", "project_camera", "ray_pixel", "ray_camera", "look_at"])
def test_gradients_match_finite_differences(which):
    point = TARGET + np.array([0.4, -0.3, 0.7])
    pixel = np.array([1.3, 4.2])
    weights = np.array([0.3, -0.5, 0.8])

    def camera_from(x):
        return jaxtex.PinholeCamera(x[:2], x[2:4], x[4:].reshape(3, 4))

    x_camera = np.concatenate([CAMERA.focal, CAMERA.principal, np.asarray(CAMERA.world_from_camera).ravel()])
    f, x = {
        "project_point": (lambda p: CAMERA.project(p)[0] @ weights[:2], point),
        "project_camera": (lambda x: camera_from(x).project(point)[0] @ weights[:2], x_camera),
        "ray_pixel": (lambda q: CAMERA.ray(q)[1] @ weights, pixel),
        "ray_camera": (lambda x: camera_from(x).ray(pixel)[1] @ weights, x_camera),
        "look_at": (
            lambda e: (
                jaxtex.PinholeCamera.look_at(e[:3], e[3:], (HEIGHT, WIDTH)).project(point)[0] @ weights[:2]
            ),
            np.concatenate([EYE, TARGET]),
        ),
    }[which]
    value_and_grad = jax.jit(jax.value_and_grad(f))  # one compilation for the values and the gradient
    auto = np.asarray(value_and_grad(x)[1])
    assert np.all(np.isfinite(auto))
    np.testing.assert_allclose(auto, numerical_grad(lambda x: value_and_grad(x)[0], x), rtol=1e-6, atol=1e-8)


# --- Eager vs jit, vmap vs loop, dtypes, bad input --------------------------------


def everything(eye, target, pixel, point):
    camera = jaxtex.PinholeCamera.look_at(eye, target, (HEIGHT, WIDTH))
    return camera, camera.ray(pixel), camera.project(point)


EVERYTHING = jax.jit(everything)
PIXELS = np.array([[0.0, 0.0], [8.0, 5.0], [3.3, 1.7], [-20.0, 40.0]])
POINTS = np.array([[0.5, 0.3, 0.4], [2.0, 1.0, -1.0], [1.0, -8.0, 2.0], [1.0, -6.0, 3.0]])


def test_eager_matches_jit():
    assert_eager_matches_jit(EVERYTHING, EYE, TARGET, PIXELS[2], POINTS[1], rtol=1e-12, atol=1e-12)


def test_vmap_matches_loop():
    eyes = EYE + np.arange(4)[:, None] * np.array([0.1, -0.2, 0.3])
    targets = np.broadcast_to(TARGET, (4, 3))
    assert_vmap_matches_loop(EVERYTHING, eyes, targets, PIXELS, POINTS, rtol=1e-12, atol=1e-12)


def test_float32_in_float32_out():
    """Regression (bug: look_at's up promoted the pose): the default `up` was a
    float64 tuple under x64, so a camera looked at from float32 points was float64."""
    f32 = np.float32
    inputs = (a.astype(f32) for a in (EYE, TARGET, PIXELS[2], POINTS[1]))
    camera, (origin, direction), (pixel, front) = EVERYTHING(*inputs)
    assert_dtype((camera, origin, direction, pixel), np.float32)
    assert front.dtype == bool
    # An explicitly float32 camera too, and float32 stays accurate to float32 rounding.
    camera64, _, (pixel64, _) = EVERYTHING(EYE, TARGET, PIXELS[2], POINTS[1])
    np.testing.assert_allclose(pixel, pixel64, rtol=1e-5)
    fields = (camera64.focal, camera64.principal, camera64.world_from_camera)
    explicit = jaxtex.PinholeCamera(*(np.asarray(a, f32) for a in fields))
    assert_dtype(
        (ray(explicit, PIXELS[2].astype(f32)), project(explicit, POINTS[1].astype(f32))[0]), np.float32
    )


@pytest.mark.parametrize(
    "call, name, expected, actual",
    [
        (lambda: jaxtex.PinholeCamera(np.ones(3), np.ones(2), np.eye(3, 4)), "focal", "(2,)", "(3,)"),
        (
            lambda: jaxtex.PinholeCamera(np.ones(2), np.ones((2, 1)), np.eye(3, 4)),
            "principal",
            "(2,)",
            "(2, 1)",
        ),
        (
            lambda: jaxtex.PinholeCamera(np.ones(2), np.ones(2), np.eye(3)),
            "world_from_camera",
            "(3, 4)",
            "(3, 3)",
        ),
        (lambda: CAMERA.ray(np.ones(3)), "pixel", "(2,)", "(3,)"),
        (lambda: CAMERA.project(np.ones(2)), "point", "(3,)", "(2,)"),
        (lambda: CAMERA.project(np.ones((4, 3))), "point", "(3,)", "(4, 3)"),
    ],
)
def test_wrong_shapes_raise_naming_expected_and_actual(call, name, expected, actual):
    assert_raises_wrong_shape(call, name, expected, actual)


def test_look_at_refuses_a_view_along_up():
    # Regression: looking along `up` used to give a camera with a zero x axis, silently.
    # Eagerly (concrete values) it is a ValueError raised at the caller, with the values.
    with pytest.raises(ValueError, match=r"not parallel to the view direction; got eye=\[0\.0, 0\.0, 5\.0\]"):
        jaxtex.PinholeCamera.look_at([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], (4, 6))
    with pytest.raises(ValueError, match=r"target=\[1\.0, 2\.0, 3\.0\]"):
        jaxtex.PinholeCamera.look_at([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], (4, 6))
    # Under a trace the values are known only at run time: equinox's run-time check.
    with pytest.raises(Exception, match="not parallel to the view direction") as error:
        look = jax.jit(lambda e: jaxtex.PinholeCamera.look_at(e, [0.0, 0.0, 0.0], (4, 6)).world_from_camera)
        look(jnp.array([0.0, 0.0, 5.0]))
    assert not isinstance(error.value, ValueError)  # the run-time tier, not the trace-time one
    # A tilted view with the same up is fine.
    camera = jaxtex.PinholeCamera.look_at([0.0, -1.0, 5.0], [0.0, 0.0, 0.0], (4, 6))
    assert bool(jnp.all(jnp.isfinite(camera.world_from_camera)))


def test_center_is_the_pose_translation_and_centre_is_its_deprecated_alias():
    # `center` is the spelling of `Sphere.center` and `Cylinder.center`; the
    # old `centre` still works for one release, with a DeprecationWarning.
    camera = jaxtex.PinholeCamera(np.ones(2), np.ones(2), np.array(CAMERA.world_from_camera))
    np.testing.assert_array_equal(camera.center, np.asarray(camera.world_from_camera)[:, 3])
    with pytest.warns(DeprecationWarning, match=r"PinholeCamera\.centre.*PinholeCamera\.center"):
        old = camera.centre
    np.testing.assert_array_equal(old, camera.center)


# --- K, OpenCV's pose and Rodrigues, a plane's homography ------------------------

WORLD_POINTS = np.random.default_rng(3).normal(size=(N, 3)) + np.array([0.5, 0.3, 0.4])


def test_k_and_camera_from_world_project_as_cv2_project_points():
    K = np.asarray(CAMERA.K)
    np.testing.assert_array_equal(K, [[CAMERA.focal[0], 0, CAMERA.principal[0]],
                                      [0, CAMERA.focal[1], CAMERA.principal[1]], [0, 0, 1]])  # fmt: skip
    pose = np.asarray(CAMERA.camera_from_world())
    rvec, _ = cv2.Rodrigues(pose[:, :3])
    expected, _ = cv2.projectPoints(WORLD_POINTS, rvec, pose[:, 3], K, None)
    np.testing.assert_allclose(projects(CAMERA, WORLD_POINTS)[0], expected[:, 0], rtol=0, atol=1e-9)
    # 4 × 4: the same rows over (0, 0, 0, 1), and the inverse of world_from_camera.
    square = np.asarray(CAMERA.camera_from_world(homogeneous=True))
    np.testing.assert_array_equal(square[:3], pose)
    world_from_camera = np.vstack([np.asarray(CAMERA.world_from_camera), [0, 0, 0, 1]])
    np.testing.assert_allclose(square @ world_from_camera, np.eye(4), atol=1e-12)


def test_from_opencv_is_cv2s_rodrigues_and_projection():
    rng = np.random.default_rng(4)
    K = np.array([[300.0, 0, 160.2], [0, 310.0, 119.7], [0, 0, 1]])
    tvec = np.array([0.1, -0.2, 6.0])
    near_pi = np.array([math.pi - 1e-3, 0, 0])
    for rvec in (rng.normal(size=3), 1e-9 * rng.normal(size=3), np.zeros(3), near_pi):
        # OpenCV's (3, 1) shapes.
        camera = jaxtex.PinholeCamera.from_opencv(K, rvec.reshape(3, 1), tvec.reshape(3, 1))
        R, _ = cv2.Rodrigues(rvec)
        np.testing.assert_allclose(camera.camera_from_world()[:, :3], R, atol=1e-12)
        expected, _ = cv2.projectPoints(WORLD_POINTS, rvec, tvec, K, None)
        np.testing.assert_allclose(projects(camera, WORLD_POINTS)[0], expected[:, 0], rtol=0, atol=1e-8)
        np.testing.assert_allclose(camera.K, K, atol=0)
    # float32 in, float32 out, under x64.
    f32 = np.float32
    camera = jaxtex.PinholeCamera.from_opencv(K.astype(f32), np.ones(3, f32), np.ones(3, f32))
    assert_dtype((camera, camera.K, camera.camera_from_world(homogeneous=True)), np.float32)
    # from_pose is the same camera from (K, R, t); a round trip through camera_from_world.
    pose = CAMERA.camera_from_world()
    again = jaxtex.PinholeCamera.from_pose(CAMERA.K, pose[:, :3], pose[:, 3])
    np.testing.assert_allclose(again.world_from_camera, CAMERA.world_from_camera, atol=1e-12)


def test_from_opencv_eager_jit_vmap_and_gradients():
    K = np.array([[300.0, 0, 160.0], [0, 300.0, 120.0], [0, 0, 1]])

    def pixels(rvec, tvec):
        camera = jaxtex.PinholeCamera.from_opencv(K, rvec, tvec)
        return jax.vmap(lambda p: camera.project(p)[0])(jnp.asarray(WORLD_POINTS[:4]))

    rvec, tvec = np.array([0.2, -0.1, 0.3]), np.array([0.1, 0.2, 7.0])
    jitted = jax.jit(pixels)  # one program for the jit, vmap and loop runs
    assert_eager_matches_jit(jitted, rvec, tvec, rtol=1e-12, atol=1e-9)
    rvecs, tvecs = np.stack([rvec, 0 * rvec]), np.stack([tvec, tvec])
    assert_vmap_matches_loop(jitted, rvecs, tvecs, rtol=1e-12, atol=1e-9)
    weights = np.random.default_rng(5).normal(size=(4, 2))

    def loss(r, t):
        return jnp.sum(pixels(r, t) * weights)

    grad = jax.jit(jax.grad(loss, argnums=(0, 1)))
    assert_grads_match_fd(jax.jit(loss), rvec, tvec, grad=grad, rtol=1e-5, atol=1e-6)
    # At rvec = 0, Rodrigues' Taylor branch.
    assert_grads_match_fd(jax.jit(loss), np.zeros(3), tvec, grad=grad, rtol=1e-5, atol=1e-6)


def test_from_pose_refuses_skew_and_bad_shapes():
    with pytest.raises(ValueError, match=r"no skew"):
        jaxtex.PinholeCamera.from_pose([[300.0, 1.0, 160], [0, 300, 120], [0, 0, 1]], np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"`rvec` must have shape \(3,\)"):
        jaxtex.PinholeCamera.from_opencv(np.eye(3), np.zeros(4), np.zeros(3))
    bad_k = lambda: jaxtex.PinholeCamera.from_pose(np.eye(2), np.eye(3), np.zeros(3))  # noqa: E731
    assert_raises_wrong_shape(bad_k, "K", "(3, 3)", "(2, 2)")


def test_plane_homography_is_the_projection_of_the_plane():
    plane = jaxtex.Plane(jnp.array([-1.0, 0.5, 0.0]), jnp.array([2.0, 0.0, 0.3]), jnp.array([0.0, 0.4, 1.5]))
    uv = np.random.default_rng(6).uniform(0, 1, size=(N, 2))
    H = jaxtex.plane_homography(CAMERA, plane)
    points = jax.vmap(plane.point)(jnp.asarray(uv))
    expected, front = projects(CAMERA, points)
    mapped, valid = jaxtex.apply_homography(H, uv, return_valid=True)
    np.testing.assert_allclose(mapped, expected, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(valid, front)  # oriented: w is the depth
    # With a texture shape: texel pixels (x, y) ↦ uv ((x + ½)/w, (y + ½)/h) first.
    texels = jaxtex.uv_to_pixel(uv, (5, 7))
    H_texel = jaxtex.plane_homography(CAMERA, plane, texture_shape=(5, 7))
    np.testing.assert_allclose(jaxtex.apply_homography(H_texel, texels), expected, rtol=0, atol=1e-9)
    # A warp of the texture through it is the render of the plane (the oracle of test_render_oracles).
    assert_eager_matches_jit(lambda c: jaxtex.plane_homography(c, plane), CAMERA, rtol=1e-12, atol=1e-12)
    def loss(origin):
        return jnp.sum(jaxtex.plane_homography(CAMERA, jaxtex.Plane(origin, plane.u_axis, plane.v_axis)))

    grad = jax.jit(jax.grad(loss, argnums=(0,)))
    assert_grads_match_fd(jax.jit(loss), np.asarray(plane.origin), grad=grad, rtol=1e-6, atol=1e-6)
    # A batch of planes (vmap) is the loop over them.
    origins = np.asarray(plane.origin) + np.arange(3)[:, None] * np.array([0.1, -0.2, 0.05])
    assert_vmap_matches_loop(
        jax.jit(lambda o: jaxtex.plane_homography(CAMERA, jaxtex.Plane(o, plane.u_axis, plane.v_axis))),
        origins,
        rtol=1e-12,
        atol=1e-12,
    )
    with pytest.raises(TypeError, match=r"`plane` must be a jaxtex\.Plane"):
        jaxtex.plane_homography(CAMERA, jaxtex.Sphere(jnp.zeros(3), 1.0))
