"""Rotations for the pose fits and cameras: the exponential map of SO(3), the nearest rotation to a matrix.

An internal module (plain names, not re-exported by `jaxtex`); `rotation_exp`
is tested on its own in `tests/test_surface_fit.py`, and against `cv2.Rodrigues` through
`PinholeCamera.from_opencv` in `tests/test_camera.py`.
"""

import jax.numpy as jnp
from jaxtyping import Array, Float

# Below θ² = 10⁻⁴ Rodrigues' coefficients are their Taylor series to θ⁴: the
# next terms are below θ⁶/5040 < 2·10⁻¹⁶, under float64's ε, and the series
# has no 0/0 at θ = 0, where every fit starts.
SMALL_ANGLE_SQUARED = 1e-4


def hat(w: Float[Array, "3"]) -> Float[Array, "3 3"]:
    """The cross-product matrix [w]×, [w]× v = w × v."""
    zero = jnp.zeros_like(w[0])
    return jnp.stack(
        [jnp.stack([zero, -w[2], w[1]]), jnp.stack([w[2], zero, -w[0]]), jnp.stack([-w[1], w[0], zero])]
    )


def rotation_exp(omega: Float[Array, "3"]) -> Float[Array, "3 3"]:
    """The rotation exp([ω]×) by an angle θ = |ω| about ω/|ω|, by Rodrigues' formula.

        exp([ω]×) = I + A [ω]× + B [ω]×²,   A = sin θ / θ,   B = (1 − cos θ)/θ² = ½ (sin(θ/2) / (θ/2))²

    (Murray, Li & Sastry, *A Mathematical Introduction to Robotic
    Manipulation*, 1994, eq. 2.14). B in its half-angle form has no
    cancellation at small θ; below θ² = 10⁻⁴ (`SMALL_ANGLE_SQUARED`) both are
    their Taylor series A = 1 − θ²/6 + θ⁴/120, B = ½ − θ²/24 + θ⁴/720
    (truncation error < 10⁻¹⁵), selected by a double `where` so that the
    value and the derivative at ω = 0 (the start of every fit) are exact and
    finite.
    """
    theta2 = omega @ omega
    small = theta2 < SMALL_ANGLE_SQUARED
    theta = jnp.sqrt(jnp.where(small, 1.0, theta2))
    a = jnp.where(small, 1 - theta2 / 6 + theta2 * theta2 / 120, jnp.sin(theta) / theta)
    half = jnp.sin(theta / 2) / (theta / 2)
    b = jnp.where(small, 0.5 - theta2 / 24 + theta2 * theta2 / 720, 0.5 * half * half)
    K = hat(omega)
    return jnp.eye(3, dtype=omega.dtype) + a * K + b * (K @ K)


def nearest_rotation(M: Float[Array, "3 3"]) -> Float[Array, "3 3"]:
    """The rotation nearest to M in the Frobenius norm: U diag(1, 1, det UVᵀ) Vᵀ from M = U S Vᵀ.

    The orthogonal Procrustes solution (Hartley & Zisserman, *Multiple View
    Geometry*, 2nd ed., §A4.3, for the nearest orthogonal matrix; the sign
    of the last singular direction makes it a rotation).
    """
    U, _, Vt = jnp.linalg.svd(M)
    sign = jnp.sign(jnp.linalg.det(U @ Vt))
    sign = jnp.where(sign == 0, 1.0, sign)
    return U @ jnp.diag(jnp.stack([jnp.ones_like(sign), jnp.ones_like(sign), sign])) @ Vt
