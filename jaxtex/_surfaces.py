"""Intermediate surfaces of two-part texture mapping: plane, cylinder, sphere.

Each surface is a small pytree (an equinox Module), differentiable in its
parameters, with the S-mapping `point(uv)` from texture space to the
surface and its inverse `uv(point)`, the unit `normal(uv)`, the tangents
`(∂P/∂u, ∂P/∂v)` per unit uv, and ray intersection.

uv ∈ [0, 1]² on every surface. Cylinder and sphere use u = φ/2π (φ the
azimuth about the local z axis from the local x axis, in [0, 2π)), so the
seam u = 0 ≡ 1 lies in the local x–z half-plane x > 0; sample them with
`wrap="repeat"` in u for a continuous seam. The sphere uses v = θ/π, θ the
polar angle from the local +z axis (north pole v = 0, v growing downward as
in a lat-long image); the cylinder uses v = ½ − z/height, so v also grows
downward along the axis. `uv(point)` of a point off the surface gives the
uv of the foot of the surface normal through it — Bier & Sloan's
"intermediate surface normal" O-mapping.

A surface's local frame is `world_from_local`: a rotation whose columns are
the local x, y, z axes in world coordinates (default: the identity, in the
dtype of the centre).

Degenerate surfaces — a sphere or cylinder of radius ≤ 0, a cylinder of
height ≤ 0 or with a zero-length axis (the third column of
`world_from_local`), a plane whose axes are parallel or zero — are refused
with a `ValueError` when built from concrete values. Built from traced
values (under `jax.jit` or `jax.grad`) they cannot be checked, and their
`intersect` reports no hit (`hit = False`, t = 0) rather than a wrong one.
`offset` builds its parallel surfaces by an internal path (the field
`shell=True`, not for users) that skips the check and the mask: a shell's
inner surface may legitimately reach radius ≤ 0 (displacement mapping,
`jaxtex.intersect_displaced`), and it keeps intersecting as a sphere or
cylinder of radius |r|.
"""

import abc
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Bool, Float

from ._checks import as_float_array, as_shaped, check_shape
from ._numerics import (
    any_computed,
    dot,
    matvec,
    safe_arctan2,
    safe_divide,
    safe_norm,
    safe_normalize,
    safe_sqrt,
    stack_computed,
    sum_kernel,
)

TWO_PI = 2 * math.pi

# A plane's axes count as parallel when |U × V| ≤ 64 ε |U| |V| (sin of their
# angle within 64 ulps of 0, the tolerance `quad_is_valid` uses for turns).
PARALLEL_AXES_ULPS = 64


def _concrete(*values) -> bool:
    """Whether every value is known now (not a tracer of jit, grad or vmap)."""
    return not any(isinstance(v, jax.core.Tracer) for v in values)


def _concrete_and(test, *values) -> bool:
    """`test(*values)` as a Python bool where the values are concrete; False for tracers.

    Evaluated eagerly (`jax.ensure_compile_time_eval`): inside a caller's
    jit, closed-over concrete axes would otherwise become tracers.
    """
    if not _concrete(*values):
        return False
    with jax.ensure_compile_time_eval():
        return bool(test(*values))


def _require_positive(name: str, value) -> None:
    """`ValueError` unless the concrete scalar `value` is > 0 (NaN included)."""
    if _concrete(value) and not np.asarray(value) > 0:
        raise ValueError(
            f"`{name}` must be positive, got {np.asarray(value).item()!r} "
            "(built under jit, such a surface would report no hit)."
        )


def _axes_parallel(u_axis, v_axis):
    """Whether U and V are parallel or zero: |U × V| ≤ 64 ε |U| |V| (traced or not)."""
    eps = jnp.finfo(jnp.result_type(u_axis, v_axis)).eps
    area = safe_norm(jnp.cross(u_axis, v_axis))
    return area <= PARALLEL_AXES_ULPS * eps * safe_norm(u_axis) * safe_norm(v_axis)


def _frame_axis_is_zero(world_from_local):
    """Whether the local z axis (the third column of `world_from_local`) is zero."""
    return jnp.all(world_from_local[:, 2] == 0)


def _identity_like(center):
    """The default `world_from_local`, in the dtype of `center`.

    Not a plain `jnp.eye(3)`: under x64 that is float64 and made a float32
    surface return float64 points (bug: default frame promoted float32 surfaces).
    """
    return jnp.eye(3, dtype=as_float_array(center).dtype)


