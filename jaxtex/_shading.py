"""Texture mapping as shading: Phong illumination and Blinn bump mapping.

All functions are written for one surface point; batch them with `jax.vmap`.
Directions are unit 3-vectors pointing *away* from the surface point
(towards the viewer, towards each light), as in the lecture's formula.
"""

from collections.abc import Callable

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ._checks import as_shaped, float_dtype
from ._deprecation import renamed_arguments
from ._numerics import dot, dot_kernel, safe_divide, safe_normalize, safe_sqrt
from ._sampling import sample


def _positive_power(x, exponent):
    """max(x, 0)^n with finite gradients in x and n at x ≤ 0 (no 0^(n−1) or log 0)."""
    positive = x > 0
    base = jnp.where(positive, x, 1.0)
    return jnp.where(positive, base**exponent, 0.0)


def phong(
    normal: Float[ArrayLike, "3"],
    to_viewer: Float[ArrayLike, "3"],
    to_lights: Float[ArrayLike, "lights 3"],
    light_intensity: Float[ArrayLike, "lights C"],
    *,
    ambient: Float[ArrayLike, " C"] | float = 0.0,
    k_a: Float[ArrayLike, " C"] | float = 1.0,
    k_d: Float[ArrayLike, " C"] | float = 1.0,
    k_s: Float[ArrayLike, " C"] | float | None = None,
    shininess: Float[ArrayLike, ""] | float = 32.0,
) -> Float[Array, " C"]:
    """Phong's illumination model (Phong 1975, the lecture's form):

        I = k_a I_a + Σ_i I_i (k_d (N̂·L̂_i) + k_s (V̂·R̂_i)^n),   R̂_i = 2 (N̂·L̂_i) N̂ − L̂_i,

    with N̂·L̂ clamped at 0, and the specular term zero where N̂·L̂ ≤ 0 (a light
    behind the surface makes no highlight) or V̂·R̂ ≤ 0. Gradients are finite
    for any shininess n and at the clamps. `k_d` is where a texture's colour
    goes ("texture mapping as shading"). With `k_s=None` (the default) the
    specular term is not traced at all.

    **Arguments:**
    - `normal`, `to_viewer`: `(3,)`, normalized here.
    - `to_lights`: `(L, 3)` directions to each light, normalized here.
    - `light_intensity`: `(L, C)` intensity of each light.
    - `ambient`: I_a; `k_a`, `k_d`, `k_s`: reflectances (scalars or `(C,)`); `shininess`: n.
    """
    normal = as_shaped("normal", normal, (3,))
    to_viewer = as_shaped("to_viewer", to_viewer, (3,))
    to_lights = as_shaped("to_lights", to_lights, (None, 3))
    light_intensity = as_shaped("light_intensity", light_intensity, (to_lights.shape[0], None))
    n = safe_normalize(normal)
    v = safe_normalize(to_viewer)
    channels = (light_intensity.shape[1],)
    k_a, ambient, k_d = (jnp.broadcast_to(jnp.asarray(k), channels) for k in (k_a, ambient, k_d))
    # Light by light, in sums of products (`_numerics.dot`): vmapped over an image, the matrix
    # products `L̂ N̂` and the sum over lights each became a kernel of their own (docs/performance.md,
    # "Renders").
    colour = k_a * ambient
    for l_i, intensity in zip(safe_normalize(to_lights), light_intensity):  # L̂_i, I_i
        n_dot_l = dot(l_i, n)
        reflected = jnp.maximum(n_dot_l, 0.0) * k_d
        if k_s is not None:
            r = 2 * n_dot_l * n - l_i
            # R̂ · V̂ in a kernel of its own: as a sum of products XLA fused the whole hit and normal
            # into the power's loop (`dot_kernel`).
            specular = jnp.where(n_dot_l > 0, _positive_power(dot_kernel(r, v), shininess), 0.0)
            reflected = reflected + specular * jnp.broadcast_to(jnp.asarray(k_s), channels)
        colour = colour + intensity * reflected
    return colour


