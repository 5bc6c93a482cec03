"""A pinhole camera in OpenCV's convention: x right, y down, looking along +z.

Pixels follow the foundation's convention: pixel (row i, column j) is centred
at (x, y) = (j, i), so the principal point of a W×H image centred on the
optical axis is ((W − 1)/2, (H − 1)/2). The pose is named by its frames:
`world_from_camera = [R | c]` maps camera coordinates to world coordinates,
`p_world = R p_camera + c`, c the camera centre (`PinholeCamera.center`).
"""

import math

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Bool, Float

from ._checks import as_float_array, as_shaped, check_shape
from ._deprecation import warn_renamed
from ._numerics import safe_divide, safe_normalize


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
        """
        eye, target = as_float_array(eye), as_float_array(target)
        # `up` takes the dtype of eye and target: the default tuple is float64
        # under x64 and made float32 cameras float64 (bug: look_at's up promoted the pose).
        up = as_float_array(up).astype(jnp.result_type(eye, target))
        z = safe_normalize(target - eye)
        side = jnp.cross(z, up)
        # A view along `up` (or eye == target) leaves the image's x axis
        # undefined: refuse it rather than return a camera with a zero axis.
        side = eqx.error_if(
            side,
            jnp.all(side == 0),
            "`PinholeCamera.look_at(eye, target, shape, up=...)` needs `target` ≠ `eye` and `up` "
            "not parallel to the view direction.",
        )
        x = safe_normalize(side)
        y = jnp.cross(z, x)
        height, width = shape
        f = (height / 2) / math.tan(math.radians(fov_y) / 2)
        pose = jnp.concatenate([jnp.stack([x, y, z], axis=1), eye[:, None]], axis=1)
        focal = jnp.array([f, f], eye.dtype)
        principal = jnp.array([(width - 1) / 2, (height - 1) / 2], eye.dtype)
        return PinholeCamera(focal, principal, pose)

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
        d = jnp.stack([x, y, jnp.ones_like(x)])
        return self.center, safe_normalize(self.world_from_camera[:, :3] @ d)

    def project(self, point: Float[ArrayLike, "3"]) -> tuple[Float[Array, "2"], Bool[Array, ""]]:
        """Pixel `(x, y)` of a world point, and whether it lies in front (Z > 0)."""
        point = as_shaped("point", point, (3,))
        p = self.world_from_camera[:, :3].T @ (point - self.center)
        front = p[2] > 0
        x = self.focal[0] * safe_divide(p[0], p[2], where=front) + self.principal[0]
        y = self.focal[1] * safe_divide(p[1], p[2], where=front) + self.principal[1]
        return jnp.stack([x, y]), front