def _solve_quadratic(a, b, c):
    """Real roots t_near ≤ t_far of a t² + b t + c = 0 (a > 0), and whether they exist.

    The stable form (Numerical Recipes §5.6): q = −½ (b + sign(b) √disc),
    t = q / a and c / q — no cancellation when b² ≫ 4ac.
    """
    disc = b * b - 4 * a * c
    real = (disc >= 0) & (a > 0)
    root = safe_sqrt(disc)
    q = -0.5 * (b + jnp.where(b >= 0, root, -root))
    t1 = safe_divide(q, a)
    t2 = safe_divide(c, q)
    return jnp.minimum(t1, t2), jnp.maximum(t1, t2), real


def _pick_root(t_near, t_far, near_ok, far_ok):
    """The nearest acceptable root: (t, hit); t = 0 where there is none.

    hit, either root acceptable, is `any_computed`: as `near_ok | far_ok`
    XLA:CPU fused the whole intersection, square root and all, into each
    consumer of the mask. A render's lookup kernel computed it again for
    the background's select, and a trilinear sphere took 1.2× and a
    cylinder 1.25× as long. Likewise t is the sum of the two candidates
    (at most one of them nonzero, so the sum is exact) by `sum_kernel`:
    as nested selects, the choice was fused into each of t's consumers (the
    point, its uv, the frame, the footprint), and a lit scene took up to
    1.3× as long (docs/performance.md, "Renders").
    """
    candidates = jnp.stack([jnp.where(near_ok, t_near, 0.0), jnp.where(~near_ok & far_ok, t_far, 0.0)])
    return sum_kernel(candidates), any_computed(near_ok, far_ok)


class AbstractSurface(eqx.Module):
    """A parametric surface with uv ∈ [0, 1]² (see the module docstring)."""

    @abc.abstractmethod
    def point(self, uv: Float[ArrayLike, "2"]) -> Float[Array, "3"]:
        """The S-mapping: world point of texture coordinates uv."""

    @abc.abstractmethod
    def uv(self, point: Float[ArrayLike, "3"]) -> Float[Array, "2"]:
        """The inverse S-mapping; off the surface, the uv of the foot of the normal."""

    @abc.abstractmethod
    def normal(self, uv: Float[ArrayLike, "2"]) -> Float[Array, "3"]:
        """The outward (plane: U × V) unit normal at uv."""

    @abc.abstractmethod
    def tangents(self, uv: Float[ArrayLike, "2"]) -> tuple[Float[Array, "3"], Float[Array, "3"]]:
        """(∂P/∂u, ∂P/∂v) at uv, per unit uv."""

    def frame(
        self, point: Float[ArrayLike, "3"], uv: Float[ArrayLike, "2"]
    ) -> tuple[Float[Array, "3"], Float[Array, "3"], Float[Array, "3"]]:
        """(normal, ∂P/∂u, ∂P/∂v) at a point of the surface whose uv is `uv = self.uv(point)`.

        The same values as `normal(uv)` and `tangents(uv)`. A sphere and a
        cylinder compute them from the point, without the sines and cosines of
        uv, which XLA:CPU runs per element through a scalar routine
        (docs/performance.md, "Renders"); a render has the point at hand.
        """
        return self.normal(uv), *self.tangents(uv)

    @abc.abstractmethod
    def intersect(
        self, origin: Float[ArrayLike, "3"], direction: Float[ArrayLike, "3"], *, t_min: float = 0.0
    ) -> tuple[Float[Array, ""], Bool[Array, ""]]:
        """The nearest ray parameter t > t_min with `origin + t·direction` on the surface, and `hit`.

        Where the ray misses, `hit` is False and t = 0 (finite, zero gradient).
        """

    @abc.abstractmethod
    def height_above(self, point: Float[ArrayLike, "3"]) -> Float[Array, ""]:
        """Signed distance of a point from the surface along its outward normal."""

    @abc.abstractmethod
    def offset(self, distance: Float[ArrayLike, ""]) -> "AbstractSurface":
        """The parallel surface `distance` further out along the normal (same uv)."""


