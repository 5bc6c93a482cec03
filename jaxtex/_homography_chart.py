"""The 8-parameter chart of homographies in which `fit_homography` and `align_images` solve.

A homography has 8 degrees of freedom but 9 entries. Both fits work in
Hartley-normalized coordinates (each point set moved by a similarity T to
centroid 0 and RMS radius √2, Hartley 1997), where the normalized map
Ĝ = T_dst H T_src⁻¹ has entries of order one whatever the pixel scale, and
parametrize Ĝ by 8 numbers δ in the tangent space of the unit sphere at the
starting point Ĝ₀ (‖Ĝ₀‖_F = 1):

    vec(Ĝ(δ)) = vec(Ĝ₀) + B δ,    B = the last 8 columns of the Householder
    reflector Q = I − 2 u uᵀ/‖u‖²,  u = vec(Ĝ₀) + sign(Ĝ₀[2,2]) e₉,

so Bᵀ vec(Ĝ₀) = 0 and BᵀB = I (a Householder chart of a homogeneous vector,
as in Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §A6.9). Why this
chart:

- In pixel coordinates the columns of the Jacobian with respect to H's
  entries differ by the square of the coordinate scale (∂r/∂h₁₃ ~ 1,
  ∂r/∂h₃₁ ~ x² ~ 10⁸ at 10⁴ px), so JᵀJ has a condition number of order 10¹⁶:
  hopeless in float32, and Levenberg–Marquardt's isotropic damping λI treats
  directions that differ by 10⁸ alike. Normalized, every column is O(1) and
  the conditioning is that of the point layout alone, for coordinates from
  10⁻³ to 10⁴ px alike.
- Fixing Ĝ[2,2] = 1 instead would break down where Ĝ[2,2] is small (strong
  perspective); the tangent chart is uniform (‖u‖² = 2 + 2|Ĝ₀[2,2]| ≥ 2 keeps
  the reflector exact) and keeps the orientation: the component along Ĝ₀
  stays 1, so Ĝ(δ) never reaches −Ĝ₀.

Each fit re-bases the chart at its start (per pyramid level for alignment).
An internal module: plain names, not re-exported by `jaxtex`.
"""

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array

from ._numerics import safe_divide, safe_sqrt
from ._projective import invert_homography, normalize_homography


def tangent_basis(G0: Array) -> Array:
    """`(9, 8)` orthonormal basis B of the tangent space of the unit sphere at vec(G0), ‖G0‖ = 1.

    The Householder reflector Q with Q vec(G0) = −σ e₉ (σ = sign G0[2,2], +1 at
    0) is symmetric and orthogonal, so its first eight columns are orthonormal
    and orthogonal to vec(G0): (Q e_j)·g = e_j·(Q g) = 0 for j < 9.
    """
    g = G0.reshape(9)
    sigma = jnp.where(g[8] < 0, -1.0, 1.0).astype(g.dtype)
    u = g.at[8].add(sigma)
    # ‖u‖² = 2 + 2|g₈| ∈ [2, 4]: never small, no cancellation.
    Q = jnp.eye(9, dtype=g.dtype) - 2 * jnp.outer(u, u) / jnp.sum(u * u)
    return Q[:, :8]


class HomographyChart(eqx.Module):
    """H(δ) = T_dst⁻¹ (Ĝ₀ + reshape(B δ)) T_src: the 8-parameter chart around a start."""

    G0: Array  # (3, 3), unit Frobenius norm
    basis: Array  # (9, 8)
    T_src: Array
    dst_from_T: Array  # T_dst⁻¹

    @staticmethod
    def at(H0, T_src, T_dst) -> "HomographyChart":
        """The chart centred on the homography H0 (pixel coordinates)."""
        return HomographyChart.at_normalized(T_dst @ H0 @ invert_homography(T_src), T_src, T_dst)

    @staticmethod
    def at_normalized(G0, T_src, T_dst) -> "HomographyChart":
        """The chart centred on Ĝ₀ (normalized coordinates)."""
        G0 = safe_divide(G0, safe_sqrt(jnp.sum(G0 * G0)))
        return HomographyChart(G0, tangent_basis(G0), T_src, invert_homography(T_dst))

    def normalized(self, delta) -> Array:
        """Ĝ(δ), the homography between the normalized point sets."""
        return self.G0 + (self.basis @ delta).reshape(3, 3)

    def homography(self, delta) -> Array:
        """H(δ) in pixel coordinates, normalized (`H[2, 2] = ±1`)."""
        return normalize_homography(self.dst_from_T @ self.normalized(delta) @ self.T_src)
