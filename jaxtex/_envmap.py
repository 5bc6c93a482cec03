"""Environment (reflection) maps: texture lookups by direction.

An environment map stores the radiance arriving from infinitely far away as
a function of direction only (Blinn & Newell 1976); a mirror surface shows
the environment in the reflected view direction `reflect(d, n)`. Three
parameterizations of the sphere of directions, each a uv map as elsewhere in
jaxtex (uv ∈ [0, 1]², v growing with the image row):

| map        | stored as      | uv of a direction (default convention)             | wrap                    |
| ---------- | -------------- | -------------------------------------------------- | ----------------------- |
| lat-long   | `(H, W, C)`    | u = 1 − φ/2π, v = θ/π: a panorama seen from inside | repeat in u, clamp in v |
| cube map   | `(6, N, N, C)` | GL's major-axis face of (x, z, y), (s, t) on it    | seamless across edges   |
| sphere map | `(H, W, C)`    | GL's GL_SPHERE_MAP (s, 1 − t), eye space           | clamp                   |

A map is seen from inside, so each reads the way it is published: an
equirectangular panorama from an HDRI site (moving right in the image is
turning right, row 0 the +z pole) and a cube map's six faces in GL's order
(each face an upright, unmirrored view from the centre, GL's +Y face the sky)
need no flip. The conventions of the texture of a sphere seen from outside
(`convention="sphere"`, u = φ/2π as `jaxtex.Sphere.uv`) and of GL's own
left-handed, y-up cube frame (`convention="gl"`) are options.

Every lookup takes a `world_from_env` rotation (columns: the map's own x, y, z
axes in world coordinates; default the identity), so a direction d in world
coordinates is looked up at `world_from_envᵀ d`. Directions need not be unit
vectors. Where `d_direction = ∂direction/∂pixel` (3 × 2) is given, the uv
footprint is the exact chain rule through the map (`jax.linearize`) and the
MIP filters of `jaxtex.sample_mipmap` can be used.

The singular points of each map are given finite values and finite
gradients: the lat-long poles and seam, the cube's face edges (and the zero
vector), and the sphere map's direction (0, 0, −1), which is the whole rim
of its disc.
"""

import functools
import math
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float, Int

from ._checks import as_shaped, check_option, check_positive_int, float_dtype
from ._compile import compile_once
from ._coords import to_pixel, to_uv, uv_to_pixel
from ._filters import AbstractFilter, Bilinear, Nearest, Trilinear, resolve_filter, sample_mipmap
from ._footprint import entries, texel_jacobian
from ._levels import trilinear_levels
from ._mipmap import MipMap, build_mipmap
from ._numerics import dot_kernel, safe_arctan2, safe_divide, safe_norm, safe_normalize
from ._sampling import check_image, interpolate, sample, take_rows, weighted

TWO_PI = 2 * math.pi

# --- Reflection ---------------------------------------------------------------------


def reflect(d: Float[ArrayLike, "*batch 3"], n: Float[ArrayLike, "*batch 3"]) -> Float[Array, "*batch 3"]:
    """The mirror reflection of an incident direction: r = d − 2 (d·n) n.

    `d` travels *towards* the surface (a view ray's direction, camera to
    point), `n` is the unit surface normal (either side: the formula is even
    in n); r leaves the surface, with |r| = |d| and r·n = −d·n. This is GLSL's
    `reflect(I, N)` (GLSL 4.60 §8.5) and GL's sphere-map reflection vector;
    `n` is not normalized here, as in GLSL.

    **Arguments:**
    - `d`: `(..., 3)` incident direction.
    - `n`: `(..., 3)` unit normal, broadcasting against `d`.

    **Returns:** `(..., 3)` reflected direction.
    """
    d = as_shaped("d", d, (3,), leading=True)
    n = as_shaped("n", n, (3,), leading=True)
    dtype = float_dtype(d=d, n=n)
    d, n = jnp.broadcast_arrays(d.astype(dtype), n.astype(dtype))
    return d - 2 * dot_kernel(d, n)[..., None] * n  # d · n once for its three consumers


# --- Shared plumbing ----------------------------------------------------------------


def _check_directions(direction, d_direction, world_from_env, **images):
    """Shapes checked, one floating dtype for all (and the named `images`); returns the arrays cast."""
    direction = as_shaped("direction", direction, (3,), leading=True)
    arrays = {"direction": direction}
    if d_direction is not None:
        d_direction = as_shaped("d_direction", d_direction, direction.shape + (2,))
        arrays["d_direction"] = d_direction
    if world_from_env is not None:
        world_from_env = as_shaped("world_from_env", world_from_env, (3, 3))
        arrays["world_from_env"] = world_from_env
    dtype = float_dtype(**arrays, **images)

    def cast(x):
        return None if x is None else x.astype(dtype)

    return cast(direction), cast(d_direction), cast(world_from_env), dtype


def _in_env(uv_one, world_from_env):
    """`uv_one` of a direction in world coordinates: first into the map's frame."""
    if world_from_env is None:
        return uv_one
    return lambda d: uv_one(world_from_env.T @ d)