@renamed_arguments(height="height_field")
def height_gradient(
    height_field: Float[ArrayLike, "H W 1"] | Callable[[Float[Array, "2"]], Float[Array, ""]],
    uv: Float[ArrayLike, "2"],
    *,
    wrap: str = "repeat",
) -> tuple[Float[Array, ""], Float[Array, ""]]:
    """(B_u, B_v) = (∂B/∂u, ∂B/∂v) of a height field B at uv, per unit uv.

    `height_field` is B sampled or analytic:

    - A height texture `(H, W, 1)`: central differences of its bilinear
      reconstruction one texel apart, B_u = (B(u + Δ) − B(u − Δ)) / 2Δ,
      Δ = 1/W (and 1/H for v) — the lecture's numerical partials with the
      sign of a derivative (the lecture's B_u is −∂B/∂u).
    - A function uv ↦ B: its exact gradient by autodiff.
    """
    uv = as_shaped("uv", uv, (2,))
    if callable(height_field):
        g = jax.grad(height_field)(uv)
        return g[0], g[1]
    height_field = as_shaped("height_field", height_field, (None, None, 1))
    float_dtype(height_field=height_field)  # named here: `sample` would call it `texture`
    rows, cols = height_field.shape[:2]
    du = jnp.array([1 / cols, 0], uv.dtype)
    dv = jnp.array([0, 1 / rows], uv.dtype)
    taps = jnp.stack([uv + du, uv - du, uv + dv, uv - dv])
    b = sample(height_field, taps, filter="bilinear", wrap=wrap)[:, 0].reshape(2, 2)
    # The differences as a product with a matrix, which XLA:CPU runs as a kernel of its own: the
    # taps' interpolation is then computed once, where as differences it was fused into, and
    # recomputed in, each consumer of the slopes (the bump normal's norm and its division), and as a
    # reduction it ran in a slow XNNPACK kernel (docs/performance.md, "Reductions as kernels of
    # their own").
    differences = jnp.array([[1, 0], [-1, 0], [0, 1], [0, -1]], b.dtype)
    slopes = jnp.dot(b.reshape(4), differences, precision="highest")  # HIGHEST: `dot_kernel`'s reason
    return slopes[0] * (cols / 2), slopes[1] * (rows / 2)


def bump_normal(
    normal: Float[ArrayLike, "3"],
    p_u: Float[ArrayLike, "3"],
    p_v: Float[ArrayLike, "3"],
    b_u: Float[ArrayLike, ""],
    b_v: Float[ArrayLike, ""],
) -> Float[Array, "3"]:
    """Blinn's perturbed normal (Blinn 1978, "Simulation of wrinkled surfaces"), unit length.

    For the displaced surface P′ = P + B N̂, to first order in B,

        N′ = N + (B_u (N × P_v) − B_v (N × P_u)) / |N|,   N = P_u × P_v,

    with B_u = ∂B/∂u. Here written with the given unit outward normal n̂ and
    s = sign(n̂ · N) (v grows downward on the cylinder and sphere, so there
    P_u × P_v points inwards): n̂′ ∝ n̂ + s (B_u (n̂ × P_v) − B_v (n̂ × P_u)) / |N|.
    The lecture's simplified form N′ ≈ N + B_u P_u + B_v P_v (its B_u = −∂B/∂u)
    is the special case of orthonormal P_u, P_v.

    Where |N| = 0 (the sphere's poles, where P_u = 0) the perturbation has no
    first-order form and n̂ is returned unchanged.
    """
    normal = as_shaped("normal", normal, (3,))
    p_u, p_v = as_shaped("p_u", p_u, (3,)), as_shaped("p_v", p_v, (3,))
    b_u, b_v = as_shaped("b_u", b_u, ()), as_shaped("b_v", b_v, ())
    n = safe_normalize(normal)
    cross = jnp.cross(p_u, p_v)
    # The two norms by `dot_kernel`: each vector's squared length once, not fused into each entry's division.
    area = safe_sqrt(dot_kernel(cross, cross))
    s = jnp.where(dot(cross, n) < 0, -1.0, 1.0)
    offset = b_u * jnp.cross(n, p_v) - b_v * jnp.cross(n, p_u)
    bumped = n + s * safe_divide(offset, area)
    return safe_divide(bumped, safe_sqrt(dot_kernel(bumped, bumped)))