class Plane(AbstractSurface):
    """The plane P(u, v) = origin + u·u_axis + v·v_axis (unbounded; uv outside [0,1]² wraps).

    `u_axis` and `v_axis` are the edges of the textured parallelogram: uv (0,0)
    at `origin`, (1, 0) at `origin + u_axis`. Normal U × V / |U × V|.
    """

    origin: Float[Array, "3"] = eqx.field(converter=as_float_array)
    u_axis: Float[Array, "3"] = eqx.field(converter=as_float_array)
    v_axis: Float[Array, "3"] = eqx.field(converter=as_float_array)

    def __check_init__(self):
        for name in ("origin", "u_axis", "v_axis"):
            check_shape(f"Plane.{name}", getattr(self, name), (3,))
        if _concrete_and(_axes_parallel, self.u_axis, self.v_axis):
            raise ValueError(
                "`Plane.u_axis` and `Plane.v_axis` must span a plane (not parallel, neither zero), got "
                f"u_axis={np.asarray(self.u_axis).tolist()}, v_axis={np.asarray(self.v_axis).tolist()}."
            )

    def point(self, uv):
        uv = as_shaped("uv", uv, (2,))
        return self.origin + uv[0] * self.u_axis + uv[1] * self.v_axis

    def uv(self, point):
        # Orthogonal projection, in (U, V) coordinates: the normal equations
        # [U·U U·V; U·V V·V] (u, v) = (U·d, V·d), solved by Cramer's rule.
        d = as_shaped("point", point, (3,)) - self.origin
        u_axis, v_axis = self.u_axis, self.v_axis
        uu, uv_, vv = dot(u_axis, u_axis), dot(u_axis, v_axis), dot(v_axis, v_axis)
        du, dv = dot(u_axis, d), dot(v_axis, d)
        det = uu * vv - uv_ * uv_
        return jnp.stack([safe_divide(vv * du - uv_ * dv, det), safe_divide(uu * dv - uv_ * du, det)])

    def _unit_normal(self):
        return safe_normalize(jnp.cross(self.u_axis, self.v_axis))

    def normal(self, uv):
        as_shaped("uv", uv, (2,))  # constant in uv
        return self._unit_normal()

    def tangents(self, uv):
        as_shaped("uv", uv, (2,))  # constant in uv
        return self.u_axis, self.v_axis

    def intersect(self, origin, direction, *, t_min=0.0):
        n = jnp.cross(self.u_axis, self.v_axis)
        denom = dot(n, as_shaped("direction", direction, (3,)))
        t = safe_divide(dot(n, self.origin - as_shaped("origin", origin, (3,))), denom)
        hit = (denom != 0) & (t > t_min) & ~_axes_parallel(self.u_axis, self.v_axis)
        return jnp.where(hit, t, 0.0), hit

    def height_above(self, point):
        return dot(self._unit_normal(), as_shaped("point", point, (3,)) - self.origin)

    def offset(self, distance):
        return eqx.tree_at(lambda p: p.origin, self, self.origin + distance * self._unit_normal())