def _over_directions(fn, direction, *others):
    """Apply `fn` (written for one direction) over the leading axes of `direction`."""
    batch = direction.shape[:-1]
    flat = [direction.reshape(-1, 3)] + [o.reshape((-1,) + o.shape[len(batch) :]) for o in others]
    out = jax.vmap(fn)(*flat)
    return jax.tree_util.tree_map(lambda o: o.reshape(batch + o.shape[1:]), out)


def _uv_and_jacobian(uv_one, direction, d_direction):
    """uv of each direction and, with `d_direction`, J = ∂uv/∂d · ∂d/∂p (2 × 2)."""
    if d_direction is None:
        return _over_directions(uv_one, direction), None

    def one(d, dd):
        # One linearization, two tangents (as `jaxtex.uv_jacobian`).
        uv, pushforward = jax.linearize(uv_one, d)
        return uv, jnp.stack([pushforward(dd[:, 0]), pushforward(dd[:, 1])], axis=-1)

    return _over_directions(one, direction, d_direction)


def _finite_directions(direction):
    """Non-finite directions replaced by +z (their lookups are zeroed afterwards)."""
    valid = jnp.all(jnp.isfinite(direction), axis=-1)
    up = jnp.broadcast_to(jnp.asarray([0.0, 0.0, 1.0], direction.dtype), direction.shape)
    safe = jnp.where(valid[..., None], direction, up)
    return safe, valid


def _check_env(env):
    """An `(H, W, C)` image or a MipMap; returns (it, its level-0 array for the dtype)."""
    if isinstance(env, MipMap):
        return env, env.buffer
    env = check_image("env", env)
    return env, env


def _env_filter(filter, d_direction, options):
    """The filter's spec (`resolve_filter`), refused when it needs a footprint and `d_direction` is None."""
    spec = resolve_filter(filter, **options)
    if spec.uses_footprint and d_direction is None:
        raise ValueError(
            f"filter={filter!r} needs the footprint `d_direction` (∂direction/∂pixel, "
            "shape (..., 3, 2)); got d_direction=None. Level-0 filters without it: "
            "'nearest', 'bilinear', 'bicubic'."
        )
    return spec


def _lookup_by_direction(env, direction, d_direction, world_from_env, spec, uv_one, level0, mip):
    """The steps every lookup by direction shares: checks, uv (and J) of each direction, the lookup.

    `level0(image, uv)` looks a level-0 filter up; `mip(mipmap, uv, J)` a MIP
    filter, at the footprint J = ∂uv/∂direction · d_direction. Non-finite
    directions read 0.
    """
    env, texels = _check_env(env)
    direction, d_direction, world_from_env, dtype = _check_directions(
        direction, d_direction, world_from_env, env=texels
    )
    direction, valid = _finite_directions(direction)
    uv_one = _in_env(uv_one, world_from_env)
    if not spec.uses_footprint:
        image = env.level(0) if isinstance(env, MipMap) else env
        value = level0(image.astype(dtype), _over_directions(uv_one, direction))
    else:
        d_direction = jnp.where(valid[..., None, None], d_direction, 0)
        uv, J = _uv_and_jacobian(uv_one, direction, d_direction)
        mipmap = env if isinstance(env, MipMap) else build_mipmap(env)
        value = mip(mipmap.astype(dtype), uv, J)
    return jnp.where(valid[..., None], value, 0)


# --- Lat-long (equirectangular) -----------------------------------------------------


# the lat-long conventions: a panorama seen from inside (the default), a sphere's texture seen from outside
LATLONG_CONVENTIONS = ("panorama", "sphere")


def _latlong_uv_one(d, convention="panorama"):
    # The formula of `Sphere.uv`, written for a direction: φ by arctan2 in
    # [0, 2π); θ by arctan2(ρ, z), not arccos(z/|d|), whose slope is
    # infinite at the poles. Seen from inside, u runs the other way round.
    x, y, z = d[0], d[1], d[2]
    phi = safe_arctan2(y, x)
    theta = safe_arctan2(safe_norm(jnp.stack([x, y])), z)
    u = jnp.where(phi < 0, phi + TWO_PI, phi) / TWO_PI
    if convention == "panorama":
        # 1 − u ∈ (0, 1]: the seam stays at φ = 0 (u = 1 ≡ 0 under repeat).
        u = 1 - u
    return jnp.stack([u, theta / math.pi])


def _check_latlong_convention(convention):
    check_option("convention", convention, LATLONG_CONVENTIONS)
    return functools.partial(_latlong_uv_one, convention=convention)


