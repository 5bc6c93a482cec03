"""A pinhole camera in OpenCV's convention: x right, y down, looking along +z.

Pixels follow the foundation's convention: pixel (row i, column j) is centred
at (x, y) = (j, i), so the principal point of a W×H image centred on the
optical axis is ((W − 1)/2, (H − 1)/2). The pose is named by its frames:
`world_from_camera = [R | c]` maps camera coordinates to world coordinates,
`p_world = R p_camera + c`, c the camera centre (`PinholeCamera.center`).
OpenCV's pose is the inverse, `camera_from_world = [R_cv | t]` with
R_cv = Rᵀ and t = −Rᵀ c (`PinholeCamera.camera_from_world`,
`PinholeCamera.from_pose`, `PinholeCamera.from_opencv`); the intrinsic matrix
`K` is OpenCV's, whose pixel centres are jaxtex's too.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Bool, Float

from ._checks import as_float_array, as_shaped, check_positive_int, check_shape, float_dtype
from ._deprecation import warn_renamed
from ._numerics import safe_divide, safe_normalize
from ._rotations import rotation_exp
from ._surfaces import Plane

LOOK_AT_MESSAGE = (
    "`PinholeCamera.look_at(eye, target, shape, up=...)` needs `target` ≠ `eye` and `up` "
    "not parallel to the view direction"
)


def _is_concrete(*arrays) -> bool:
    """True when no argument is a tracer: the values can be checked in Python, at the caller."""
    return not any(isinstance(a, jax.core.Tracer) for a in arrays)


def _check_look_at(eye, target, up, side):
    """A degenerate view refused: in Python when the values are known, else by `eqx.error_if`."""
    if _is_concrete(eye, target, up):
        if bool(np.all(np.asarray(side) == 0)):
            raise ValueError(
                f"{LOOK_AT_MESSAGE}; got eye={np.asarray(eye).tolist()}, "
                f"target={np.asarray(target).tolist()}, up={np.asarray(up).tolist()}."
            )
        return side
    return eqx.error_if(side, jnp.all(side == 0), LOOK_AT_MESSAGE + ".")


def _opencv_vector(name, x):
    """A `(3,)` vector from OpenCV's `(3, 1)` or a plain `(3,)`; an error naming `name` otherwise."""
    x = jnp.asarray(x)
    return as_shaped(name, x[:, 0] if x.shape == (3, 1) else x, (3,))


