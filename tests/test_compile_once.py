"""Every public function that does whole work compiles once per shape and static options.

Called eagerly (outside any jit) three times with the same shapes and
options, calls two and three compile nothing; a new float value of a
numeric option (`scale`, a filter's `lod_bias`, a material's floats) reuses
the program; a new static option (a string, an int that fixes a loop) compiles
one. Counted through `jax.monitoring` (`helpers.count_compiles`). Under the
caller's own `jax.jit`, `jax.vmap` and `jax.grad` the functions still nest.

Tiny problems keep it cheap: each case pays one compile, its variants none.
"""

import functools
import inspect
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import count_compiles

import jaxtex
from jaxtex._compile import compile_once

RNG = np.random.default_rng(16)

# -- correspondences and images --------------------------------------------------

H_TRUE = np.array([[1.05, 0.04, 3.0], [-0.03, 0.96, 2.0], [2e-4, -1e-4, 1.0]])
SRC = jnp.asarray(RNG.uniform(0, 64, (10, 2)))
DST = jaxtex.apply_homography(jnp.asarray(H_TRUE), SRC) + 0.1 * jnp.asarray(RNG.normal(size=(10, 2)))

TEMPLATE = jnp.asarray(RNG.random((12, 12, 1)))
SHIFT = jnp.asarray([[1.0, 0.0, 0.3], [0.0, 1.0, -0.2], [0.0, 0.0, 1.0]])
IMAGE = jaxtex.warp_backward(TEMPLATE, SHIFT, (12, 12))

CAMERA = jaxtex.PinholeCamera.look_at([3.0, -4.0, 1.5], [0.0, 0.0, 0.0], (48, 64), fov_y=40.0)
CYLINDER = jaxtex.Cylinder(jnp.zeros(3), jnp.asarray(0.4), jnp.asarray(1.0), jnp.eye(3))
SPHERE = jaxtex.Sphere(jnp.zeros(3), jnp.asarray(0.5), jnp.eye(3))
UV = jnp.asarray(np.stack([np.linspace(0.55, 0.85, 8), np.linspace(0.2, 0.8, 8)], axis=1))


POINTS = jnp.asarray(RNG.uniform(-0.5, 0.5, (8, 3)))


def _projected(points):
    return jax.vmap(CAMERA.project)(points)[0]


POSE_PIXELS = _projected(POINTS)
CYLINDER_PIXELS = _projected(jax.vmap(CYLINDER.point)(UV))
SPHERE_PIXELS = _projected(jax.vmap(SPHERE.point)(UV))

# -- environment maps and a scene ------------------------------------------------

LATLONG = jaxtex.build_mipmap(jnp.asarray(RNG.random((8, 16, 3))))
FACES = jnp.asarray(RNG.random((6, 4, 4, 3)))
DIRECTIONS = jnp.asarray(RNG.normal(size=(5, 3)))
D_DIRECTIONS = 0.05 * jnp.asarray(RNG.normal(size=(5, 3, 2)))

SHAPE = (4, 6)
TEXTURE = jnp.asarray(RNG.random((8, 8, 3)))
LIGHT = jaxtex.PointLight([3.0, -3.0, 4.0], [1.0, 1.0, 1.0])
RENDER_CAMERA = jaxtex.PinholeCamera.look_at([0.0, -4.0, 0.0], [0.0, 0.0, 0.0], SHAPE, fov_y=30.0)


def ridges(uv):
    return 0.05 * jnp.sin(6 * jnp.pi * uv[0])


def scene(*, lod_bias=0.0, bound=0.06, shininess=32.0, wrap="repeat"):
    material = jaxtex.Material(
        texture=TEXTURE,
        filter=jaxtex.Trilinear(lod_bias=lod_bias),
        wrap=wrap,
        displacement_function=ridges,
        displacement_bound=bound,
        specular=0.3,
        shininess=shininess,
    )
    sphere = jaxtex.SceneObject(jaxtex.Sphere([0.0, 0.0, 0.0], 1.0), material)
    return jaxtex.Scene(RENDER_CAMERA, (sphere,), (LIGHT,), ambient=0.1)