def latlong_uv(
    direction: Float[ArrayLike, "*batch 3"],
    *,
    world_from_env: Float[ArrayLike, "3 3"] | None = None,
    convention: str = "panorama",
) -> Float[Array, "*batch 2"]:
    """Lat-long (equirectangular) texture coordinates of a direction.

    With (x, y, z) = world_from_envᵀ d, φ = atan2(y, x) ∈ [0, 2π) the azimuth
    about z from x and θ = atan2(√(x² + y²), z) the polar angle from +z:

        convention="panorama" (default):  u = 1 − φ / 2π,  v = θ / π,
        convention="sphere":              u = φ / 2π,      v = θ / π.

    `"panorama"` reads an equirectangular panorama as published, seen from
    inside: a viewer at the centre with +z up who turns right (φ
    decreasing) moves right in the image (u increasing), so a panorama from
    an HDRI site needs no flip. `"sphere"` is the texture of a sphere seen
    from outside, exactly `jaxtex.Sphere(…, world_from_local=world_from_env).uv`,
    so a lat-long texture on a sphere and an environment lookup agree; it
    equals `"panorama"` on the image mirrored left-right (`env[:, ::-1]`).
    Blender's z-up equirectangular convention is u = ½ − φ/2π, the
    panorama convention turned by π about z (`world_from_env =
    diag(−1, −1, 1)`).

    In both, v = 0 is the +z pole (the top row) and v grows downward; the
    seam u = 0 ≡ 1 is the half-plane y = 0, x > 0. The zero vector gives
    uv = (1, 0) (panorama) or (0, 0) (sphere).

    Finite values and gradients everywhere: at the poles the azimuth is 0
    with zero gradient, and across the seam u jumps by 1 (repeat it) while
    its gradient is continuous. Directions need not be unit vectors.

    **Arguments:**
    - `direction`: `(..., 3)`.
    - `world_from_env`: `(3, 3)` rotation, columns the map's axes in world coordinates.
    - `convention`: `"panorama"` (seen from inside, the default) or `"sphere"` (seen from outside).

    **Returns:** `(..., 2)` uv.
    """
    uv_one = _check_latlong_convention(convention)
    direction, _, world_from_env, _ = _check_directions(direction, None, world_from_env)
    return _over_directions(_in_env(uv_one, world_from_env), direction)


def _latlong_level0(image, uv, filter):
    """Level-0 lookup: repeat in u, clamp-to-edge in v, without copying the image.

    The image is read as if stacked on its vertical flip, (2H, W), with
    `repeat` in both axes: row −1 is then row 0 and row H is row H − 1 —
    clamp-to-edge for nearest and bilinear taps; bicubic's farther taps see
    the mirrored rows (GL's MIRRORED_REPEAT).
    """
    height, width, channels = image.shape
    xy = uv_to_pixel(uv, (height, width))
    rows = image.reshape(height * width, channels)

    def fetch(iy, ix):
        row = jnp.where(iy >= height, 2 * height - 1 - iy, iy)
        return take_rows(rows, row * width + ix)

    valid = jnp.ones(xy.shape[:-1], bool)
    border = jnp.zeros((channels,), image.dtype)
    value, _ = interpolate(
        fetch, xy[..., 0], xy[..., 1], valid, 2 * height, width, filter=filter, wrap="repeat", border=border
    )
    return value


def _with_mirrored_rows(mipmap):
    """Each level stacked on its vertical flip: a pyramid `repeat` samples as lat-long wants."""
    levels = [mipmap.level(k) for k in range(mipmap.num_levels)]
    return MipMap.from_levels([jnp.concatenate([level, level[::-1]], axis=0) for level in levels])


@compile_once(static=("max_anisotropy",))
def sample_latlong(
    env: Float[ArrayLike, "H W C"] | MipMap,
    direction: Float[ArrayLike, "*batch 3"],
    *,
    d_direction: Float[ArrayLike, "*batch 3 2"] | None = None,
    world_from_env: Float[ArrayLike, "3 3"] | None = None,
    filter: AbstractFilter | str = "bilinear",
    max_anisotropy: int | None = None,
    lod_bias: float | Float[ArrayLike, ""] | None = None,
    measure: str | None = None,
    axes: str | None = None,
    convention: str = "panorama",
) -> Float[Array, "*batch C"]:
    """Look a lat-long (equirectangular) environment map up by direction.

    The value at `latlong_uv(direction, convention=…)` (by default a
    panorama seen from inside, u = 1 − φ/2π, v = θ/π; see there), with
    `repeat` wrap in u (continuous across the seam) and clamp-to-edge in v
    (for the wider filters — bicubic, anisotropic, EWA — the rows past a pole
    are the mirrored rows, GL's MIRRORED_REPEAT, which equals clamp-to-edge
    for nearest and bilinear taps).

    With `d_direction` = ∂direction/∂pixel (3 × 2, columns pixel x and y),
    the uv footprint is J = ∂uv/∂direction · d_direction (exact, by
    `jax.linearize`), and any filter of `jaxtex.sample_mipmap` can be used.
    Near the poles the footprint in u grows like 1/sin θ: trilinear blurs
    there, anisotropic and EWA follow the thin footprint.

    **Arguments:**
    - `env`: an `(H, W, C)` image, row 0 the +z pole, as published; or a `jaxtex.MipMap` of
      one (a MipMap is re-packed with its mirrored rows on each MIP lookup,
      one copy of the pyramid; an image is built into a pyramid on each MIP
      lookup, so pass a MipMap when the map is reused).
    - `direction`: `(..., 3)`, world coordinates, any length.
    - `d_direction`: `(..., 3, 2)`, optional; needed by the MIP filters.
    - `world_from_env`: `(3, 3)` rotation of the map (default identity).
    - `filter`: a spec or name: `"nearest"`, `"bilinear"`, `"bicubic"` (level
      0), or with `d_direction` `"nearest_mipmap"`, `"trilinear"`,
      `"anisotropic"`, `"ewa"`; `max_anisotropy`, `lod_bias`, `measure`,
      `axes`: its options, as in `jaxtex.sample_mipmap`.
    - `convention`: `"panorama"` (default: an equirectangular panorama as
      published, seen from inside) or `"sphere"` (a sphere's texture seen
      from outside, as `jaxtex.Sphere.uv`), see `latlong_uv`.

    **Returns:** `(..., C)`; 0 where the direction is not finite.
    Differentiable in the map, the direction and its derivative.
    """
    uv_one = _check_latlong_convention(convention)
    options = {"max_anisotropy": max_anisotropy, "lod_bias": lod_bias, "measure": measure, "axes": axes}
    spec = _env_filter(filter, d_direction, options)

    def mip(mipmap, uv, J):
        # The map stacked on its mirror image is twice as tall: v halves, and so does its row of J.
        return sample_mipmap(_with_mirrored_rows(mipmap), uv.at[..., 1].multiply(0.5),
                             J.at[..., 1, :].multiply(0.5), filter=spec, wrap="repeat")  # fmt: skip

    level0 = functools.partial(_latlong_level0, filter=spec.name)
    return _lookup_by_direction(env, direction, d_direction, world_from_env, spec, uv_one, level0, mip)


