"""Two-part texture mapping (Bier & Sloan 1986): S-mapping then O-mapping.

The S-mapping puts the texture on a simple intermediate surface (plane,
cylinder, sphere: `surface.point(uv)`); the O-mapping takes each point of
the real object to a point of the intermediate surface, whose uv then
colours the object. Bier & Sloan's four O-mappings, from an object point P
with unit normal N:

| method             | the ray or line from P to the intermediate surface              |
| ------------------ | --------------------------------------------------------------- |
| `"reflection"`     | the view ray reflected at P: from P along reflect(view, N)      |
| `"object_normal"`  | from P along the object's normal N (either way along the line)  |
| `"centroid"`       | from the object's centroid through P                            |
| `"surface_normal"` | the intermediate surface's normal line through P (its foot)     |

(E. A. Bier and K. R. Sloan, "Two-part texture mappings", IEEE CG&A 6(9), 1986.)
"""

import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Bool, Float

from ._checks import as_shaped, check_option
from ._envmap import reflect
from ._numerics import safe_normalize
from ._surfaces import AbstractSurface

O_MAPS = ("reflection", "object_normal", "centroid", "surface_normal")


def _along(surface, origin, direction):
    t, hit = surface.intersect(origin, direction)
    return origin + t * direction, hit


def o_map(
    surface: AbstractSurface,
    point: Float[ArrayLike, "3"],
    normal: Float[ArrayLike, "3"],
    *,
    method: str,
    centroid: Float[ArrayLike, "3"] | None = None,
    view: Float[ArrayLike, "3"] | None = None,
) -> tuple[Float[Array, "2"], Bool[Array, ""]]:
    """uv on the intermediate `surface` of an object point, by one of Bier & Sloan's O-mappings.

    **Arguments:**
    - `surface`: the intermediate surface (`jaxtex.Plane`, `Cylinder`, `Sphere`).
    - `point`, `normal`: the object point P and its normal N, `(3,)`.
    - `method`: `"reflection"`, `"object_normal"`, `"centroid"` or `"surface_normal"`.
    - `centroid`: the object's centroid, for `"centroid"`.
    - `view`: the incident view direction (towards P), for `"reflection"`.

    **Returns:** `(uv, hit)`; where the line misses the surface, `hit` is False
    and uv is that of the surface-normal foot (finite).
    """
    check_option("method", method, O_MAPS)
    point = as_shaped("point", point, (3,))
    normal = safe_normalize(as_shaped("normal", normal, (3,)))
    if method == "surface_normal":
        return surface.uv(point), jnp.ones((), bool)
    if method == "reflection":
        if view is None:
            raise ValueError('method="reflection" needs the incident `view` direction.')
        target, hit = _along(surface, point, reflect(safe_normalize(view), normal))
    elif method == "object_normal":
        forward, hit_forward = _along(surface, point, normal)
        backward, hit_backward = _along(surface, point, -normal)
        target = jnp.where(hit_forward, forward, backward)
        hit = hit_forward | hit_backward
    else:
        if centroid is None:
            raise ValueError('method="centroid" needs the object\'s `centroid`.')
        centroid = jnp.asarray(centroid)
        target, hit = _along(surface, centroid, safe_normalize(point - centroid))
    return surface.uv(jnp.where(hit, target, point)), hit
