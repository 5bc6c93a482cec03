"""Projective maps: `square_to_quad`, `quad_to_square`, `quad_to_quad`,
`homography_from_points`, `apply_homography`, `invert_homography`,
`normalize_homography`, `orient_homography`, `quad_is_valid`,
`homography_jacobian`.

Oracles: an independent float64 solve of the 8 × 8 corner system (numpy, with
its derivative by implicit differentiation), kornia's
`get_perspective_transform` / `find_homography_dlt` and scikit-image's
`ProjectiveTransform`. Every compiled function is jitted once here and the
tests reuse the same shapes, so that compiled code is shared between them.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import torch
from helpers import (
    assert_dtype,
    assert_eager_matches_jit,
    assert_grad_matches_fd,
    assert_vmap_matches_loop,
    numerical_grad,
)
from hypothesis import assume, given
from hypothesis import strategies as st
from kornia.geometry.homography import find_homography_dlt
from kornia.geometry.linalg import transform_points
from kornia.geometry.transform import get_perspective_transform
from skimage.transform import ProjectiveTransform

import jaxtex

square_to_quad = jax.jit(jaxtex.square_to_quad)
quad_to_square = jax.jit(jaxtex.quad_to_square)
quad_to_quad = jax.jit(jaxtex.quad_to_quad)
homography_from_points = jax.jit(jaxtex.homography_from_points)
apply_homography = jax.jit(jaxtex.apply_homography, static_argnames="return_valid")
invert_homography = jax.jit(jaxtex.invert_homography)
normalize_homography = jax.jit(jaxtex.normalize_homography)
orient_homography = jax.jit(jaxtex.orient_homography)
quad_is_valid = jax.jit(jaxtex.quad_is_valid)
homography_jacobian = jax.jit(jaxtex.homography_jacobian)
# square_to_quad and its Jacobian (3, 3, 4, 2) w.r.t. the quad, over a batch of quads.
_value_and_jac = jax.jit(jax.vmap(lambda q: (jaxtex.square_to_quad(q), jax.jacfwd(jaxtex.square_to_quad)(q))))

# The parameter square's corners, in the order `square_to_quad` maps them.
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])

# Non-square, non-affine fixtures: a 10 × 6 px rectangle (an image's extent)
# and convex quads that are not parallelograms.
RECT = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 6.0], [0.0, 6.0]])
QUAD = np.array([[2.0, 1.0], [9.0, 2.0], [8.5, 7.0], [1.0, 6.0]])
DST_QUAD = np.array([[1.0, 2.0], [12.0, 1.0], [11.0, 9.0], [2.0, 7.5]])
H_TRUE = np.array([[1.1, 0.2, 3.0], [-0.1, 0.9, 2.0], [0.004, -0.003, 1.0]])
# Dyadic entries: w = u/16 − v/32 + 1 is exact, so (0, 32) lies exactly on the horizon w = 0.
H_DYADIC = np.array([[1.125, 0.25, 3.0], [-0.125, 0.875, 2.0], [0.0625, -0.03125, 1.0]])
HORIZON_POINT = np.array([0.0, 32.0])
N_PTS = 6  # every point set of the DLT has this many points, so compiled code is reused
PTS = np.random.default_rng(0).uniform([0, 0], [10, 6], size=(N_PTS, 2))
WEIGHTS = np.random.default_rng(1).uniform(0.5, 2.0, size=N_PTS)


def np_apply(H, points):
    """(x, y) = (H₀·p / H₂·p, H₁·p / H₂·p), p = (u, v, 1): the definition, in numpy float64."""
    points = np.asarray(points, np.float64)
    p = np.concatenate([points, np.ones(points.shape[:-1] + (1,))], axis=-1)
    q = p @ np.asarray(H, np.float64).T
    return q[..., :2] / q[..., 2:]


def np_w(H, points):
    """The homogeneous coordinate w = H₂·(u, v, 1) (its sign says front or behind)."""
    points = np.asarray(points, np.float64)
    H = np.asarray(H, np.float64)
    return points @ H[2, :2] + H[2, 2]


PTS_DST = np_apply(H_TRUE, PTS)


def _corner_system(quad):
    """The 8 × 8 system A h = b of `H [u v 1]ᵀ ∝ [x y 1]ᵀ` at the four corners,
    with h = (h00, h01, h02, h10, h11, h12, h20, h21) and h22 = 1."""
    A = np.zeros((8, 8))
    b = np.zeros(8)
    for k, ((u, v), (x, y)) in enumerate(zip(SQUARE, quad)):
        A[2 * k] = [u, v, 1, 0, 0, 0, -u * x, -v * x]
        A[2 * k + 1] = [0, 0, 0, u, v, 1, -u * y, -v * y]
        b[2 * k], b[2 * k + 1] = x, y
    return A, b


def reference_square_to_quad(quad):
    """`quad_from_square` by a float64 linear solve, and its Jacobian `(3, 3, 4, 2)`
    by implicit differentiation — independent of the closed form.

    Differentiating row 2k + c of A h = b (the one of corner k, coordinate c)
    by that coordinate: only b_r = x_k and A[r, 6:8] = −(u_k, v_k) x_k depend
    on it, so A ∂h = e_r (1 + u_k h20 + v_k h21) = e_r w_k.
    """
    quad = np.asarray(quad, np.float64)
    A, b = _corner_system(quad)
    h = np.linalg.solve(A, b)
    H = np.append(h, 1.0).reshape(3, 3)
    A_inv = np.linalg.inv(A)
    w = np_w(H, SQUARE)
    jac = np.zeros((9, 4, 2))
    for k in range(4):
        for c in range(2):
            jac[:8, k, c] = A_inv[:, 2 * k + c] * w[k]
    return H, jac.reshape(3, 3, 4, 2)


def proportional_to_identity(M, *, atol):
    """M = c·I with c > 0 (an *oriented* identity: −I would be the antipodal map)."""
    M = np.asarray(M, np.float64)
    assert M[2, 2] > 0, f"expected a positive multiple of I, got {M}"
    np.testing.assert_allclose(M / M[2, 2], np.eye(3), atol=atol)


# --- Per-function cases: eager vs jit, vmap vs loop, dtypes, gradients --------
#
# Each case is (function, float64 arguments), every argument floating point.
# The functions are the same objects in every test, so `jax.jit` of one is
# traced and compiled once for all the tests that use its shapes.

NOISY_DST = PTS_DST + np.random.default_rng(2).normal(0, 0.05, PTS.shape)  # σ = 0.05 px

CASES = {
    "square_to_quad": (jaxtex.square_to_quad, (QUAD,)),
    "quad_to_square": (jaxtex.quad_to_square, (QUAD,)),
    "quad_to_quad": (jaxtex.quad_to_quad, (RECT, DST_QUAD)),
    "homography_from_points": (jaxtex.homography_from_points, (PTS, PTS_DST)),
    "homography_from_points_weighted": (
        lambda s, d, w: jaxtex.homography_from_points(s, d, weights=w),
        (PTS, NOISY_DST, WEIGHTS),
    ),
    "apply_homography": (jaxtex.apply_homography, (H_TRUE, PTS.reshape(2, 3, 2))),
    "apply_homography_valid": (
        lambda H, p: jaxtex.apply_homography(H, p, return_valid=True),
        (H_TRUE, PTS.reshape(2, 3, 2)),
    ),
    "invert_homography": (jaxtex.invert_homography, (H_TRUE,)),
    "normalize_homography": (jaxtex.normalize_homography, (2.5 * H_TRUE,)),
    "orient_homography": (jaxtex.orient_homography, (-3.0 * H_TRUE, PTS)),
    "orient_homography_weighted": (
        lambda H, p, w: jaxtex.orient_homography(H, p, weights=w),
        (-3.0 * H_TRUE, PTS, WEIGHTS),
    ),
    "quad_is_valid": (jaxtex.quad_is_valid, (QUAD,)),
    "homography_jacobian": (jaxtex.homography_jacobian, (H_TRUE, PTS.reshape(2, 3, 2))),
}
JITTED = {name: jax.jit(fn) for name, (fn, _) in CASES.items()}


def _float_leaves(tree):
    """The floating-point outputs (drops the validity mask of `return_valid`, a quad's flag)."""
    return [x for x in jax.tree_util.tree_leaves(tree) if jnp.issubdtype(x.dtype, jnp.floating)]


@pytest.mark.parametrize("name", list(CASES))
def test_eager_matches_jit(name):
    fn, args = CASES[name]
    if name == "quad_is_valid":  # a boolean: compared exactly
        with jax.disable_jit():
            eager = fn(*args)
        assert bool(eager) and bool(JITTED[name](*args)) == bool(eager)
    else:
        assert_eager_matches_jit(fn, *args, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", list(CASES))
def test_vmap_matches_loop(name):
    _, args = CASES[name]
    rng = np.random.default_rng(3)
    # Three elements: the case's arguments and two copies with every entry
    # moved by up to 1 % (quads stay valid, points in front, H invertible).
    moved = [[a * (1 + 0.01 * rng.uniform(-1, 1, a.shape)) for a in args] for _ in range(2)]
    batched = tuple(np.stack(elements) for elements in zip(args, *moved))
    if name == "quad_is_valid":
        batch = jax.vmap(JITTED[name])(*batched)
        loop = np.stack([JITTED[name](*(a[i] for a in batched)) for i in range(3)])
        np.testing.assert_array_equal(batch, loop)
        assert batch.all()
    else:
        assert_vmap_matches_loop(JITTED[name], *batched, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", list(CASES))
def test_dtype_in_is_dtype_out(name):
    # x64 is enabled for the whole process: float32 must still stay float32,
    # and float64 float64; the float32 result is the float64 one, rounded.
    _, args = CASES[name]
    out64 = JITTED[name](*args)
    out32 = JITTED[name](*(a.astype(np.float32) for a in args))
    for x32, x64 in zip(_float_leaves(out32), _float_leaves(out64)):
        assert_dtype(x64, np.float64)
        assert_dtype(x32, np.float32)
        np.testing.assert_allclose(x32, x64, rtol=1e-4, atol=1e-4)
    assert len(_float_leaves(out64)) == (name != "quad_is_valid")
    for x32, x64 in zip(jax.tree_util.tree_leaves(out32), jax.tree_util.tree_leaves(out64)):
        if x64.dtype == bool:  # validity flags: the same in both precisions
            assert x32.dtype == bool
            np.testing.assert_array_equal(x32, x64)


def _packed(*arrays):
    """One flat float64 vector of several arrays, and its inverse: a single
    gradient (one compilation) checks the derivatives with respect to all of them."""
    shapes = [np.shape(a) for a in arrays]
    sizes = np.cumsum([0] + [int(np.prod(s)) for s in shapes])

    def unpack(z):
        return [z[a:b].reshape(s) for a, b, s in zip(sizes[:-1], sizes[1:], shapes)]

    return np.concatenate([np.ravel(a) for a in arrays]), unpack


def _loss(name):
    """A scalar of the case's float outputs with random weights (so that no part
    of the gradient cancels in the sum), as a function of all its arguments
    packed into one vector. It calls the case's jitted function, so that the
    finite differences run code compiled once for all tests; only its
    gradient is compiled here."""
    _, args = CASES[name]
    z, unpack = _packed(*args)
    shapes = [x.shape for x in _float_leaves(jax.eval_shape(JITTED[name], *args))]
    rs = [np.random.default_rng(4).normal(size=shape) for shape in shapes]

    def loss(z):
        return sum(jnp.sum(x * r) for x, r in zip(_float_leaves(JITTED[name](*unpack(z))), rs))

    return loss, z, unpack


# The validity flag has no gradient; orient's is that of normalize (the sign
# is locally constant); apply_homography's is that of apply_homography_valid,
# and the unweighted DLT's that of the weighted one (with weights 1).
GRAD_CASES = [name for name in CASES if name not in ("quad_is_valid", "orient_homography", "apply_homography",
                                                     "homography_from_points")]  # fmt: skip
LOSSES = {name: _loss(name) for name in GRAD_CASES}


@pytest.mark.parametrize("name", GRAD_CASES + ["homography_from_points_weighted_exact"])
def test_gradients_match_finite_differences(name):
    # With respect to all the case's arguments at once.
    if name == "homography_from_points_weighted_exact":
        # Exact correspondences, where the smallest eigenvalue of AᵀA is 0 (the
        # same compiled loss as the noisy case, at another point).
        loss, _, unpack = LOSSES["homography_from_points_weighted"]
        z, _ = _packed(PTS, PTS_DST, WEIGHTS)
    else:
        loss, z, unpack = LOSSES[name]
    assert_grad_matches_fd(loss, z, rtol=1e-6, atol=1e-7)
    grads = unpack(jax.grad(loss)(z))
    if name == "homography_from_points_weighted_exact":
        # Exact correspondences fit whatever their weights.
        assert np.abs(grads.pop()).max() < 1e-12
    # Not vacuous: every argument matters (orient: only through its H).
    for grad in grads[:1] if name.startswith("orient") else grads:
        assert np.abs(grad).max() > 1e-3


def test_dlt_gradient_with_respect_to_a_zero_weight():
    # A zero weight drops a point; the derivative there is the one-sided one
    # and finite (no √weight in the derivative, whose slope is infinite at 0).
    loss, z, unpack = LOSSES["homography_from_points_weighted"]
    k = z.size - N_PTS + 2  # the weight of point 2
    z = z.copy()
    z[k] = 0.0
    grad = np.asarray(jax.grad(loss)(z))
    assert np.all(np.isfinite(grad))
    step = 1e-6
    e = np.zeros(z.size)
    e[k] = step
    # Second-order one-sided difference: (−3f(0) + 4f(h) − f(2h)) / 2h.
    one_sided = (-3 * loss(z) + 4 * loss(z + e) - loss(z + 2 * e)) / (2 * step)
    np.testing.assert_allclose(grad[k], one_sided, rtol=1e-5)
    assert abs(grad[k]) > 1e-3
    # The point is dropped: moving it anywhere changes nothing, to the value or the other derivatives.
    src, dst, weights = unpack(z)
    assert weights[2] == 0
    moved_src, moved_dst = np.array(src), np.array(dst)
    moved_src[2], moved_dst[2] = [-50.0, 70.0], [1e3, 3.0]
    fn = JITTED["homography_from_points_weighted"]
    np.testing.assert_allclose(fn(moved_src, moved_dst, weights), fn(src, dst, weights), atol=1e-12)
    np.testing.assert_array_equal(unpack(grad)[0][2], [0.0, 0.0])
    np.testing.assert_array_equal(unpack(grad)[1][2], [0.0, 0.0])


# --- Conventions ---------------------------------------------------------------


def test_square_to_quad_maps_the_corners_in_order():
    H = square_to_quad(QUAD)
    assert float(H[2, 2]) == 1.0
    mapped, valid = apply_homography(H, SQUARE, return_valid=True)
    np.testing.assert_allclose(mapped, QUAD, atol=1e-13)
    assert valid.all()
    # A homography keeps incidence: the square's centre, where its diagonals
    # cross, goes to where the quad's diagonals cross.
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = QUAD
    t = np.linalg.solve([[x2 - x0, x1 - x3], [y2 - y0, y1 - y3]], [x1 - x0, y1 - y0])[0]
    centre = QUAD[0] + t * (QUAD[2] - QUAD[0])
    np.testing.assert_allclose(apply_homography(H, np.array([0.5, 0.5])), centre, atol=1e-13)
    # And the inverse takes the quad back to the square, its points in front.
    back, valid = apply_homography(quad_to_square(QUAD), QUAD, return_valid=True)
    np.testing.assert_allclose(back, SQUARE, atol=1e-13)
    assert valid.all()


def test_square_to_quad_equals_the_independent_solve():
    H_ref, jac_ref = reference_square_to_quad(QUAD)
    H, jac = _value_and_jac(QUAD[None])
    np.testing.assert_allclose(H[0], H_ref, atol=1e-13)
    np.testing.assert_allclose(jac[0], jac_ref, atol=1e-12)


def test_reference_solve_derivative_is_right():
    # The oracle's own implicit derivative against finite differences of its solve.
    _, jac = reference_square_to_quad(QUAD)
    for i, j in [(0, 0), (0, 2), (1, 1), (2, 0), (2, 1)]:
        fd = numerical_grad(lambda q: reference_square_to_quad(q)[0][i, j], QUAD)
        np.testing.assert_allclose(jac[i, j], fd, atol=1e-8)


def test_quad_to_quad_maps_src_corners_to_dst_corners():
    H = quad_to_quad(RECT, DST_QUAD)
    mapped, valid = apply_homography(H, RECT, return_valid=True)
    np.testing.assert_allclose(mapped, DST_QUAD, atol=1e-12)
    assert valid.all() and float(H[2, 2]) == 1.0
    # dst_from_src composes through the square: dst_from_square @ square_from_src.
    np.testing.assert_allclose(
        H, normalize_homography(square_to_quad(DST_QUAD) @ quad_to_square(RECT)), atol=1e-13
    )


def test_closed_form_equals_dlt_at_four_points():
    # The DLT of the four corner correspondences is the closed form (an oracle
    # both ways: a different algorithm for the same unique homography). With
    # weights the DLT takes its general path (least squares); without, at
    # N = 4, it is the closed form itself.
    weighted = JITTED["homography_from_points_weighted"]
    for src, dst, closed_form in [
        (SQUARE, QUAD, square_to_quad(QUAD)),
        (RECT, DST_QUAD, quad_to_quad(RECT, DST_QUAD)),
        (QUAD, SQUARE, quad_to_square(QUAD)),
    ]:
        np.testing.assert_allclose(weighted(src, dst, np.full(4, 0.7)), closed_form, atol=1e-12)
        np.testing.assert_allclose(homography_from_points(src, dst), closed_form, atol=1e-12)


def test_dlt_recovers_an_exact_homography():
    H = homography_from_points(PTS, PTS_DST)
    np.testing.assert_allclose(H, H_TRUE, atol=1e-12)
    assert float(H[2, 2]) == 1.0


@pytest.mark.parametrize("batch", [(), (1,), (3, 1, 2)])
def test_apply_homography_accepts_any_leading_shape(batch):
    p = PTS.ravel()[: int(np.prod(batch)) * 2].reshape(batch + (2,))
    out, valid = apply_homography(H_TRUE, p, return_valid=True)
    assert out.shape == p.shape and valid.shape == batch and valid.all()
    np.testing.assert_allclose(out, np_apply(H_TRUE, p), atol=1e-13)
    jac = homography_jacobian(H_TRUE, p)
    assert jac.shape == batch + (2, 2)
    np.testing.assert_allclose(jac.reshape(-1, 2, 2)[-1], homography_jacobian(H_TRUE, p.reshape(-1, 2)[-1]))


# --- Cross-checks: kornia and scikit-image --------------------------------------
#
# Both use our convention: points are (x, y) = (column, row), homographies
# act on column vectors and map src to dst (`dst_from_src`), so the matrices
# compare entry by entry without transposes or axis swaps. Neither orients H:
# both scale it to H[2, 2] = +1, where we keep the sign that puts the source
# points in front; so ours = sign(ours[2, 2]) · theirs. The tests first check
# the convention by mapping points through *their* matrix with *their* code.
#
# A homography that keeps its source points in front while sending the
# source origin behind: its H[2, 2] is −1 (w = 0.01 x + 0.002 y − 1 > 0 for x ≥ 150).
H_BEHIND = np.array([[2.0, 0.1, 5.0], [0.2, 1.5, -3.0], [0.01, 0.002, -1.0]])
RECT_BEHIND = np.array([[150.0, 0.0], [300.0, 0.0], [300.0, 100.0], [150.0, 100.0]])
PTS_BEHIND = np.random.default_rng(6).uniform([150, 0], [300, 100], size=(N_PTS, 2))

# Three quad pairs, the last with H[2, 2] = −1.
KORNIA_SRC = np.stack([RECT, QUAD, RECT_BEHIND])
KORNIA_DST = np.stack([DST_QUAD, DST_QUAD + [[0.5, 0.0], [0.0, 0.3], [-0.4, 0.2], [0.1, -0.6]],
                       np_apply(H_BEHIND, RECT_BEHIND)])  # fmt: skip


def _torch(a):
    return torch.tensor(np.asarray(a, np.float64))


def test_kornia_get_perspective_transform():
    theirs = get_perspective_transform(_torch(KORNIA_SRC), _torch(KORNIA_DST)).numpy()
    # Their convention, by their own point mapping: src (x, y) goes to dst (x, y).
    mapped = transform_points(_torch(theirs), _torch(KORNIA_SRC)).numpy()
    np.testing.assert_allclose(mapped, KORNIA_DST, atol=1e-9)
    ours = np.asarray(jax.vmap(quad_to_quad)(KORNIA_SRC, KORNIA_DST))
    np.testing.assert_array_equal(np.sign(ours[:, 2, 2]), [1, 1, -1])
    np.testing.assert_allclose(ours, np.sign(ours[:, 2:, 2:]) * theirs, atol=1e-9)
    np.testing.assert_allclose(ours[2], H_BEHIND, atol=1e-12)


@pytest.mark.parametrize("solver", ["lu", "svd"])
def test_kornia_find_homography_dlt_exact(solver):
    src = np.stack([PTS, PTS + [[1.0, -0.5]], PTS_BEHIND])
    stretched = H_TRUE @ np.diag([1.0, 1.2, 1.0])
    dst = np.stack([PTS_DST, np_apply(stretched, src[1]), np_apply(H_BEHIND, PTS_BEHIND)])
    weights = np.stack([np.ones(N_PTS), WEIGHTS, WEIGHTS[::-1]])
    theirs = find_homography_dlt(_torch(src), _torch(dst), _torch(weights), solver=solver).numpy()
    np.testing.assert_allclose(transform_points(_torch(theirs), _torch(src)).numpy(), dst, atol=1e-8)
    ours = np.asarray(jax.vmap(JITTED["homography_from_points_weighted"])(src, dst, weights))
    np.testing.assert_array_equal(np.sign(ours[:, 2, 2]), [1, 1, -1])
    np.testing.assert_allclose(ours, np.sign(ours[:, 2:, 2:]) * theirs, atol=1e-8)


def test_kornia_find_homography_dlt_noisy():
    # On noisy data the two normalized DLTs solve slightly different problems
    # (kornia scales to mean distance √2, Hartley's first choice; we use the
    # RMS distance, as scikit-image does): the fits agree to well within the noise.
    theirs = find_homography_dlt(_torch(PTS[None]), _torch(NOISY_DST[None]), solver="svd")[0].numpy()
    ours = np.asarray(homography_from_points(PTS, NOISY_DST))
    assert np.abs(np_apply(ours, PTS) - np_apply(theirs, PTS)).max() < 2e-3  # noise σ = 0.05 px


def test_skimage_projective_transform():
    # scikit-image 0.26 estimates with the class method `from_estimate` (the
    # method `estimate` is deprecated); `.params` is dst_from_src on (x, y).
    for src, dst in zip(KORNIA_SRC, KORNIA_DST):
        tform = ProjectiveTransform.from_estimate(src, dst)
        assert tform, f"scikit-image failed: {tform}"
        np.testing.assert_allclose(tform(src), dst, atol=1e-8)  # their convention, by their mapping
        ours = np.asarray(quad_to_quad(src, dst))
        np.testing.assert_allclose(ours, np.sign(ours[2, 2]) * tform.params, atol=1e-8)
        # Their inverse, given our orientation, is ours.
        inv = np.asarray(invert_homography(ours))
        theirs_inv = np.sign(ours[2, 2]) * tform.inverse.params
        np.testing.assert_allclose(inv, normalize_homography(theirs_inv), atol=1e-8)
        # Our matrix in their class maps points as our apply does.
        grid = src.mean(axis=0) + 0.3 * (src - src.mean(axis=0))
        np.testing.assert_allclose(ProjectiveTransform(matrix=ours)(grid), apply_homography(ours, grid),
                                   atol=1e-9)  # fmt: skip


def test_skimage_dlt_on_noisy_points():
    # scikit-image's DLT is Hartley's with the RMS scaling, the same
    # least-squares problem as ours: equal to rounding, also on noisy data.
    tform = ProjectiveTransform.from_estimate(PTS, NOISY_DST)
    np.testing.assert_allclose(homography_from_points(PTS, NOISY_DST), tform.params, atol=1e-11)
    # With the origin behind, theirs is −ours.
    dst = np_apply(H_BEHIND, PTS_BEHIND)
    tform = ProjectiveTransform.from_estimate(PTS_BEHIND, dst)
    np.testing.assert_allclose(homography_from_points(PTS_BEHIND, dst), -tform.params, atol=1e-10)


# --- Hard case: the affine/projective switch (Δx3 = Δy3 = 0) -------------------

# A parallelogram that is not axis-aligned (Δy2 ≠ 0, so ∂a13/∂x0 = Δy2/D ≠ 0).
PARALLELOGRAM = np.array([[1.0, 2.0], [7.0, 3.0], [9.0, 8.0], [3.0, 7.0]])
# Moving corner 2 by ε·(1, 0.7) makes Δx3 = ε, Δy3 = 0.7 ε.
EPSILONS = np.array([s * 10.0**-k for k in (15, 12, 9, 6, 3) for s in (1, -1)])


def test_parallelogram_is_at_the_switch():
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = PARALLELOGRAM
    assert x0 - x1 + x2 - x3 == 0 and y0 - y1 + y2 - y3 == 0


def test_affine_point_values_and_gradients_equal_the_independent_solve():
    H, jac = _value_and_jac(PARALLELOGRAM[None])
    H_ref, jac_ref = reference_square_to_quad(PARALLELOGRAM)
    np.testing.assert_allclose(H[0], H_ref, atol=1e-14)
    np.testing.assert_array_equal(H[0, 2], [0, 0, 1])  # affine: exactly
    np.testing.assert_allclose(jac[0], jac_ref, atol=1e-13)
    # The derivative a `where` to the affine formula would get wrong (it gives 0):
    # a13 = H[2, 0] = |Δx3 Δx2; Δy3 Δy2| / D, so ∂a13/∂x0 = Δy2 / D.
    _, (x1, y1), (x2, y2), (x3, y3) = PARALLELOGRAM
    d = (x1 - x2) * (y3 - y2) - (x3 - x2) * (y1 - y2)
    np.testing.assert_allclose(jac[0, 2, 0, 0, 0], (y3 - y2) / d, rtol=1e-14)
    assert abs(jac[0, 2, 0, 0, 0]) > 0.01


def test_switch_is_continuous_on_both_sides():
    quads = np.repeat(PARALLELOGRAM[None], len(EPSILONS), axis=0)
    quads[:, 2] += EPSILONS[:, None] * [1.0, 0.7]
    delta_x3 = quads[:, 0, 0] - quads[:, 1, 0] + quads[:, 2, 0] - quads[:, 3, 0]
    assert np.all(np.sign(delta_x3) == np.sign(EPSILONS))  # off the switch, even at 1e-15, on its side
    H, jac = _value_and_jac(quads)
    H0, jac0 = _value_and_jac(PARALLELOGRAM[None])
    assert np.all(np.isfinite(H)) and np.all(np.isfinite(jac))
    # Lipschitz in ε through the switch, with a modest constant; 1e-14 covers rounding.
    dist_H = np.abs(H - H0).reshape(len(EPSILONS), -1).max(axis=1)
    dist_jac = np.abs(jac - jac0).reshape(len(EPSILONS), -1).max(axis=1)
    assert np.all(dist_H <= 2.0 * np.abs(EPSILONS) + 1e-14), dist_H
    assert np.all(dist_jac <= 2.0 * np.abs(EPSILONS) + 1e-13), dist_jac
    # And each side is the independent solve (values and derivatives).
    for q, h, j in zip(quads[-2:], H[-2:], jac[-2:]):
        H_ref, jac_ref = reference_square_to_quad(q)
        np.testing.assert_allclose(h, H_ref, atol=1e-13)
        np.testing.assert_allclose(j, jac_ref, atol=1e-12)
    assert np.abs(H[-1, 2, :2]).max() > 1e-5  # at ε = ±1e-3 the map is projective


# --- Hard case: pixel coordinates up to 10⁴ in float32 --------------------------

BIG_W, BIG_H = 10_000.0, 7_000.0  # a non-square 10⁴ px image
BIG_RECT = np.array([[0.0, 0.0], [BIG_W, 0.0], [BIG_W, BIG_H], [0.0, BIG_H]])


BIG_BATCH = 200  # problems per case: accuracy is a claim about many random problems, not a few


def _big_cases(n_points, seed=15, batch=BIG_BATCH, spread=0.1):
    """Float32 correspondences in a 10⁴ px image: the image's corners (plus
    interior points) and their images under homographies that move each
    corner by up to `spread` of the image size; dst computed in float64."""
    rng = np.random.default_rng(seed)
    src, dst = [], []
    for _ in range(batch):
        corners = BIG_RECT + rng.uniform(-spread, spread, (4, 2)) * [BIG_W, BIG_H]
        H = np.asarray(quad_to_quad(BIG_RECT, corners))
        s = np.concatenate([BIG_RECT, rng.uniform(0, 1, (n_points - 4, 2)) * [BIG_W, BIG_H]])
        src.append(s)
        dst.append(np_apply(H, s))
    return np.float32(src), np.float32(dst)


def _reprojection_errors(H, src, dst):
    """Max |H(src) − dst| in px of each problem, H applied in float32 (its own dtype)."""
    mapped = np.asarray(jax.vmap(apply_homography)(H, src), np.float64)
    return np.abs(mapped - dst.astype(np.float64)).max(axis=(1, 2))


def _reprojection_error(H, src, dst):
    return _reprojection_errors(H, src, dst).max()


def _svd_dlt_float32(src, dst):
    """The reference estimator, independent of jaxtex: Hartley's normalized DLT
    (centroid 0, RMS radius √2) by numpy's float32 SVD of A, what jaxtex computed
    before its null vector came from the normal matrix."""

    def similarity(points):
        centre = points.mean(axis=1, keepdims=True)
        scale = np.sqrt(2) / np.sqrt(((points - centre) ** 2).sum(axis=2).mean(axis=1))
        T = np.zeros((len(points), 3, 3), np.float32)
        T[:, 0, 0] = T[:, 1, 1] = scale
        T[:, :2, 2] = -scale[:, None] * centre[:, 0]
        T[:, 2, 2] = 1
        return T, (points - centre) * scale[:, None, None]

    (T_src, p), (T_dst, q) = similarity(src), similarity(dst)
    ph = np.concatenate([p, np.ones(p.shape[:2] + (1,), np.float32)], axis=2)
    zeros = np.zeros_like(ph)
    rows_x = np.concatenate([zeros, -ph, q[..., 1:2] * ph], axis=2)
    rows_y = np.concatenate([ph, zeros, -q[..., 0:1] * ph], axis=2)
    A = np.concatenate([rows_x, rows_y], axis=1).astype(np.float32)
    h = np.linalg.svd(A)[2][:, -1]
    return (np.linalg.inv(T_dst) @ h.reshape(-1, 3, 3) @ T_src).astype(np.float32)


@pytest.mark.parametrize("direction", ["forward", "backward"])
def test_large_coordinates_in_float32(direction):
    src4, dst4 = _big_cases(4)
    src12, dst12 = _big_cases(12)
    if direction == "backward":
        (src4, dst4), (src12, dst12) = (dst4, src4), (dst12, src12)
    H_4 = jax.vmap(quad_to_quad)(src4, dst4)
    H_4_dlt = jax.vmap(homography_from_points)(src4, dst4)  # the closed form, oriented
    H_12 = jax.vmap(homography_from_points)(src12, dst12)
    assert_dtype(H_4, np.float32)
    assert_dtype(H_12, np.float32)
    assert _reprojection_error(H_4, src4, dst4) < 1e-2
    assert _reprojection_error(H_4_dlt, src4, dst4) < 1e-2
    # (Regression: an `eigh` of AᵀA in float32 gave 0.0117 px here, the SVD of A 0.0049,
    # on the first 6 of these problems.)
    errors = _reprojection_errors(H_12, src12, dst12)
    assert errors.max() < 1e-2
    # As accurate as the SVD of A over all the problems, to one float32 ulp
    # of the coordinates (both sit at that floor): the normal matrix's
    # rounding (cond(A)²) is removed by refinement from per-point residuals.
    svd = _reprojection_errors(_svd_dlt_float32(src12, dst12), src12, dst12)
    ulp = float(np.spacing(np.float32(BIG_W)))
    assert errors.max() <= svd.max() + ulp, (errors.max(), svd.max())
    assert np.median(errors) <= np.median(svd) + ulp, (np.median(errors), np.median(svd))



def test_the_fits_svd_dlt_is_the_dlt():
    # `homography_by_svd`, the fits' start, solves the same normalized DLT:
    # equal to rounding in float64 (weights with a zero included), and in
    # float32 at 10⁴ px within the 0.01 px asked of the DLT (0.007 px here,
    # where the normal-matrix solve with refinement reaches 0.004).
    from jaxtex._projective import homography_by_svd

    rng = np.random.default_rng(5)
    src = rng.uniform(0, 640, (12, 2))
    dst = np_apply(H_TRUE, src) + rng.normal(0, 0.5, (12, 2))
    weights = rng.uniform(0.2, 2.0, 12)
    weights[3] = 0.0
    pair = jax.jit(lambda s, d, w: [f(s, d, weights=w) for f in (homography_by_svd, homography_from_points)])
    by_svd, by_moments = pair(src, dst, weights)
    np.testing.assert_allclose(by_svd, by_moments, rtol=1e-9, atol=1e-12)
    src12, dst12 = _big_cases(12)
    errors = _reprojection_errors(jax.jit(jax.vmap(homography_by_svd))(src12, dst12), src12, dst12)
    assert errors.max() < 1e-2

# --- Hard case: degenerate quads ------------------------------------------------

DEGENERATE = {
    "collinear_012": [[0.0, 0.0], [2.0, 0.0], [4.0, 0.0], [2.0, 3.0]],
    "collinear_123 (D = 0)": [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0]],
    "repeated": [[0.0, 0.0], [3.0, 0.0], [3.0, 0.0], [0.0, 2.0]],
    "all_equal": [[1.0, 1.0]] * 4,
    "bow_tie": [[0.0, 0.0], [3.0, 2.0], [3.0, 0.0], [0.0, 2.0]],
    "concave": [[0.0, 0.0], [4.0, 0.0], [1.0, 1.0], [0.0, 4.0]],
    "nearly_collinear": [[0.0, 0.0], [1.0, 1e-17], [2.0, 0.0], [1.0, 3.0]],
    "not_finite": [[0.0, 0.0], [3.0, 0.0], [3.0, np.nan], [0.0, 2.0]],
}
VALID = {
    "quad": QUAD,
    "mirrored (clockwise)": QUAD[::-1],
    "rect": RECT,
    "thin": [[0.0, 0.0], [1000.0, 0.0], [1000.0, 0.5], [0.0, 1.0]],
    "big": BIG_RECT,
}


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_quad_is_valid_flags_degenerate_quads(dtype):
    quads = np.array(list(DEGENERATE.values()) + list(VALID.values()), dtype)
    expected = [False] * len(DEGENERATE) + [True] * len(VALID)
    np.testing.assert_array_equal(jax.vmap(quad_is_valid)(quads), expected)
    # The starting corner does not matter.
    np.testing.assert_array_equal(jax.vmap(quad_is_valid)(np.roll(quads, 1, axis=1)), expected)


def test_singular_quad_gives_the_zero_matrix_with_zero_gradients():
    singular = np.array(DEGENERATE["collinear_123 (D = 0)"])
    H, jac = _value_and_jac(singular[None])
    np.testing.assert_array_equal(H[0], np.zeros((3, 3)))
    np.testing.assert_array_equal(jac[0], np.zeros((3, 3, 4, 2)))
    np.testing.assert_array_equal(quad_to_square(singular), np.zeros((3, 3)))
    np.testing.assert_array_equal(quad_to_quad(singular, QUAD), np.zeros((3, 3)))
    np.testing.assert_array_equal(quad_to_quad(QUAD, singular), np.zeros((3, 3)))
    loss, _, _ = LOSSES["quad_to_quad"]  # (its arguments: src and dst, flattened)
    for a, b in [(singular, DST_QUAD), (RECT, singular)]:
        z = np.concatenate([a.ravel(), b.ravel()])
        assert float(loss(z)) == 0.0
        np.testing.assert_array_equal(jax.grad(loss)(z), np.zeros(16))
    # The zero matrix maps nothing: every point is invalid, and finite.
    mapped, valid = apply_homography(H[0], SQUARE, return_valid=True)
    np.testing.assert_array_equal(mapped, np.zeros((4, 2)))
    assert not valid.any()


def test_invert_singular_homography_is_zero():
    rank2 = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]])
    grad = jax.jit(jax.grad(lambda h: jnp.sum(jaxtex.invert_homography(h) * H_TRUE)))
    for H in (rank2, np.zeros((3, 3))):
        np.testing.assert_array_equal(invert_homography(H), np.zeros((3, 3)))
        np.testing.assert_array_equal(grad(H), np.zeros((3, 3)))