# --- Cube maps ----------------------------------------------------------------------

# OpenGL's cube-map face selection (OpenGL 4.6 core §8.13, the table of sc, tc
# and ma by major axis direction; table 3.23 of the GL 4.2 compatibility
# profile), as data: for face k = TEXTURE_CUBE_MAP_POSITIVE_X + k the rows are
# (A, S, T) with |ma| = A·r (positive on that face), sc = S·r, tc = T·r:
#
#   face  major  sc    tc    ma
#   0 +X   +rx   −rz   −ry   rx
#   1 −X   −rx   +rz   −ry   rx
#   2 +Y   +ry   +rx   +rz   ry
#   3 −Y   −ry   +rx   −rz   ry
#   4 +Z   +rz   +rx   −ry   rz
#   5 −Z   −rz   −rx   −ry   rz
CUBE_FRAMES = np.array(
    [
        [[1, 0, 0], [0, 0, -1], [0, -1, 0]],
        [[-1, 0, 0], [0, 0, 1], [0, -1, 0]],
        [[0, 1, 0], [1, 0, 0], [0, 0, 1]],
        [[0, -1, 0], [1, 0, 0], [0, 0, -1]],
        [[0, 0, 1], [1, 0, 0], [0, -1, 0]],
        [[0, 0, -1], [-1, 0, 0], [0, -1, 0]],
    ],
    np.float64,
)


# The cube conventions. GL's cube frame is left-handed and y-up (its faces are
# the views of a RenderMan-style camera, so +Z has +X on its right); jaxtex's
# world is right-handed and z-up. "z_up" (the default) reads the world
# direction (x, y, z) as GL's (x, z, y): one swap, which is the change of
# handedness, puts GL's +Y face (a cube map's "top" or "sky") at world +z and
# its side faces upright, each an unmirrored view from the centre (GL's +Z at
# world +y, +X at world +x). "gl" applies GL's table to the direction as given.
CUBE_CONVENTIONS = ("z_up", "gl")
GL_FROM_Z_UP = np.array([[1, 0, 0], [0, 0, 1], [0, 1, 0]], np.float64)


def _cube_frame(world_from_env, convention, dtype):
    """The matrix M with r = Mᵀ d the direction in GL's cube frame (None: the identity)."""
    check_option("convention", convention, CUBE_CONVENTIONS)
    if convention == "gl":
        return world_from_env
    swap = jnp.asarray(GL_FROM_Z_UP, dtype)
    return swap if world_from_env is None else world_from_env @ swap


def _cube_face_uv_one(d):
    # Major axis: the largest |r_i|; ties go to x, then y (GL lets the
    # implementation choose, deterministically). The sign picks + or − face.
    a = jnp.abs(d)
    axis = jnp.where((a[0] >= a[1]) & (a[0] >= a[2]), 0, jnp.where(a[1] >= a[2], 1, 2))
    face = 2 * axis + (d[axis] < 0).astype(axis.dtype)
    frame = jnp.asarray(CUBE_FRAMES, d.dtype)[face]
    ma, sc, tc = frame @ d
    # s = ½ (sc/|ma| + 1), t = ½ (tc/|ma| + 1); |ma| = 0 only for the zero vector.
    uv = 0.5 * (jnp.stack([safe_divide(sc, ma), safe_divide(tc, ma)]) + 1)
    return face.astype(jnp.int32), uv


def _cube_direction(face: Int[Array, "*batch"], uv: Float[Array, "*batch 2"]) -> Float[Array, "*batch 3"]:
    """The point of the cube [−1, 1]³ at uv on `face` (the inverse of `cube_face_uv`, not normalized).

    uv outside [0, 1] continues the face's plane past its edges.
    """
    frame = jnp.asarray(CUBE_FRAMES, uv.dtype)[face]
    sc, tc = 2 * uv[..., 0] - 1, 2 * uv[..., 1] - 1
    return frame[..., 0, :] + sc[..., None] * frame[..., 1, :] + tc[..., None] * frame[..., 2, :]