class PinholeCamera(eqx.Module):
    """A pinhole camera: intrinsics (focal lengths, principal point, in pixels) and pose.

    `project(p) = (f_x X/Z + c_x, f_y Y/Z + c_y)` for `(X, Y, Z)` the point in
    camera coordinates (Hartley & Zisserman, eq. 6.4, with OpenCV's axes).
    Differentiable in every field.
    """

    focal: Float[Array, "2"] = eqx.field(converter=as_float_array)
    principal: Float[Array, "2"] = eqx.field(converter=as_float_array)
    world_from_camera: Float[Array, "3 4"] = eqx.field(converter=as_float_array)

    def __check_init__(self):
        check_shape("focal", self.focal, (2,))
        check_shape("principal", self.principal, (2,))
        check_shape("world_from_camera", self.world_from_camera, (3, 4))

    @staticmethod
    def look_at(
        eye: Float[ArrayLike, "3"],
        target: Float[ArrayLike, "3"],
        shape: tuple[int, int],
        *,
        fov_y: float = 45.0,
        up: Float[ArrayLike, "3"] = (0.0, 0.0, 1.0),
    ) -> "PinholeCamera":
        """A camera at `eye` looking at `target`, for images of `shape = (height, width)`.

        The vertical field of view `fov_y` is in degrees and spans the image's
        outer edges: f_y = (H / 2) / tan(fov_y / 2); square pixels. World
        `up` appears upwards in the image (camera −y).

        A view along `up` or `target == eye` leaves the image's x axis
        undefined and is refused. Called on concrete values (eagerly) it is
        a `ValueError` raised here, at the caller, with the values. Under
        `jax.jit`/`vmap` the values are only known at run time: the check is
        then `equinox.error_if`, whose error names this method but whose
        traceback is the first call site that traced it. Set the environment
        variable `EQX_ON_ERROR=breakpoint` to stop in a debugger at the
        failing call, or `EQX_ON_ERROR=nan` to get a NaN camera instead
        (equinox's documented settings; the default is `raise`).
        """
        eye, target = as_float_array(eye), as_float_array(target)
        # `up` takes the dtype of eye and target: the default tuple is float64
        # under x64 and made float32 cameras float64 (bug: look_at's up promoted the pose).
        up = as_float_array(up).astype(jnp.result_type(eye, target))
        z = safe_normalize(target - eye)
        # A view along `up` (or eye == target) leaves the image's x axis
        # undefined: refuse it rather than return a camera with a zero axis.
        side = _check_look_at(eye, target, up, jnp.cross(z, up))
        x = safe_normalize(side)
        y = jnp.cross(z, x)
        height, width = shape
        f = (height / 2) / math.tan(math.radians(fov_y) / 2)
        pose = jnp.concatenate([jnp.stack([x, y, z], axis=1), eye[:, None]], axis=1)
        focal = jnp.array([f, f], eye.dtype)
        principal = jnp.array([(width - 1) / 2, (height - 1) / 2], eye.dtype)
        return PinholeCamera(focal, principal, pose)

    @staticmethod
    def from_pose(
        K: Float[ArrayLike, "3 3"],
        R: Float[ArrayLike, "3 3"],
        t: Float[ArrayLike, "3"],
    ) -> "PinholeCamera":
        """A camera from an intrinsic matrix and OpenCV's pose `camera_from_world = [R | t]`.

        `p_camera = R p_world + t`, so `world_from_camera = [Rᵀ | −Rᵀ t]`
        (the centre is c = −Rᵀ t); `K = [[f_x, 0, c_x], [0, f_y, c_y], [0, 0, 1]]`
        in pixels with pixel centres on the integers, OpenCV's `cameraMatrix`
        as it is (`cv2.projectPoints` and `project` then agree). K is divided
        by K[2, 2]; a skew K[0, 1] ≠ 0 has no field here and is refused when
        K is concrete (it is ignored under a trace).

        **Arguments:**
        - `K`: `(3, 3)` intrinsic matrix.
        - `R`: `(3, 3)` rotation, world to camera.
        - `t`: `(3,)` translation, world to camera.
        """
        K = as_shaped("K", K, (3, 3))
        R = as_shaped("R", R, (3, 3))
        t = as_shaped("t", t, (3,))
        dtype = float_dtype(K=K, R=R, t=t)
        K, R, t = K.astype(dtype), R.astype(dtype), t.astype(dtype)
        if _is_concrete(K):
            off = np.asarray(K)[[0, 1, 2, 2], [1, 0, 0, 1]]
            if np.any(off != 0) or np.asarray(K)[2, 2] == 0:
                raise ValueError(
                    "`PinholeCamera.from_pose(K, R, t)` needs K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] "
                    f"(no skew); got K = {np.asarray(K).tolist()}."
                )
        K = K / K[2, 2]
        pose = jnp.concatenate([R.T, (-R.T @ t)[:, None]], axis=1)
        return PinholeCamera(jnp.stack([K[0, 0], K[1, 1]]), K[:2, 2], pose)

    @staticmethod
    def from_opencv(
        K: Float[ArrayLike, "3 3"],
        rvec: Float[ArrayLike, "3"],
        tvec: Float[ArrayLike, "3"],
    ) -> "PinholeCamera":
        """A camera from OpenCV's `cameraMatrix, rvec, tvec` (`cv2.solvePnP`, `cv2.projectPoints`).

        R = exp([rvec]×) by Rodrigues' formula, R = I + (sin θ/θ) [r]× +
        ((1 − cos θ)/θ²) [r]×², θ = |r| (`cv2.Rodrigues`), then
        `from_pose(K, R, tvec)`. OpenCV's arrays of shape (3, 1) are accepted.
        Differentiable in all three, at rvec = 0 too.
        """
        rvec, tvec = _opencv_vector("rvec", rvec), _opencv_vector("tvec", tvec)
        dtype = float_dtype(K=as_float_array(K), rvec=rvec, tvec=tvec)
        return PinholeCamera.from_pose(K, rotation_exp(rvec.astype(dtype)), tvec)

    @property
    def K(self) -> Float[Array, "3 3"]:
        """The intrinsic matrix [[f_x, 0, c_x], [0, f_y, c_y], [0, 0, 1]] (OpenCV's `cameraMatrix`).

        In jaxtex's pixels (centres on the integers, as OpenCV's): `project(p)`
        is the perspective division of `K @ camera_from_world() @ [p, 1]`.
        """
        zero, one = jnp.zeros_like(self.focal[0]), jnp.ones_like(self.focal[0])
        return jnp.stack(
            [
                jnp.stack([self.focal[0], zero, self.principal[0]]),
                jnp.stack([zero, self.focal[1], self.principal[1]]),
                jnp.stack([zero, zero, one]),
            ]
        )

    def camera_from_world(self, *, homogeneous: bool = False) -> Float[Array, "3 4"] | Float[Array, "4 4"]:
        """OpenCV's pose `[R | t]` = `[Rᵀ | −Rᵀ c]`, the inverse of `world_from_camera = [R | c]`.

        `p_camera = R_cv p_world + t`; with `homogeneous=True` the 4 × 4 matrix
        with last row (0, 0, 0, 1). `cv2.Rodrigues(R_cv)` gives OpenCV's `rvec`.
        """
        R = self.world_from_camera[:, :3].T
        pose = jnp.concatenate([R, (-R @ self.center)[:, None]], axis=1)
        if not homogeneous:
            return pose
        last = jnp.zeros((1, 4), pose.dtype).at[0, 3].set(1)
        return jnp.concatenate([pose, last], axis=0)

    @property
    def center(self) -> Float[Array, "3"]:
        """The camera centre c in world coordinates: the last column of `world_from_camera`."""
        return self.world_from_camera[:, 3]

    @property
    def centre(self) -> Float[Array, "3"]:
        """Deprecated alias of `center` (the spelling of `Sphere.center`, `Cylinder.center`); warns."""
        warn_renamed("PinholeCamera.centre", "PinholeCamera.center")
        return self.center

    def ray(self, pixel: Float[ArrayLike, "2"]) -> tuple[Float[Array, "3"], Float[Array, "3"]]:
        """The ray through pixel `(x, y)`: `(origin, unit direction)` in world coordinates."""
        pixel = as_shaped("pixel", pixel, (2,))
        x = (pixel[0] - self.principal[0]) / self.focal[0]
        y = (pixel[1] - self.principal[1]) / self.focal[1]
        # R (x, y, 1) / |(x, y, 1)| (a rotation keeps the norm), entry by entry:
        # vmapped over an image, this stays one elementwise loop
        # (docs/performance.md, "Small products in the loop").
        R = self.world_from_camera
        scale = 1 / jnp.sqrt(x * x + y * y + 1)
        d = jnp.stack([(R[i, 0] * x + R[i, 1] * y + R[i, 2]) * scale for i in range(3)])
        return self.center, d

    def project(self, point: Float[ArrayLike, "3"]) -> tuple[Float[Array, "2"], Bool[Array, ""]]:
        """Pixel `(x, y)` of a world point, and whether it lies in front (Z > 0)."""
        point = as_shaped("point", point, (3,))
        p = self.world_from_camera[:, :3].T @ (point - self.center)
        front = p[2] > 0
        x = self.focal[0] * safe_divide(p[0], p[2], where=front) + self.principal[0]
        y = self.focal[1] * safe_divide(p[1], p[2], where=front) + self.principal[1]
        return jnp.stack([x, y]), front