def test_inverse_is_oriented_also_for_negative_determinant():
    mirror = H_TRUE @ np.diag([-1.0, 1.0, 1.0])  # det < 0, so adj(H) = −|det| H⁻¹
    for H in (H_TRUE, mirror, -H_TRUE, -mirror):
        proportional_to_identity(invert_homography(H) @ H, atol=1e-13)
    np.testing.assert_allclose(invert_homography(-H_TRUE), -np.asarray(invert_homography(H_TRUE)), atol=1e-14)


def test_quad_to_square_is_minus_one_at_the_corner_when_the_origin_is_behind():
    # A trapezoid whose sides meet at y = 87.5, between the origin and the
    # quad: quad_to_square's origin is beyond the horizon, its H[2, 2] is −1,
    # and the quad's own points are still in front.
    trapezoid = np.array([[100.0, 150.0], [200.0, 150.0], [160.0, 100.0], [140.0, 100.0]])
    assert quad_is_valid(trapezoid)
    H = quad_to_square(trapezoid)
    assert float(H[2, 2]) == -1.0
    mapped, valid = apply_homography(H, trapezoid, return_valid=True)
    np.testing.assert_allclose(mapped, SQUARE, atol=1e-12)
    assert valid.all()


# --- Orientation -----------------------------------------------------------------