def cube_face_uv(
    direction: Float[ArrayLike, "*batch 3"],
    *,
    world_from_env: Float[ArrayLike, "3 3"] | None = None,
    convention: str = "z_up",
) -> tuple[Int[Array, "*batch"], Float[Array, "*batch 2"]]:
    """The cube-map face of a direction and the texture coordinates on it, as OpenGL defines them.

    GL's cube frame is left-handed and y-up, jaxtex's world right-handed and
    z-up. With (x, y, z) = world_from_envᵀ d, the direction in GL's frame is
    r = (x, z, y) by default (`convention="z_up"`), or r = (x, y, z) with
    `convention="gl"` (directions already in GL's cube frame). The one swap
    is the change of handedness: GL's +Y face (a cube map's top) is the
    world's +z, its side faces are upright, and each face is the unmirrored
    view from the centre with +z up (GL's +X face looks along world +x, +Z
    along +y, −X along −x, −Z along −y; +Y looks up with its top row towards
    −y, −Y down with its top row towards +y): the six images a cube-map
    export writes (posx, negx, posy, negy, posz, negz) read as they are.

    The face is the major axis direction, the
    largest |r_i| with its sign (ties: x before y before z), numbered as GL's
    `TEXTURE_CUBE_MAP_POSITIVE_X + k`: 0 +X, 1 −X, 2 +Y, 3 −Y, 4 +Z, 5 −Z; and

        u = s = ½ (sc/|ma| + 1),  v = t = ½ (tc/|ma| + 1)

    with sc, tc, ma from the table of OpenGL 4.6 core §8.13 "Cube Map
    Texture Selection" (table 3.23 in the GL 4.2 compatibility profile):
    +X (−rz, −ry, rx), −X (rz, −ry, rx), +Y (rx, rz, ry), −Y (rx, −rz, ry),
    +Z (rx, −ry, rz), −Z (−rx, −ry, rz). GL's t indexes the rows in memory
    order, as jaxtex's v does, so a face stored as an ordinary top-down image
    needs no flip: on the four side faces row 0 looks up (+y), on +Y row 0
    looks towards −z, on −Y towards +z (in GL's frame r). The zero vector
    gives (0, (½, ½)).

    **Arguments:**
    - `direction`: `(..., 3)`, any length.
    - `world_from_env`: `(3, 3)` rotation of the cube (default identity).
    - `convention`: `"z_up"` (default: GL's y is the world's z) or `"gl"` (GL's table on
      `direction` as given).

    **Returns:** `(face, uv)`: int32 `(...)` and `(..., 2)`; uv ∈ [0, 1]²,
    differentiable (the face is piecewise constant).
    """
    direction, _, world_from_env, dtype = _check_directions(direction, None, world_from_env)
    frame = _cube_frame(world_from_env, convention, dtype)
    return _over_directions(_in_env(_cube_face_uv_one, frame), direction)


def cube_from_function(
    f: Callable[[Float[Array, "3"]], Float[Array, "*C"]],
    size: int,
    *,
    dtype: jnp.dtype = jnp.float32,
    convention: str = "z_up",
) -> Float[Array, "6 size size C"]:
    """Cube-map faces `(6, size, size, C)` from a function of direction.

    `faces[k, i, j] = f(n̂)` with n̂ the unit direction of the centre of texel
    (i, j) of face k (`cube_face_uv(…, convention=convention)` inverted at
    uv = ((j + ½)/N, (i + ½)/N)), in world coordinates.
    `f` takes one unit direction `(3,)` and returns `(C,)` or a scalar (then C = 1);
    it is applied with `jax.vmap` under `jax.jit`.

    **Arguments:**
    - `f`: the function of direction.
    - `size`: N, texels per face side.
    - `dtype`: of the directions handed to `f` (default float32).
    - `convention`: `"z_up"` (default) or `"gl"`, as in `cube_face_uv`.
    """
    size = check_positive_int("size", size)
    check_option("convention", convention, CUBE_CONVENTIONS)
    # The texel centres' directions, in numpy float64 (whatever jax's x64 setting):
    # A + sc S + tc T with sc = 2u − 1 along the columns j, tc = 2v − 1 along the rows i.
    c = 2 * to_uv(np.arange(size), size) - 1
    a, s, t = CUBE_FRAMES[:, 0], CUBE_FRAMES[:, 1], CUBE_FRAMES[:, 2]
    directions = (
        a[:, None, None, :]
        + c[None, None, :, None] * s[:, None, None, :]
        + c[None, :, None, None] * t[:, None, None, :]
    )
    directions = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
    if convention == "z_up":
        directions = directions @ GL_FROM_Z_UP  # GL's r = (x, z, y) back to the world's (x, y, z)
    values = jax.jit(jax.vmap(f))(jnp.asarray(directions.reshape(-1, 3), dtype))
    if values.ndim == 1:
        values = values[:, None]
    if values.ndim != 2:
        raise ValueError(
            f"`f` must return a scalar or a (C,) vector per direction, "
            f"got shape {values.shape[1:]} per direction."
        )
    return values.reshape(6, int(size), int(size), values.shape[-1])


