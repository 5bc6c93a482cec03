"""The bilinear lookup's written-out derivative against the plain one, and its image-gradient formulations.

`_sampling.bilinear` differentiates by a hand-written JVP (slopes from the
gathered texels, the image tangent by `_cotangent.window_tangent`); the
reference here is JAX's own derivative of the same lookup, `interpolate`
over plain row gathers, whose transpose is one scatter-add per tap. Points
crowd a few texels (a magnification), the case the contention-safe
`"sorted"` formulation is for; every wrap, invalid points included.
"""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxtex
from jaxtex import _sampling
from jaxtex._work import TILE

HEIGHT, WIDTH, CHANNELS = 4, 5, 3
RNG = np.random.default_rng(20)
IMAGE = RNG.random((HEIGHT, WIDTH, CHANNELS))
# 60 points in the 2×2 texels around (1.5, 1.5), the rest anywhere, copies and margins included; two invalid.
CROWD = 1 + RNG.random((60, 2)) * 1.0
SPREAD = RNG.uniform(-7, 13, size=(20, 2))
XY = np.concatenate([CROWD, SPREAD, [[np.nan, 1.0], [2.0, np.inf]]])
VALID = np.all(np.isfinite(XY), axis=-1)
COTANGENT = RNG.normal(size=(len(XY), CHANNELS))
BORDER = np.array([0.25, -0.5, 0.75])
# The two ways `_cotangent.extended` pads (zeros; the mirror's whole extra period); the other wraps'
# gradients are checked against finite differences in test_sampling.py, through the same code.
WRAPS = ("border", "mirror")
FORMS = {"border": ("sorted",), "mirror": ("scatter", "sorted")}  # "scatter" with "border": test_sampling.py


def _plain(image, xy, border, wrap):
    """The lookup as `interpolate` over plain row gathers, derivatives by JAX."""
    rows = image.reshape(HEIGHT * WIDTH, CHANNELS)
    value, _ = _sampling.interpolate(
        lambda iy, ix: _sampling.take_rows(rows, iy * WIDTH + ix), xy[..., 0], xy[..., 1], jnp.asarray(VALID),
        HEIGHT, WIDTH, filter="bilinear", wrap=wrap, border=border,
    )  # fmt: skip
    return value


def _written_out(image, xy, border, wrap, image_gradient):
    value, _ = _sampling.remap_with_coverage(image, xy, jnp.asarray(VALID), filter="bilinear", wrap=wrap,
                                             border=border, image_gradient=image_gradient)  # fmt: skip
    return value


@jax.jit
def _gradients(image, xy, border):
    """Per wrap: the plain VJP and each formulation's, of (image, xy, border), at one cotangent."""
    out = {}
    for wrap in WRAPS:
        out[wrap, "plain"] = jax.vjp(lambda *a, wrap=wrap: _plain(*a, wrap), image, xy, border)[1](COTANGENT)
        for form in FORMS[wrap]:

            def f(*a, wrap=wrap, form=form):
                return _written_out(*a, wrap, form)

            out[wrap, form] = jax.vjp(f, image, xy, border)[1](COTANGENT)
    return out


@pytest.fixture(scope="module")
def gradients():
    with jax.enable_x64(True):
        return jax.device_get(_gradients(jnp.asarray(IMAGE), jnp.asarray(XY), jnp.asarray(BORDER)))


@pytest.mark.parametrize("wrap, form", [(wrap, form) for wrap in WRAPS for form in FORMS[wrap]])
def test_each_image_gradient_equals_the_plain_vjp_in_float64(gradients, wrap, form):
    for name, plain, ours in zip(("image", "xy", "border"), gradients[wrap, "plain"], gradients[wrap, form]):
        assert np.all(np.isfinite(ours)), name
        np.testing.assert_allclose(ours, plain, rtol=1e-12, atol=1e-12, err_msg=f"∂/∂{name}")