def test_minus_h_maps_alike_but_with_opposite_validity():
    H = H_DYADIC
    # Points on both sides of the horizon w = 0, and one exactly on it.
    pts = np.concatenate([PTS, [[-100.0, 0.0], [0.0, 100.0], [-30.0, -5.0]], HORIZON_POINT[None]])
    w = np_w(H, pts)
    assert (w > 0).any() and (w < 0).any() and w[-1] == 0
    p, valid = apply_homography(H, pts, return_valid=True)
    q, valid_neg = apply_homography(-H, pts, return_valid=True)
    np.testing.assert_allclose(p, q, atol=1e-12)
    np.testing.assert_array_equal(valid, w > 0)
    np.testing.assert_array_equal(valid_neg, w < 0)
    np.testing.assert_allclose(p[:-1], np_apply(H, pts[:-1]), rtol=1e-12)
    # At infinity: finite (zero) coordinates, invalid for both, finite gradients.
    np.testing.assert_array_equal(p[-1], [0.0, 0.0])
    assert not valid[-1] and not valid_neg[-1]
    grad = jax.jit(jax.grad(lambda h, x: jnp.sum(jaxtex.apply_homography(h, x)), argnums=(0, 1)))
    grad = grad(H, HORIZON_POINT)
    assert all(np.all(np.isfinite(g)) for g in grad)