def _cube_bilinear(fetch, size, face, uv):
    """Seamless bilinear on one cube level (ARB_seamless_cube_map, OpenGL 4.6 §8.13.1).

    Each of the four taps is re-projected through its texel centre: the
    centre of texel (ix, iy) of `face`, on the face's plane even where the
    tap falls off the face, is looked up again with `cube_face_uv`, so an
    off-face tap reads the neighbouring face's texel across the edge (on the
    face itself it reads the texel it is). A tap off both edges (a cube
    corner, where three faces meet) has no neighbour: it is the average of
    the three other taps, GL's recommended rule, which keeps the lookup
    continuous at the corner. `size` may be traced (a MIP level).
    """
    n = jnp.asarray(size, uv.dtype)
    x, y = to_pixel(uv[0], n), to_pixel(uv[1], n)
    x0, y0 = jnp.floor(x), jnp.floor(y)
    tx, ty = x - x0, y - y0
    # The four taps as arrays, in the order (0, 0), (1, 0), (0, 1), (1, 1).
    dx = jnp.asarray([0, 1, 0, 1], uv.dtype)
    dy = jnp.asarray([0, 0, 1, 1], uv.dtype)
    ix, iy = x0 + dx, y0 + dy
    weight = jnp.where(dx > 0, tx, 1 - tx) * jnp.where(dy > 0, ty, 1 - ty)
    centre = _cube_direction(
        jnp.broadcast_to(face, (4,)), jnp.stack([to_uv(ix, n), to_uv(iy, n)], axis=-1)
    )
    face_k, uv_k = jax.vmap(_cube_face_uv_one)(centre)
    jx = jnp.clip(jnp.floor(uv_k[:, 0] * n), 0, n - 1).astype(jnp.int32)
    jy = jnp.clip(jnp.floor(uv_k[:, 1] * n), 0, n - 1).astype(jnp.int32)
    texels = fetch(face_k, jy, jx)  # (4, C)
    corner = ((ix < 0) | (ix >= n)) & ((iy < 0) | (iy >= n))
    # At most one tap is a corner tap; its replacement is the other three's mean.
    others = (jnp.sum(texels, axis=0, keepdims=True) - texels) / 3
    texels = jnp.where(corner[:, None], others, texels)
    return weight @ texels


def _cube_nearest(fetch, size, face, uv):
    # GL: NEAREST within a level always clamps to the edge of the face.
    n = jnp.asarray(size, uv.dtype)
    jx = jnp.clip(jnp.floor(uv[0] * n), 0, n - 1).astype(jnp.int32)
    jy = jnp.clip(jnp.floor(uv[1] * n), 0, n - 1).astype(jnp.int32)
    return fetch(face, jy, jx)


# the filters of `sample_cube`
CUBE_FILTERS = (Nearest, Bilinear, Trilinear)


def _check_faces(faces):
    faces = jnp.asarray(faces)
    if faces.ndim != 4 or faces.shape[0] != 6 or faces.shape[1] != faces.shape[2]:
        raise ValueError(f"`faces` must have shape (6, size, size, channels), got shape {faces.shape}.")
    return faces