def plane_homography(
    camera: PinholeCamera, plane: Plane, *, texture_shape: tuple[int, int] | None = None
) -> Float[Array, "3 3"]:
    """The homography from a `jaxtex.Plane`'s uv (or its texture's pixels) to the camera's pixels.

    A point of the plane, P(u, v) = o + u U + v V, projects to
    `K R_cv (P − c) = K R_cv [U | V | o − c] (u, v, 1)ᵀ` (Hartley & Zisserman,
    *Multiple View Geometry*, 2nd ed., §8.1.1, a plane's homography), so

        pixel_from_uv = K R_cv [U | V | o − c],

    oriented: its w is the depth of the point, positive in front of the
    camera. With `texture_shape = (h, w)` it is composed with uv =
    ((x + ½)/w, (y + ½)/h) to give `pixel_from_texel`, the H that
    `jaxtex.warp_backward(texture, H, camera_shape)` takes to render the
    plane textured with a `(h, w, C)` image.

    **Arguments:**
    - `camera`: a `jaxtex.PinholeCamera`.
    - `plane`: a `jaxtex.Plane`.
    - `texture_shape`: `(height, width)` of the texture, or None for uv.

    **Returns:** `(3, 3)` `pixel_from_uv`, or `pixel_from_texel` with `texture_shape`.
    """
    if not isinstance(camera, PinholeCamera):
        raise TypeError(f"`camera` must be a jaxtex.PinholeCamera, got {type(camera).__name__}.")
    if not isinstance(plane, Plane):
        raise TypeError(f"`plane` must be a jaxtex.Plane, got {type(plane).__name__}.")
    columns = jnp.stack([plane.u_axis, plane.v_axis, plane.origin - camera.center], axis=1)
    pixel_from_uv = camera.K @ camera.world_from_camera[:, :3].T @ columns
    if texture_shape is None:
        return pixel_from_uv
    if len(tuple(texture_shape)) != 2:
        raise ValueError(f"`texture_shape` must be (height, width), got {texture_shape!r}.")
    height, width = (check_positive_int("texture_shape", n) for n in texture_shape)
    uv_from_texel = jnp.array(
        [[1 / width, 0, 0.5 / width], [0, 1 / height, 0.5 / height], [0, 0, 1]], pixel_from_uv.dtype
    )
    return pixel_from_uv @ uv_from_texel