def test_dlt_is_oriented_whatever_sign_the_null_vector_has(monkeypatch):
    # The null vector's sign is the solver's choice (h₉ > 0 in the normalized
    # frame). Force both signs (each trace is fresh, so it uses the patched
    # function: the undecorated DLT, which `compile_once` would cache): each
    # gives the same H, with the source points in front, although their raw
    # vectors are opposite.
    from jaxtex import _projective

    null_vector = _projective._weighted_null_vector
    raw = {False: [], True: []}
    for flip in (False, True):

        def with_sign(p, q, w, flip=flip):
            h = -null_vector(p, q, w) if flip else null_vector(p, q, w)
            jax.debug.callback(lambda v, flip=flip: raw[flip].append(np.asarray(v)), h)
            return h

        monkeypatch.setattr(_projective, "_weighted_null_vector", with_sign)
        fresh = jax.jit(lambda s, d: jaxtex.homography_from_points.__wrapped__(s, d))
        for src, H_ref in [(PTS, H_TRUE), (PTS_BEHIND, H_BEHIND)]:
            H = fresh(src, np_apply(H_ref, src))
            np.testing.assert_allclose(H, H_ref, atol=1e-11)
            assert np.all(np_w(H, src) > 0) and abs(float(H[2, 2])) == 1.0
    jax.effects_barrier()
    # The same two problems, solved from raw vectors of opposite signs.
    assert len(raw[False]) == len(raw[True]) == 2
    np.testing.assert_allclose(raw[True], -np.asarray(raw[False]), atol=1e-12)