@compile_once()
def sample_cube(
    faces: Float[ArrayLike, "6 N N C"],
    direction: Float[ArrayLike, "*batch 3"],
    *,
    d_direction: Float[ArrayLike, "*batch 3 2"] | None = None,
    world_from_env: Float[ArrayLike, "3 3"] | None = None,
    filter: AbstractFilter | str = "bilinear",
    lod_bias: float | Float[ArrayLike, ""] | None = None,
    measure: str | None = None,
    convention: str = "z_up",
) -> Float[Array, "*batch C"]:
    """Look a cube map up by direction, seamlessly across face edges.

    The face and (s, t) on it are `cube_face_uv`'s (OpenGL's table, by
    default on (x, z, y): GL's +Y face is the world's +z, each face an
    upright, unmirrored view from the centre). Filters:

    - `"nearest"`: the texel of (s, t) on the selected face (GL: NEAREST
      clamps to the face's edge, so it has no seams to hide).
    - `"bilinear"`: seamless bilinear (ARB_seamless_cube_map, core since
      OpenGL 3.2, §8.13.1 in 4.6): a tap that falls off the face is
      re-projected through its texel-centre direction onto the neighbouring
      face, and a tap past a cube corner is the mean of the three texels that
      meet there; the lookup is continuous across all 12 edges and 8 corners.
    - `"trilinear"` (needs `d_direction`): seamless bilinear on MIP levels
      ⌊λ⌋ and ⌊λ⌋ + 1 of a per-face box pyramid (`jaxtex.build_mipmap` of each
      face, on every call), blended, λ = `jaxtex.mip_level` of the footprint
      J = ∂(s, t)/∂direction · d_direction on the selected face. Each level is
      seamless; λ may step across an edge, where the faces' (s, t) meet with
      a kink (GPUs also take λ per face).

    **Arguments:**
    - `faces`: `(6, N, N, C)`, faces in GL's order +X, −X, +Y, −Y, +Z, −Z, each
      a top-down image (see `cube_face_uv`); `jaxtex.cube_from_function` builds one.
    - `direction`: `(..., 3)`, world coordinates, any length.
    - `d_direction`: `(..., 3, 2)` ∂direction/∂pixel, for `"trilinear"`.
    - `world_from_env`: `(3, 3)` rotation of the cube (default identity).
    - `filter`: `"nearest"`, `"bilinear"` or `"trilinear"` (or their specs,
      `jaxtex.Trilinear(lod_bias=…, measure=…)`); `lod_bias`, `measure`: the
      trilinear level's options, as in `jaxtex.mip_level`.
    - `convention`: `"z_up"` (default) or `"gl"` (GL's table on the direction
      as given), see `cube_face_uv`.

    **Returns:** `(..., C)`; 0 where the direction is not finite.
    Differentiable in the faces and the direction.
    """
    spec = resolve_filter(filter, lod_bias=lod_bias, measure=measure, supported=CUBE_FILTERS)
    if spec.uses_footprint and d_direction is None:
        raise ValueError("filter='trilinear' needs the footprint `d_direction` (..., 3, 2); got None.")
    faces = _check_faces(faces)
    direction, d_direction, world_from_env, dtype = _check_directions(
        direction, d_direction, world_from_env, faces=faces
    )
    faces = faces.astype(dtype)
    direction, valid = _finite_directions(direction)
    face_uv = _in_env(_cube_face_uv_one, _cube_frame(world_from_env, convention, dtype))
    value = _cube_lookup(faces, spec, face_uv, direction, d_direction, valid)
    return jnp.where(valid[..., None], value, 0)


def _cube_lookup(faces, spec, face_uv, direction, d_direction, valid):
    """Each direction's value: nearest or seamless bilinear, or seamless trilinear at its footprint."""
    if not spec.uses_footprint:
        return _over_directions(functools.partial(_cube_level0, faces, spec.name, face_uv), direction)
    d_direction = jnp.where(valid[..., None, None], d_direction, 0)
    one = functools.partial(_cube_trilinear, _CubePyramid.of(faces), spec, face_uv)
    return _over_directions(one, direction, d_direction)


def _cube_level0(faces, filter, face_uv, d):
    """Nearest or seamless bilinear on the faces themselves at one direction."""
    size = faces.shape[1]
    face_rows = faces.reshape(6 * size * size, faces.shape[-1])

    def fetch(face, iy, ix):
        return take_rows(face_rows, (face * size + iy) * size + ix)

    face, uv = face_uv(d)
    lookup = _cube_nearest if filter == "nearest" else _cube_bilinear
    return lookup(fetch, size, face, uv)


class _CubePyramid(NamedTuple):
    """The six faces' pyramids (`jaxtex.build_mipmap` of each) in one buffer.

    `mipmap` has face 0's layout (shapes, offsets) and all six buffers one
    after the other, so a level of it (`jaxtex._levels.Level`) addresses
    face k's texel (i, j) at `k · texels + row_start(i) + j`.
    """

    mipmap: MipMap
    texels: int  # texels of one face's pyramid
    size: int  # N, texels per side of level 0

    @staticmethod
    def of(faces):
        template = jax.eval_shape(build_mipmap, faces[0])
        buffers = jax.vmap(lambda face: build_mipmap(face).buffer)(faces)  # (6, texels, C)
        rows = buffers.reshape(6 * buffers.shape[1], buffers.shape[-1])
        return _CubePyramid(MipMap(rows, template.shapes, template.offsets), buffers.shape[1], faces.shape[1])

    def bilinear(self, level, face, uv):
        """Seamless bilinear on one `Level` of the cube's pyramid."""

        def fetch(face, iy, ix):
            return take_rows(self.mipmap.buffer, face * self.texels + level.row_start(iy) + ix)

        return _cube_bilinear(fetch, level.width, face, uv)


def _cube_trilinear(pyramid, spec, face_uv, d, dd):
    """Seamless trilinear at one direction d with ∂d/∂pixel dd: λ from the footprint on the selected face."""
    (face, uv), pushforward = jax.linearize(face_uv, d)
    jacobian = jnp.stack([pushforward(dd[:, 0])[1], pushforward(dd[:, 1])[1]], axis=-1)
    footprint = entries(texel_jacobian(jacobian, (pyramid.size, pyramid.size)))
    lower, upper, t = trilinear_levels(pyramid.mipmap, spec.level(pyramid.mipmap, footprint))
    a = pyramid.bilinear(lower, face, uv)
    b = pyramid.bilinear(upper, face, uv)
    return a + weighted(t, b - a)


# --- Sphere maps --------------------------------------------------------------------