def test_the_sorted_form_matches_in_forward_mode_too():
    # Gauss-Newton fits use jvp / linearize: the "sorted" tangent itself, not only its transpose.
    with jax.enable_x64(True):
        primals = (jnp.asarray(IMAGE), jnp.asarray(XY), jnp.asarray(BORDER))
        tangents = tuple(jnp.asarray(RNG.normal(size=p.shape)) for p in primals)
        plain = jax.jit(lambda p, t: jax.jvp(lambda *a: _plain(*a, "repeat"), p, t)[1])(primals, tangents)
        ours = jax.jit(lambda p, t: jax.jvp(lambda *a: _written_out(*a, "repeat", "sorted"), p, t)[1])(
            primals, tangents
        )
        np.testing.assert_allclose(ours, plain, rtol=1e-12, atol=1e-12)


def test_warp_backward_takes_the_formulation_asked_for():
    # Traced only (no compile): the option reaches the lookup's reverse pass, and only its image part.
    def primitives(form, argnums):
        def loss(image, H):
            return jnp.sum(jaxtex.warp_backward(image, H, (24, 30), image_gradient=form) ** 2)

        jaxpr = jax.make_jaxpr(jax.grad(loss, argnums=argnums))(jnp.asarray(IMAGE, jnp.float32), jnp.eye(3))
        return set(re.findall(r"= ([\w-]+)\[", str(jaxpr)))

    assert {"platform_index", "sort", "scatter-add"} <= primitives("auto", 0)  # both forms, one lowered
    assert "sort" not in primitives("scatter", 0) and "scatter-add" in primitives("scatter", 0)
    assert not {"sort", "scatter-add"} & primitives("sorted", 1)  # ∂/∂H needs no scatter


def test_an_unknown_image_gradient_is_refused():
    with pytest.raises(ValueError, match="image_gradient"):
        jax.eval_shape(lambda im: jaxtex.warp_backward(im, np.eye(3), (2, 2), image_gradient="atomic"), IMAGE)


# The MIP filters' taps: a pyramid's texels gathered at per-point levels (`_sampling.take_slices`).
# Minifying footprints put many points on the coarse levels' few texels, the contended case.
MIP_TEXTURES = {1: RNG.random((8, 8, 1)), 3: RNG.random((8, 6, 3))}  # pairs of taps; one tap at a time
MIP_UV = RNG.uniform(-0.3, 1.3, size=(40, 2))
MIP_JACOBIAN = np.einsum("n,ij->nij", RNG.uniform(0.05, 0.6, size=40), [[1.0, 0.3], [-0.2, 0.5]])
MIP_CASES = [
    ("trilinear", "repeat", 1),
    ("trilinear", "border", 3),
    (jaxtex.Anisotropic(max_anisotropy=2), "mirror", 1),
]


def _mip_lookup(texture, uv, jacobian, filter, wrap, image_gradient):
    mipmap = jaxtex.build_mipmap(texture).with_image_gradient(image_gradient)
    return jaxtex.sample_mipmap(mipmap, uv, jacobian, filter=filter, wrap=wrap, border=0.25)


@jax.jit
def _mip_derivatives(textures, tangent):
    """Per case and form: the VJP of the texture; for the first case, the JVP along `tangent` too."""
    out = {}
    for k, (filter, wrap, channels) in enumerate(MIP_CASES):
        cotangent = jnp.asarray(RNG.normal(size=(len(MIP_UV), channels)))
        for form in ("scatter", "sorted"):

            def f(texture, form=form, filter=filter, wrap=wrap):
                return _mip_lookup(texture, MIP_UV, MIP_JACOBIAN, filter, wrap, form)

            out[wrap, form] = [jax.vjp(f, textures[channels])[1](cotangent)[0]]
            if k == 0:
                out[wrap, form].append(jax.jvp(f, (textures[channels],), (tangent,))[1])
    return out