def test_dlt_keeps_the_sign_that_puts_the_points_in_front():
    dst = np_apply(H_BEHIND, PTS_BEHIND)
    H = homography_from_points(PTS_BEHIND, dst)
    assert float(H[2, 2]) == -1.0  # not +1: that would put every source point behind
    np.testing.assert_allclose(H, H_BEHIND, atol=1e-11)
    assert np.all(np_w(H, PTS_BEHIND) > 0)


def test_orient_and_normalize():
    H = np.asarray(quad_to_quad(RECT, DST_QUAD))
    for scale in (1.0, 0.01, -7.0):
        np.testing.assert_allclose(orient_homography(scale * H, RECT), H, atol=1e-13)
        np.testing.assert_allclose(orient_homography(scale * H_BEHIND, PTS_BEHIND), H_BEHIND, atol=1e-13)
    # A weighted majority decides for points on both sides of the horizon.
    pts = np.array([[1.0, 1.0], [-100.0, 0.0]])
    assert np_w(H_DYADIC, pts)[0] > 0 > np_w(H_DYADIC, pts)[1]
    orient_weighted = JITTED["orient_homography_weighted"]
    np.testing.assert_array_equal(orient_weighted(-H_DYADIC, pts, np.array([2.0, 1.0])), H_DYADIC)
    np.testing.assert_array_equal(orient_weighted(H_DYADIC, pts, np.array([1.0, 2.0])), -H_DYADIC)
    # normalize: a positive factor to H[2, 2] = ±1; Frobenius norm 1 where H[2, 2] = 0; zero stays zero.
    np.testing.assert_allclose(normalize_homography(-4.0 * H_BEHIND), -H_BEHIND, atol=1e-14)
    at_infinity = np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 3.0], [1.0, 1.0, 0.0]])
    n = np.asarray(normalize_homography(at_infinity))
    np.testing.assert_allclose(n, at_infinity / np.linalg.norm(at_infinity), atol=1e-15)
    np.testing.assert_array_equal(normalize_homography(np.zeros((3, 3))), np.zeros((3, 3)))
    grad = jax.jit(jax.grad(lambda h: jnp.sum(jaxtex.normalize_homography(h) * H_TRUE)))
    assert np.all(np.isfinite(grad(np.zeros((3, 3))))) and np.all(np.isfinite(grad(at_infinity)))