def _spheremap_uv_one(d):
    r = safe_normalize(d)
    # m = 2 √(rx² + ry² + (rz + 1)²): zero only at r = (0, 0, −1), the rim.
    m = 2 * safe_norm(jnp.stack([r[0], r[1], r[2] + 1]))
    s = 0.5 + safe_divide(r[0], m)
    # GL's t = ry/m + ½ counts rows from the bottom; jaxtex's v from the top.
    # At the singular direction: the rim point straight below, v = 1.
    v = 0.5 - safe_divide(r[1], m, fallback=-0.5)
    return jnp.stack([s, v])


def spheremap_uv(
    direction: Float[ArrayLike, "*batch 3"], *, world_from_env: Float[ArrayLike, "3 3"] | None = None
) -> Float[Array, "*batch 2"]:
    """Sphere-map texture coordinates of a reflection direction, OpenGL's GL_SPHERE_MAP.

    With r = world_from_envᵀ d / |d| in GL eye space (x right, y up, the eye
    looking down −z), GL's SPHERE_MAP texture-coordinate generation (OpenGL
    4.6 compatibility profile §12.1.3, "Generating Texture Coordinates"; its
    derivation in McReynolds & Blythe, "Advanced Graphics Programming
    Techniques Using OpenGL", SIGGRAPH '99 course notes, sphere mapping) is

        m = 2 √(r_x² + r_y² + (r_z + 1)²),  s = r_x/m + ½,  t = r_y/m + ½,

    and jaxtex's uv = (s, 1 − t): GL's t = 0 is the first row in memory, which
    GL's image convention puts at the bottom, so t grows upward; jaxtex's v
    grows with the image row, downward (row 0 at the top). So a sphere
    map is an ordinary top-down photograph of a mirror ball taken by an
    orthographic camera looking down −z with +y up: its centre uv (½, ½)
    shows r = (0, 0, 1), straight back at the viewer; its right edge +x; its
    top edge (v = 0) +y; the rim of the inscribed disc is r = (0, 0, −1),
    the direction behind the ball.

    That direction is singular (m = 0: the whole rim maps to it). It is
    given uv = (½, 1), the rim point straight below — the limit as r
    approaches it from −y — with zero gradient. The zero vector gives
    (½, ½). For a jaxtex `PinholeCamera` (OpenCV axes: y down, looking
    along +z), the GL eye frame flips the camera's y and z axes:
    `world_from_env = camera.world_from_camera[:, :3] @ jnp.diag(jnp.array([1.0, -1.0, -1.0]))`.

    **Arguments:**
    - `direction`: `(..., 3)`, any length (normalized here).
    - `world_from_env`: `(3, 3)` rotation, columns the eye's x, y, z axes in world coordinates.

    **Returns:** `(..., 2)` uv in the disc |uv − ½| ≤ ½.
    """
    direction, _, world_from_env, _ = _check_directions(direction, None, world_from_env)
    return _over_directions(_in_env(_spheremap_uv_one, world_from_env), direction)


@compile_once(static=("max_anisotropy",))
def sample_spheremap(
    env: Float[ArrayLike, "H W C"] | MipMap,
    direction: Float[ArrayLike, "*batch 3"],
    *,
    d_direction: Float[ArrayLike, "*batch 3 2"] | None = None,
    world_from_env: Float[ArrayLike, "3 3"] | None = None,
    filter: AbstractFilter | str = "bilinear",
    max_anisotropy: int | None = None,
    lod_bias: float | Float[ArrayLike, ""] | None = None,
    measure: str | None = None,
    axes: str | None = None,
) -> Float[Array, "*batch C"]:
    """Look a sphere map up by reflection direction (OpenGL's GL_SPHERE_MAP, see `spheremap_uv`).

    The value at `spheremap_uv(direction)` with clamp-to-edge wrap. With
    `d_direction` (∂direction/∂pixel, 3 × 2) the footprint is the exact chain
    rule and the MIP filters of `jaxtex.sample_mipmap` apply. The singular
    direction (0, 0, −1) (eye space) reads the rim at uv (½, 1), finite with
    zero gradient; close to it the footprint grows without bound, and the
    MIP filters blur towards the coarsest level.

    **Arguments:**
    - `env`: `(H, W, C)` sphere-map image (top-down, see `spheremap_uv`) or a
      `jaxtex.MipMap` of one (an image is built into a pyramid on each MIP lookup).
    - `direction`: `(..., 3)`, world coordinates, any length.
    - `d_direction`: `(..., 3, 2)`, optional; needed by the MIP filters.
    - `world_from_env`: `(3, 3)`, the GL eye frame in world coordinates (default identity).
    - `filter`, `max_anisotropy`, `lod_bias`, `measure`, `axes`: as in `jaxtex.sample_mipmap`.

    **Returns:** `(..., C)`; 0 where the direction is not finite.
    """
    options = {"max_anisotropy": max_anisotropy, "lod_bias": lod_bias, "measure": measure, "axes": axes}
    spec = _env_filter(filter, d_direction, options)

    def level0(image, uv):
        return sample(image, uv, filter=spec.name, wrap="clamp")

    def mip(mipmap, uv, J):
        return sample_mipmap(mipmap, uv, J, filter=spec, wrap="clamp")

    uv_one = _spheremap_uv_one
    return _lookup_by_direction(env, direction, d_direction, world_from_env, spec, uv_one, level0, mip)