# name → (function of the variable options, the options, new float values (no compile), new static option)
CASES = {
    "fit_homography": (
        lambda **o: jaxtex.fit_homography(SRC, DST, num_hypotheses=4, **o),
        dict(robust="cauchy", scale=1.0, rcond=1e-7),  # (`rcond=None` → a number is new structure)
        [dict(scale=2.0), dict(scale=0.5, rcond=1e-6)],
        dict(robust="huber"),
    ),
    "align_images": (
        lambda **o: jaxtex.align_images(TEMPLATE, IMAGE, levels=1, **o),
        dict(max_steps=8, rcond=1e-7),
        [dict(rcond=1e-6)],
        None,
    ),
    "fit_camera_pose": (
        lambda **o: jaxtex.fit_camera_pose(POINTS, POSE_PIXELS, CAMERA, **o),
        dict(robust="huber", scale=1.0),
        [dict(scale=3.0)],
        None,
    ),
    "fit_cylinder": (
        lambda **o: jaxtex.fit_cylinder(UV, CYLINDER_PIXELS, CAMERA, init=CYLINDER, **o),
        dict(scale=1.0),
        [dict(scale=2.0)],
        None,
    ),
    "fit_sphere": (
        lambda **o: jaxtex.fit_sphere(UV, SPHERE_PIXELS, CAMERA, init=SPHERE, **o),
        dict(scale=1.0),
        [dict(scale=2.0)],
        None,
    ),
    "render": (
        lambda **o: jaxtex.render(scene(**o), SHAPE),
        dict(lod_bias=0.0),
        [dict(lod_bias=0.7), dict(bound=0.08), dict(shininess=8.0)],
        None,
    ),
    "sample_latlong": (
        lambda **o: jaxtex.sample_latlong(LATLONG, DIRECTIONS, d_direction=D_DIRECTIONS, **o),
        dict(filter=jaxtex.Trilinear(lod_bias=0.0)),
        [dict(filter=jaxtex.Trilinear(lod_bias=0.5))],
        dict(filter=jaxtex.Trilinear(measure="singular")),
    ),
    "sample_cube": (
        lambda **o: jaxtex.sample_cube(FACES, DIRECTIONS, d_direction=D_DIRECTIONS, **o),
        dict(filter="trilinear", lod_bias=0.0),
        [dict(lod_bias=-0.5)],
        None,
    ),
    "sample_spheremap": (
        lambda **o: jaxtex.sample_spheremap(LATLONG, DIRECTIONS, d_direction=D_DIRECTIONS, **o),
        dict(filter="anisotropic", max_anisotropy=4, lod_bias=0.0),
        [dict(lod_bias=0.25)],
        dict(max_anisotropy=2),
    ),
    # The warps and `build_mipmap` jit their own programs, by the same rule.
    "warp_backward": (
        lambda **o: jaxtex.warp_backward(TEMPLATE, SHIFT, (8, 8), **o),
        dict(filter="trilinear", lod_bias=0.0, border=0.0),
        [dict(lod_bias=0.5, border=0.25)],
        dict(filter="nearest_mipmap"),
    ),
    "warp_forward": (
        lambda **o: jaxtex.warp_forward(TEMPLATE, SHIFT, (8, 8), **o),
        dict(border=0.0),
        [dict(border=0.5)],
        dict(splat="bilinear"),
    ),
    "build_mipmap": (lambda **o: jaxtex.build_mipmap(TEXTURE, **o), dict(levels=None), [], dict(levels=2)),
}


def _run(f, **options):
    return jax.block_until_ready(f(**options))