class Cylinder(AbstractSurface):
    """An open cylinder (no caps) of `radius` and `height`, centred at `center`, axis local z.

    P(u, v) = center + R (r cos φ, r sin φ, h (½ − v)),  φ = 2πu.
    `height` is the cylinder's extent h along its axis (the label's length
    for `jaxtex.fit_cylinder`), not a displacement's height field.
    """

    center: Float[Array, "3"] = eqx.field(converter=as_float_array)
    radius: Float[Array, ""] = eqx.field(converter=as_float_array)
    height: Float[Array, ""] = eqx.field(converter=as_float_array)
    world_from_local: Float[Array, "3 3"] = eqx.field(converter=as_float_array, default=None)
    # Internal: True only for `offset`'s shells, whose radius may be ≤ 0; they
    # skip the construction check, and `intersect` does not mask them.
    shell: bool = eqx.field(static=True, default=False, repr=False)

    def __post_init__(self):
        if self.world_from_local is None:
            self.world_from_local = _identity_like(self.center)

    def __check_init__(self):
        check_shape("Cylinder.center", self.center, (3,))
        check_shape("Cylinder.radius", self.radius, ())
        check_shape("Cylinder.height", self.height, ())
        check_shape("Cylinder.world_from_local", self.world_from_local, (3, 3))
        if self.shell:
            return
        _require_positive("Cylinder.radius", self.radius)
        _require_positive("Cylinder.height", self.height)
        if _concrete_and(_frame_axis_is_zero, self.world_from_local):
            raise ValueError(
                "`Cylinder.world_from_local` must have a nonzero third column (the axis), got "
                f"{np.asarray(self.world_from_local).tolist()}."
            )

    def _degenerate(self):
        """Radius or height ≤ 0 or a zero axis (traced surfaces); never for `offset`'s shells."""
        if self.shell:
            return jnp.zeros((), bool)
        return (self.radius <= 0) | (self.height <= 0) | _frame_axis_is_zero(self.world_from_local)

    def _local(self, point, name="point"):
        return matvec(self.world_from_local.T, as_shaped(name, point, (3,)), self.center)

    def point(self, uv):
        uv = as_shaped("uv", uv, (2,))
        phi = TWO_PI * uv[0]
        z = self.height * (0.5 - uv[1])
        local = jnp.stack([self.radius * jnp.cos(phi), self.radius * jnp.sin(phi), z])
        return self.center + matvec(self.world_from_local, local)

    def uv(self, point):
        x, y, z = self._local(point)
        phi = safe_arctan2(y, x)
        u = jnp.where(phi < 0, phi + TWO_PI, phi) / TWO_PI
        return stack_computed([u, 0.5 - safe_divide(z, self.height)])

    def normal(self, uv):
        phi = TWO_PI * as_shaped("uv", uv, (2,))[0]
        return matvec(self.world_from_local, jnp.stack([jnp.cos(phi), jnp.sin(phi), jnp.zeros_like(phi)]))

    def tangents(self, uv):
        phi = TWO_PI * as_shaped("uv", uv, (2,))[0]
        zero = jnp.zeros_like(phi)
        p_u = TWO_PI * self.radius * jnp.stack([-jnp.sin(phi), jnp.cos(phi), zero])
        p_v = jnp.stack([zero, zero, -self.height * jnp.ones_like(phi)])
        return matvec(self.world_from_local, p_u), matvec(self.world_from_local, p_v)

    def frame(self, point, uv):
        # With the local point q and ρ = |(q_x, q_y)| (r on the surface): uv's angle has
        # (cos φ, sin φ) = (q_x, q_y) / ρ, and (1, 0) on the axis, where `uv` takes φ = 0.
        as_shaped("uv", uv, (2,))
        x, y, _ = self._local(point)
        rho = safe_sqrt(x * x + y * y)
        cos_phi, sin_phi = safe_divide(x, rho, fallback=1.0), safe_divide(y, rho)
        zero = jnp.zeros_like(x)
        normal = matvec(self.world_from_local, jnp.stack([cos_phi, sin_phi, zero]))
        p_u = matvec(self.world_from_local, TWO_PI * self.radius * jnp.stack([-sin_phi, cos_phi, zero]))
        p_v = matvec(self.world_from_local, jnp.stack([zero, zero, -self.height * jnp.ones_like(x)]))
        return normal, p_u, p_v

    def intersect(self, origin, direction, *, t_min=0.0):
        o = self._local(origin, "origin")
        d = matvec(self.world_from_local.T, as_shaped("direction", direction, (3,)))
        a = d[0] ** 2 + d[1] ** 2
        b = 2 * (o[0] * d[0] + o[1] * d[1])
        c = o[0] ** 2 + o[1] ** 2 - self.radius**2
        t_near, t_far, real = _solve_quadratic(a, b, c)

        def ok(t):
            return real & (t > t_min) & (jnp.abs(o[2] + t * d[2]) <= self.height / 2) & ~self._degenerate()

        return _pick_root(t_near, t_far, ok(t_near), ok(t_far))

    def height_above(self, point):
        x, y, _ = self._local(point)
        return safe_sqrt(x * x + y * y) - self.radius

    def offset(self, distance):
        return Cylinder(self.center, self.radius + distance, self.height, self.world_from_local, shell=True)