def test_the_mip_filters_sorted_image_gradient_equals_the_plain_one_in_float64():
    # "scatter" is a gather's own derivative (JAX's); "sorted" is written out in `take_slices`.
    with jax.enable_x64(True):
        textures = {c: jnp.asarray(t) for c, t in MIP_TEXTURES.items()}
        tangent = jnp.asarray(RNG.normal(size=MIP_TEXTURES[MIP_CASES[0][2]].shape))
        out = jax.device_get(_mip_derivatives(textures, tangent))
    for _, wrap, _ in MIP_CASES:
        plain, ours = out[wrap, "scatter"], out[wrap, "sorted"]
        assert np.abs(plain[0]).max() > 0.1, wrap  # the lookups reach the texture
        for name, a, b in zip(("∂/∂texture", "tangent"), ours, plain):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=f"{wrap}: {name}")


def _scatters(jaxpr) -> list[str]:
    """The parameters of each scatter-add in a jaxpr, nested ones included."""
    return re.findall(r"scatter-add\[([^\]]*)\]", str(jaxpr))


def test_a_mip_warps_sorted_image_gradient_scatters_only_at_unique_indices():
    # Traced only: with "sorted" every scatter of ∂/∂image is at unique indices (no contention);
    # "auto" holds both forms, one lowered per platform; ∂/∂H alone holds no sort. The image's
    # sides are even: an odd side's area-weighted halving is a gather at static indices, whose
    # transpose adds at most ⌈n / ⌊n/2⌋⌉ + 1 updates to an element, not a contended scatter.
    image = jnp.asarray(MIP_TEXTURES[3][:, :4], jnp.float32)

    def jaxpr(form, argnums):
        def loss(image, H):
            return jnp.sum(
                jaxtex.warp_backward(image, H, (12, 12), filter="trilinear", image_gradient=form) ** 2
            )

        return jax.make_jaxpr(jax.grad(loss, argnums=argnums))(image, jnp.eye(3))

    sorted_scatters = _scatters(jaxpr("sorted", 0))
    assert sorted_scatters and all("unique_indices=True" in s for s in sorted_scatters)
    assert any("unique_indices=False" in s for s in _scatters(jaxpr("scatter", 0)))
    assert "platform_index" in str(jaxpr("auto", 0))
    assert "sort" not in re.findall(r"= ([\w-]+)\[", str(jaxpr("sorted", 1)))

    # The pyramid's own option, through sample_mipmap, on every probe of an anisotropic lookup, at
    # more points than a tile holds (their probes run in tiles) and at fewer (in place).
    def anisotropic(texture, copies):
        mipmap = jaxtex.build_mipmap(texture).with_image_gradient("sorted")
        uv, jacobian = np.tile(MIP_UV, (copies, 1)), np.tile(MIP_JACOBIAN, (copies, 1, 1))
        return jnp.sum(jaxtex.sample_mipmap(mipmap, uv, jacobian, filter="anisotropic", max_anisotropy=2))

    few = _scatter_adds(jax.make_jaxpr(jax.grad(anisotropic), static_argnums=1)(image, 1).jaxpr)
    assert few and all(unique for _, unique in few)

    # Besides the image's cotangent, the forward pass adds each chunk of probes into its tiles
    # (`_work.sum_over_counts`): a tile at most once per probe k, not a contended scatter.
    copies = TILE // len(MIP_UV) + 1
    scatters = _scatter_adds(jax.make_jaxpr(jax.grad(anisotropic), static_argnums=1)(image, copies).jaxpr)
    tiles = [unique for shape, unique in scatters if len(shape) == 3 and shape[1] == TILE]
    texels = [unique for shape, unique in scatters if not (len(shape) == 3 and shape[1] == TILE)]
    assert tiles and texels and all(texels)


def _scatter_adds(jaxpr) -> list[tuple[tuple[int, ...], bool]]:
    """(operand shape, unique_indices) of each scatter-add in a jaxpr, nested ones included."""
    found = []
    for eqn in jaxpr.eqns:
        if eqn.primitive.name == "scatter-add":
            found.append((eqn.invars[0].aval.shape, eqn.params["unique_indices"]))
        for param in eqn.params.values():
            for sub in param if isinstance(param, (tuple, list)) else (param,):
                sub = getattr(sub, "jaxpr", sub)  # a ClosedJaxpr's Jaxpr
                if hasattr(sub, "eqns"):
                    found += _scatter_adds(sub)
    return found