@pytest.mark.parametrize("name", CASES)
def test_calls_two_and_three_compile_nothing_nor_a_new_float(name):
    f, options, new_floats, _ = CASES[name]
    first = _run(f, **options)
    for _ in range(2):
        with count_compiles() as compiled:
            again = _run(f, **options)
        assert not compiled, f"{name}: an identical eager call compiled {len(compiled)} program(s)"
    jax.tree_util.tree_map(lambda a, b: np.testing.assert_array_equal(a, b), first, again)
    for change in new_floats:
        with count_compiles() as compiled:
            _run(f, **{**options, **change})
        assert not compiled, f"{name}: the new float value {change} compiled {len(compiled)} program(s)"


@pytest.mark.parametrize("name", [n for n, case in CASES.items() if case[3] is not None])
def test_a_new_static_option_compiles(name):
    f, options, _, change = CASES[name]
    _run(f, **options)
    with count_compiles() as compiled:
        _run(f, **{**options, **change})
    assert compiled, f"{name}: the new static option {change} compiled nothing"


def test_nests_under_the_callers_jit():
    # Inside the caller's jit (string options bound by functools.partial) the
    # same lookup as outside any jit. (Whole fits: test_fit.py and
    # test_surface_fit.py, `test_a_whole_fit_outside_any_jit_equals_one_inside_the_callers_jit`.)
    lookup = functools.partial(jaxtex.sample_spheremap, filter="anisotropic", max_anisotropy=4)
    outside = lookup(LATLONG, DIRECTIONS, d_direction=D_DIRECTIONS, lod_bias=0.3)
    inside = jax.jit(lookup)(LATLONG, DIRECTIONS, d_direction=D_DIRECTIONS, lod_bias=0.3)
    np.testing.assert_allclose(inside, outside, rtol=1e-12, atol=1e-12)


def test_nests_under_the_callers_vmap():
    lookup = functools.partial(jaxtex.sample_cube, FACES, filter="trilinear")
    batched = jax.vmap(lambda d, dd, b: lookup(d, d_direction=dd, lod_bias=b))(
        DIRECTIONS, D_DIRECTIONS, jnp.linspace(-1.0, 1.0, 5)
    )
    for i, b in enumerate(np.linspace(-1.0, 1.0, 5)):
        one = lookup(DIRECTIONS[i], d_direction=D_DIRECTIONS[i], lod_bias=float(b))
        np.testing.assert_allclose(batched[i], one, rtol=1e-12, atol=1e-12)


def test_nests_under_the_callers_grad():
    # d/d(lod_bias) of a trilinear lookup, a traced float through the wrapper,
    # against a central difference.
    def total(bias):
        spec = jaxtex.Trilinear(lod_bias=bias)
        return jnp.sum(jaxtex.sample_latlong(LATLONG, DIRECTIONS, d_direction=D_DIRECTIONS, filter=spec))

    auto = jax.grad(total)(0.3)
    step = 1e-5
    numeric = (total(0.3 + step) - total(0.3 - step)) / (2 * step)
    np.testing.assert_allclose(auto, numeric, rtol=1e-5, atol=1e-8)


def test_a_material_with_a_traced_displacement_bound_can_be_built_under_jit():
    def build(bound):
        return jaxtex.Material(displacement_function=ridges, displacement_bound=bound).displacement_bound

    assert jax.eval_shape(build, 0.1).shape == ()
    with pytest.raises(ValueError, match="displacement_bound"):
        build(0.0)


def test_the_wrapper_keeps_signature_and_docstring():
    for fn in (jaxtex.fit_homography, jaxtex.render, jaxtex.sample_latlong):
        assert fn.__doc__ == fn.__wrapped__.__doc__
        assert inspect.signature(fn) == inspect.signature(fn.__wrapped__)


def test_static_names_must_be_arguments():
    with pytest.raises(TypeError, match=r"names \['steps'\], not arguments of `f`"):

        @compile_once(static=("steps",))
        def f(x, *, max_steps=4):
            return x


def test_importing_jaxtex_changes_no_global_configuration():
    # The persistent compilation cache is the user's choice (docs/scaling.md):
    # a fresh process that imports jaxtex has it unset.
    code = "import jax, jaxtex; print(repr(jax.config.jax_compilation_cache_dir))"
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "None", out.stdout