# --- homography_jacobian ----------------------------------------------------------


def test_homography_jacobian_equals_autodiff():
    # Points in front, behind (w < 0: the projective formula still holds) and one at w = 0.
    H = H_DYADIC
    pts = np.concatenate([PTS[:5], [[-100.0, 0.0], [0.0, 100.0]], HORIZON_POINT[None]]).reshape(2, 4, 2)
    jac = np.asarray(homography_jacobian(H, pts))
    assert jac.shape == (2, 4, 2, 2)
    auto = jax.jit(jax.vmap(jax.vmap(jax.jacfwd(lambda p: jaxtex.apply_homography(H, p)))))(pts)
    np.testing.assert_allclose(jac, auto, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(jac[1, 3], np.zeros((2, 2)))  # w = 0
    assert np.abs(jac[0]).max() > 0.1


# --- Bad input ---------------------------------------------------------------------


@pytest.mark.parametrize("wrap", [lambda f: f, jax.jit], ids=["eager", "jit"])
def test_bad_input_is_refused_with_a_clear_message(wrap):
    quad, H, pts = jnp.asarray(QUAD), jnp.asarray(H_TRUE), jnp.asarray(PTS)
    with pytest.raises(ValueError, match=r"`quad` must have shape \(4, 2\), got shape \(3, 2\)"):
        wrap(jaxtex.square_to_quad)(quad[:3])
    with pytest.raises(ValueError, match=r"`quad` must have shape \(4, 2\), got shape \(2, 4\)"):
        wrap(jaxtex.quad_to_square)(quad.T[:, :4])
    with pytest.raises(ValueError, match=r"`dst_quad` must have shape \(4, 2\), got shape \(4, 3\)"):
        wrap(jaxtex.quad_to_quad)(quad, jnp.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"`src_quad` must have shape \(4, 2\), got shape \(3, 2\)"):
        wrap(jaxtex.quad_to_quad)(quad[:3], quad)
    with pytest.raises(ValueError, match=r"`quad` must have shape \(4, 2\), got shape \(1, 4, 2\)"):
        wrap(jaxtex.quad_is_valid)(quad[None])
    with pytest.raises(ValueError, match=r"needs N >= 4 correspondences, got N = 3"):
        wrap(jaxtex.homography_from_points)(pts[:3], pts[:3])
    with pytest.raises(ValueError, match=r"`dst` must have shape \(6, 2\), got shape \(5, 2\)"):
        wrap(jaxtex.homography_from_points)(pts, pts[:5])
    with pytest.raises(ValueError, match=r"`src` must have shape \(n, 2\), got shape \(6, 3\)"):
        wrap(jaxtex.homography_from_points)(jnp.zeros((6, 3)), pts)
    with pytest.raises(ValueError, match=r"`weights` must have shape \(6,?\), got shape \(5,\)"):
        wrap(jaxtex.homography_from_points)(pts, pts, weights=jnp.ones(5))
    with pytest.raises(ValueError, match=r"`H` must have shape \(3, 3\), got shape \(2, 3\)"):
        wrap(jaxtex.apply_homography)(H[:2], pts)
    with pytest.raises(ValueError, match=r"`points` must have shape \(\.\.\., 2\), got shape \(6, 3\)"):
        wrap(jaxtex.apply_homography)(H, jnp.zeros((6, 3)))
    with pytest.raises(ValueError, match=r"`points` must have shape \(\.\.\., 2\), got shape \(\)"):
        wrap(jaxtex.homography_jacobian)(H, jnp.zeros(()))
    with pytest.raises(ValueError, match=r"`H` must have shape \(3, 3\), got shape \(9,\)"):
        wrap(jaxtex.invert_homography)(H.ravel())
    with pytest.raises(ValueError, match=r"`H` must have shape \(3, 3\), got shape \(1, 3, 3\)"):
        wrap(jaxtex.normalize_homography)(H[None])
    with pytest.raises(ValueError, match=r"`H` must have shape \(3, 3\), got shape \(3, 4\)"):
        wrap(jaxtex.orient_homography)(jnp.zeros((3, 4)), pts)
    with pytest.raises(ValueError, match=r"`weights` must have shape \(6,?\), got shape \(6, 1\)"):
        wrap(jaxtex.orient_homography)(H, pts, weights=jnp.ones((6, 1)))
    # Integer and half-precision arrays: refused, with the conversion to make.
    ints = np.array(QUAD, np.int32)
    for fn, args in [
        (jaxtex.square_to_quad, (ints,)),
        (jaxtex.quad_to_square, (ints,)),
        (jaxtex.quad_to_quad, (QUAD, ints)),
        (jaxtex.quad_is_valid, (ints,)),
        (jaxtex.homography_from_points, (ints, QUAD)),
        (CASES["homography_from_points_weighted"][0], (QUAD, QUAD, np.ones(4, np.int32))),
        (jaxtex.apply_homography, (np.eye(3, dtype=np.int32), PTS)),
        (jaxtex.apply_homography, (H_TRUE, ints)),
        (jaxtex.invert_homography, (np.eye(3, dtype=np.int32),)),
        (jaxtex.normalize_homography, (np.eye(3, dtype=np.int32),)),
        (jaxtex.orient_homography, (np.eye(3, dtype=np.int32), PTS)),
        (jaxtex.homography_jacobian, (H_TRUE, ints)),
    ]:
        with pytest.raises(TypeError, match=r"expected floating-point arrays, got dtype int32; convert"):
            wrap(fn)(*args)
    with pytest.raises(TypeError, match=r"half precision \(float16\) is not supported"):
        wrap(jaxtex.quad_to_quad)(QUAD.astype(np.float16), QUAD)
    with pytest.raises(TypeError, match=r"half precision \(float16\) is not supported"):
        wrap(jaxtex.apply_homography)(H_TRUE, PTS.astype(np.float16))


# --- Properties (values drawn, shapes fixed) ----------------------------------------


@st.composite
def valid_quads(draw, size=50.0):
    """A convex quad: a non-square rectangle anywhere in [−100, 100]², each corner
    moved by up to a quarter of the side it lies on; validity still assumed."""
    x0, y0 = draw(st.floats(-100, 100)), draw(st.floats(-100, 100))
    w, h = draw(st.floats(1.0, size)), draw(st.floats(1.0, size))
    moves = np.array([[draw(st.floats(-0.25, 0.25)) for _ in range(2)] for _ in range(4)])
    quad = np.array([x0, y0]) + (SQUARE + moves) * [w, h]
    assume(bool(quad_is_valid(quad)))
    return quad


@jax.jit
def _round_trips(q):
    s = jaxtex.square_to_quad(q)
    inside = jnp.asarray(np.random.default_rng(8).uniform(0.05, 0.95, (5, 2)))
    mapped, valid = jaxtex.apply_homography(s, inside, return_valid=True)
    back, valid_back = jaxtex.apply_homography(jaxtex.invert_homography(s), mapped, return_valid=True)
    return jaxtex.quad_to_square(q) @ s, inside, back, valid & valid_back


@given(q=valid_quads())
def test_square_round_trips(q):
    product, inside, back, valid = _round_trips(q)
    proportional_to_identity(product, atol=1e-9)
    np.testing.assert_allclose(back, inside, atol=1e-9)
    assert valid.all()  # the square's interior maps in front, and back


@jax.jit
def _quad_pair_properties(a, b, c):
    ab, ba, bc, ac = (jaxtex.quad_to_quad(a, b), jaxtex.quad_to_quad(b, a), jaxtex.quad_to_quad(b, c),
                      jaxtex.quad_to_quad(a, c))  # fmt: skip
    return ab @ ba, jaxtex.normalize_homography(bc @ ab), ac, jaxtex.homography_from_points(a, b), ab


@given(a=valid_quads(), b=valid_quads(), c=valid_quads())
def test_quad_to_quad_inverse_composition_and_dlt(a, b, c):
    round_trip, composed, direct, dlt, ab = _quad_pair_properties(a, b, c)
    proportional_to_identity(round_trip, atol=1e-8)
    # c_from_a = c_from_b @ b_from_a, orientation included (both keep a's points in front).
    scale = np.abs(np.asarray(direct)).max()
    np.testing.assert_allclose(composed, direct, atol=1e-8 * scale)
    np.testing.assert_allclose(dlt, ab, atol=1e-8 * np.abs(np.asarray(ab)).max())
    np.testing.assert_allclose(apply_homography(ab, a), b, atol=1e-8)


@given(q=valid_quads(), shift=st.integers(0, 3), k=st.floats(0.1, 10.0), angle=st.floats(-3.2, 3.2))
def test_validity_is_invariant_under_similarities_and_corner_order(q, shift, k, angle):
    rotation = k * np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    moved = np.roll(q @ rotation.T + [3.0, -5.0], shift, axis=0)
    assert bool(quad_is_valid(moved)) and bool(quad_is_valid(moved[::-1]))
    # Swapping two neighbouring corners makes a bow-tie.
    assert not bool(quad_is_valid(moved[[1, 0, 2, 3]]))


def test_non_finite_homographies_and_points_map_to_invalid_points():
    # A NaN anywhere in H or a point, or an inf, makes the point invalid (not valid with NaN coordinates).
    points = jnp.asarray([[1.0, 2.0], [3.0, 4.0], [jnp.nan, 0.0], [jnp.inf, 1.0]])
    for entry in [(0, 1), (1, 2), (2, 0)]:
        H = jnp.eye(3).at[entry].set(jnp.nan)
        _, valid = apply_homography(H, points, return_valid=True)
        assert not np.any(np.asarray(valid)), entry
    _, valid = apply_homography(jnp.eye(3), points, return_valid=True)
    np.testing.assert_array_equal(np.asarray(valid), [True, True, False, False])


def test_an_affine_2x3_matrix_is_refused_with_how_to_make_it_3x3():
    with pytest.raises(ValueError, match=r"must have shape \(3, 3\), got shape \(2, 3\)\. For a 2×3 affine"):
        jaxtex.apply_homography(np.eye(3)[:2], np.zeros(2))
    with pytest.raises(ValueError, match=r"jnp\.vstack"):
        jaxtex.warp_backward(np.ones((4, 4, 1)), np.eye(3)[:2], (4, 4))


def test_normalization_stays_bounded_where_h22_is_within_rounding_of_zero():
    # The true H maps the source origin to infinity (H[2, 2] = 0); its DLT
    # estimate has a rounding-level H[2, 2], which must not be divided by.
    true = np.array([[1.0, 0.2, 5.0], [0.1, 1.1, -3.0], [0.01, 0.02, 0.0]])
    src = np.array([[10.0, 20.0], [40.0, 15.0], [35.0, 50.0], [5.0, 45.0], [25.0, 30.0], [18.0, 8.0]])
    dst = np.asarray(jaxtex.apply_homography(true, src))
    for dtype in (jnp.float32, jnp.float64):
        H = np.asarray(homography_from_points(jnp.asarray(src, dtype), jnp.asarray(dst, dtype)))
        assert np.abs(H).max() <= 1 + 1e-6, (dtype, H)
        mapped = np.asarray(jaxtex.apply_homography(H.astype(np.float64), src))
        np.testing.assert_allclose(mapped, dst, rtol=1e-3 if dtype == jnp.float32 else 1e-9)
    # Orientation kept: the unit-norm matrix has the sign of the input.
    tiny = jnp.asarray(true).at[2, 2].set(1e-18)
    for H in (tiny, -tiny):
        out = np.asarray(jaxtex.normalize_homography(H))
        np.testing.assert_allclose(np.linalg.norm(out), 1.0, rtol=1e-12)
        assert np.sign(out[0, 0]) == np.sign(float(H[0, 0]))
    # Genuine homographies with large translations keep H[2, 2] = 1.
    shift = jnp.asarray([[1.0, 0.0, 1e5], [0.0, 1.0, -1e5], [0.0, 0.0, 1.0]], jnp.float32)
    np.testing.assert_array_equal(np.asarray(jaxtex.normalize_homography(shift)), np.asarray(shift))


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_any_three_collinear_corners_give_the_zero_matrix(dtype):
    # Not only corners 1, 2, 3 (Heckbert's D = 0): any three collinear corners
    # leave no homography, and a rank-2 matrix would map a corner to a point.
    square = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]])
    for k in range(4):
        quad = square.copy()
        quad[k] = (quad[(k - 1) % 4] + quad[(k + 1) % 4]) / 2  # corner k on the line of its neighbours
        quad = jnp.asarray(quad, dtype)
        for H in (jaxtex.square_to_quad(quad), jaxtex.quad_to_square(quad),
                  jaxtex.quad_to_quad(quad, jnp.asarray(square, dtype)),
                  jaxtex.quad_to_quad(jnp.asarray(square, dtype), quad)):  # fmt: skip
            np.testing.assert_array_equal(np.abs(np.asarray(H)), 0, err_msg=f"corner {k}")
        assert not bool(jaxtex.quad_is_valid(quad))
    # The case: corners 0, 1, 3 on the line x + y = 16; its warp covers nothing.
    corners = jnp.asarray([[0.0, 0.0], [15.0, 0.0], [15.0, 15.0], [0.0, 15.0]], dtype)
    H = jaxtex.quad_to_quad(corners, jnp.asarray([[8.0, 8.0], [15.0, 1.0], [15.0, 15.0], [1.0, 15.0]], dtype))
    np.testing.assert_array_equal(np.abs(np.asarray(H)), 0)
    _, mask = jaxtex.warp_backward(jnp.ones((16, 16, 1), dtype), H, (16, 16), return_mask=True)
    assert float(jnp.max(mask)) == 0
    # Nearly collinear beyond rounding is a (thin) homography still.
    thin = jnp.asarray([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [2.0, 1.5 + 1e-2]], dtype)
    assert np.abs(np.asarray(jaxtex.square_to_quad(thin))).max() > 0