class Sphere(AbstractSurface):
    """A sphere of `radius` about `center`, poles on the local z axis.

    P(u, v) = center + r R (sin θ cos φ, sin θ sin φ, cos θ),  φ = 2πu, θ = πv.
    The normal is (P − center)/r, defined at the poles too, where ∂P/∂u = 0.
    """

    center: Float[Array, "3"] = eqx.field(converter=as_float_array)
    radius: Float[Array, ""] = eqx.field(converter=as_float_array)
    world_from_local: Float[Array, "3 3"] = eqx.field(converter=as_float_array, default=None)
    # As `Cylinder.shell`: True only for `offset`'s shells, whose radius may be ≤ 0.
    shell: bool = eqx.field(static=True, default=False, repr=False)

    def __post_init__(self):
        if self.world_from_local is None:
            self.world_from_local = _identity_like(self.center)

    def __check_init__(self):
        check_shape("Sphere.center", self.center, (3,))
        check_shape("Sphere.radius", self.radius, ())
        check_shape("Sphere.world_from_local", self.world_from_local, (3, 3))
        if self.shell:
            return
        _require_positive("Sphere.radius", self.radius)

    def _direction(self, uv):
        uv = as_shaped("uv", uv, (2,))
        phi, theta = TWO_PI * uv[0], math.pi * uv[1]
        return jnp.stack([jnp.sin(theta) * jnp.cos(phi), jnp.sin(theta) * jnp.sin(phi), jnp.cos(theta)])

    def point(self, uv):
        return self.center + self.radius * matvec(self.world_from_local, self._direction(uv))

    def uv(self, point):
        x, y, z = matvec(self.world_from_local.T, as_shaped("point", point, (3,)), self.center)
        phi = safe_arctan2(y, x)
        # θ by arctan2 rather than arccos(z/|p|): arccos has infinite slope at the poles.
        theta = safe_arctan2(safe_sqrt(x * x + y * y), z)
        return stack_computed([jnp.where(phi < 0, phi + TWO_PI, phi) / TWO_PI, theta / math.pi])

    def normal(self, uv):
        return matvec(self.world_from_local, self._direction(uv))

    def tangents(self, uv):
        uv = as_shaped("uv", uv, (2,))
        phi, theta = TWO_PI * uv[0], math.pi * uv[1]
        s, c = jnp.sin(theta), jnp.cos(theta)
        p_u = TWO_PI * self.radius * jnp.stack([-s * jnp.sin(phi), s * jnp.cos(phi), jnp.zeros_like(phi)])
        p_v = math.pi * self.radius * jnp.stack([c * jnp.cos(phi), c * jnp.sin(phi), -s])
        return matvec(self.world_from_local, p_u), matvec(self.world_from_local, p_v)

    def frame(self, point, uv):
        # With the local point q = r (sin θ cos φ, sin θ sin φ, cos θ) and ρ = |(q_x, q_y)| = r sin θ:
        # the normal is q / r, ∂P/∂u = 2π (−q_y, q_x, 0) and ∂P/∂v = π (q_z cos φ, q_z sin φ, −ρ),
        # with (cos φ, sin φ) = (q_x, q_y) / ρ, and (1, 0) at the poles, where `uv` takes φ = 0.
        as_shaped("uv", uv, (2,))
        x, y, z = matvec(self.world_from_local.T, as_shaped("point", point, (3,)), self.center)
        rho = safe_sqrt(x * x + y * y)
        cos_phi, sin_phi = safe_divide(x, rho, fallback=1.0), safe_divide(y, rho)
        normal = matvec(self.world_from_local, jnp.stack([x, y, z]) / self.radius)
        p_u = matvec(self.world_from_local, TWO_PI * jnp.stack([-y, x, jnp.zeros_like(x)]))
        p_v = matvec(self.world_from_local, math.pi * jnp.stack([z * cos_phi, z * sin_phi, -rho]))
        return normal, p_u, p_v

    def intersect(self, origin, direction, *, t_min=0.0):
        o = as_shaped("origin", origin, (3,)) - self.center
        d = as_shaped("direction", direction, (3,))
        t_near, t_far, real = _solve_quadratic(dot(d, d), 2 * dot(o, d), dot(o, o) - self.radius**2)
        # A traced radius ≤ 0 is no sphere: no hit (the check at construction cannot see it).
        real = real & (self.shell | (self.radius > 0))
        return _pick_root(t_near, t_far, real & (t_near > t_min), real & (t_far > t_min))

    def height_above(self, point):
        return safe_norm(as_shaped("point", point, (3,)) - self.center) - self.radius

    def offset(self, distance):
        return Sphere(self.center, self.radius + distance, self.world_from_local, shell=True)

