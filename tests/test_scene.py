"""Scenes: correct pixels, and effects traced only when the scene asks for them.

The promise "simulate only the effects a scene calls for" is checked on the
program itself: for each effect, its own operations (gathers of its
texture, its finite differences, its power) appear in the jaxpr of a scene
that has it and not in one that lacks it, and the compiled cost drops.
"""

import collections
import math

import equinox as eqx
import jax
import jax.extend
import jax.numpy as jnp
import numpy as np
import pytest

import jaxtex

SHAPE = (6, 8)
CAMERA = jaxtex.PinholeCamera.look_at([0.0, -4.0, 0.0], [0.0, 0.0, 0.0], SHAPE, fov_y=30.0)
TEXTURE = jnp.asarray(np.random.default_rng(0).random((8, 16, 3)))
HEIGHT = jnp.asarray(np.random.default_rng(1).random((8, 16, 1)))
ENVIRONMENT = jnp.asarray(np.random.default_rng(2).random((4, 8, 3)))
LIGHT = jaxtex.PointLight([3.0, -3.0, 4.0], [1.0, 1.0, 1.0])


def scene(*, lights=(LIGHT,), environment=None, **material):
    sphere = jaxtex.SceneObject(
        jaxtex.Sphere([0.0, 0.0, 0.0], 1.0), jaxtex.Material(texture=TEXTURE, **material)
    )
    return jaxtex.Scene(CAMERA, (sphere,), lights, environment=environment, ambient=0.1)


def primitives(fn, *args) -> collections.Counter:
    """Count the primitives of `fn`'s jaxpr, through every nested jaxpr."""
    counts: collections.Counter = collections.Counter()

    def walk(jaxpr):
        for eqn in jaxpr.eqns:
            counts[eqn.primitive.name] += 1
            for sub in jax.extend.core.jaxprs_in_params(eqn.params):
                walk(sub)

    walk(jax.make_jaxpr(fn)(*args).jaxpr)
    return counts


def flops(fn, *args) -> float:
    cost = jax.jit(fn).lower(*args).compile().cost_analysis()
    cost = cost[0] if isinstance(cost, list) else cost
    return float(cost["flops"])


def render(s):
    return jaxtex.render(s, SHAPE)


# effect name → (scene without it, scene with it, the primitive that is its own work)
EFFECTS = {
    "bump map": (dict(), dict(bump=HEIGHT), "gather"),
    "environment reflection": (
        dict(environment=ENVIRONMENT),
        dict(environment=ENVIRONMENT, reflectivity=0.5),
        "gather",
    ),
    "anti-aliasing (trilinear)": (dict(), dict(filter="trilinear"), "gather"),
    "specular light": (dict(), dict(specular=0.5), "pow"),
}


@pytest.mark.parametrize("effect", list(EFFECTS))
def test_effect_is_traced_only_when_asked_for(effect):
    without, with_, own = EFFECTS[effect]
    lean, full = scene(**without), scene(**with_)
    lean_ops, full_ops = primitives(render, lean), primitives(render, full)
    assert full_ops[own] > lean_ops[own], f"{effect}: its {own} ops are missing from the scene that has it"
    assert flops(render, full) > flops(render, lean), f"{effect}: compiled cost did not drop without it"


def test_no_lights_traces_no_shading():
    unlit = primitives(render, scene(lights=()))
    lit = primitives(render, scene())
    assert sum(lit.values()) > sum(unlit.values())
    assert unlit["pow"] == 0


def test_no_environment_traces_no_environment_gather():
    # The environment is the background too: without one, only the texture is gathered.
    plain = primitives(render, scene(lights=()))
    with_env = primitives(render, scene(lights=(), environment=ENVIRONMENT))
    assert with_env["gather"] > plain["gather"]


def test_unlit_textured_sphere_pixel_is_the_texel_at_its_uv():
    # Without lights a pixel shows colour × texture at the hit point's uv.
    s = scene(lights=(), filter="nearest")
    image = jax.jit(render)(s)
    pixel = jnp.array([3.0, 2.0])
    origin, direction = CAMERA.ray(pixel)
    sphere = s.objects[0].surface
    t, hit = sphere.intersect(origin, direction)
    assert bool(hit)
    uv = sphere.uv(origin + t * direction)
    expected = jaxtex.sample(TEXTURE, uv, filter="nearest", wrap="repeat")
    np.testing.assert_allclose(image[2, 3], expected, atol=1e-6)


def test_background_where_nothing_is_hit():
    s = jaxtex.Scene(CAMERA, (), (), background=jnp.array([0.2, 0.3, 0.4]))
    np.testing.assert_allclose(jax.jit(render)(s), jnp.broadcast_to(jnp.array([0.2, 0.3, 0.4]), SHAPE + (3,)))


def test_nearest_object_wins():
    near = jaxtex.SceneObject(
        jaxtex.Sphere([0.0, -1.0, 0.0], 0.5), jaxtex.Material(colour=jnp.array([1.0, 0.0, 0.0]))
    )
    far = jaxtex.SceneObject(
        jaxtex.Sphere([0.0, 2.0, 0.0], 2.5), jaxtex.Material(colour=jnp.array([0.0, 1.0, 0.0]))
    )
    for objects in [(near, far), (far, near)]:
        image = jax.jit(render)(jaxtex.Scene(CAMERA, objects))
        np.testing.assert_allclose(image[3, 4], [1.0, 0.0, 0.0])


def test_render_is_differentiable_in_scene_parameters():
    s = scene(specular=0.5, bump=HEIGHT)

    def loss(light_position, texture):
        light = jaxtex.PointLight(light_position, jnp.ones(3))
        s2 = eqx.tree_at(lambda q: (q.lights, q.objects[0].material.texture), s, ((light,), texture))
        return jnp.mean(render(s2))

    g_light, g_texture = jax.jit(jax.grad(loss, argnums=(0, 1)))(jnp.array([3.0, -3.0, 4.0]), TEXTURE)
    assert bool(jnp.all(jnp.isfinite(g_light))) and bool(jnp.any(g_light != 0))
    assert bool(jnp.all(jnp.isfinite(g_texture))) and bool(jnp.any(g_texture != 0))


def test_supersampling_averages_sub_pixel_rays():
    s = scene(lights=())
    one = jaxtex.render(s, SHAPE, supersample=1)
    two = jax.jit(lambda q: jaxtex.render(q, SHAPE, supersample=2))(s)
    assert two.shape == one.shape and bool(jnp.all(jnp.isfinite(two)))
    # Averaging cannot leave the range of the values averaged (texels and the black background).
    assert float(two.min()) >= 0.0 and float(two.max()) <= float(TEXTURE.max()) + 1e-6
    assert not np.allclose(one, two)


def test_bad_options():
    with pytest.raises(ValueError, match="supersample"):
        jaxtex.render(scene(), SHAPE, supersample=0)
    with pytest.raises(ValueError, match="filter"):
        jaxtex.Material(filter="cubic")
    with pytest.raises(ValueError, match="displacement_bound"):
        jaxtex.Material(displacement_function=lambda uv: uv[0])


def test_displaced_sphere_silhouette_grows():
    # A uniform outward displacement of 0.2 makes a sphere of radius 1.2: more pixels hit.
    bump = lambda uv: 0.2 + 0.0 * uv[0]  # noqa: E731
    base = jaxtex.Material(colour=jnp.ones(3))
    moved = jaxtex.Material(colour=jnp.ones(3), displacement_function=bump, displacement_bound=0.25)
    camera = jaxtex.PinholeCamera.look_at([0.0, -4.0, 0.0], [0.0, 0.0, 0.0], (16, 16), fov_y=45.0)
    counts = []
    for material in (base, moved):
        s = jaxtex.Scene(camera, (jaxtex.SceneObject(jaxtex.Sphere([0.0, 0.0, 0.0], 1.0), material),))
        counts.append(int(jnp.sum(eqx.filter_jit(lambda q: jaxtex.render(q, (16, 16)))(s)[..., 0] > 0.5)))
    # Projected disc areas scale like the squared angular radius.
    ratio = (math.asin(1.2 / 4) / math.asin(1.0 / 4)) ** 2
    assert counts[1] > counts[0]
    assert abs(counts[1] / counts[0] - ratio) < 0.25


def test_material_takes_the_filter_vocabulary():
    material = jaxtex.Material(filter="anisotropic", max_anisotropy=8, lod_bias=0.5)
    assert material.filter == jaxtex.Anisotropic(max_anisotropy=8, lod_bias=0.5)
    assert jaxtex.Material(filter="anisotropic").filter.max_anisotropy == 16  # one default everywhere
    assert jaxtex.Material(filter=jaxtex.Trilinear(lod_bias=1.0)).filter.lod_bias == 1.0
    with pytest.raises(ValueError, match="`lod_bias` does not apply to filter='bilinear'"):
        jaxtex.Material(lod_bias=0.5)
    with pytest.raises(ValueError, match="`measure` does not apply to filter='ewa'"):
        jaxtex.Material(filter="ewa", measure="gl")
    with pytest.raises(ValueError, match="not both"):
        jaxtex.Material(filter=jaxtex.EWA(), max_anisotropy=4)


# --- probe filters looked up a block at a time ------------------------------------

PROBE_SHAPE = (24, 32)  # 768 pixels: three tiles of `_work.TILE`, the tiled probe loop
_ys, _xs = np.mgrid[: PROBE_SHAPE[0], : PROBE_SHAPE[1]]
PROBE_PIXELS = np.stack([_xs.ravel(), _ys.ravel()], -1).astype(np.float64)
render_pixels = jax.jit(jax.vmap(jaxtex.render_pixel, in_axes=(None, 0)))  # `render_pixel` at each position


def _probe_scene(filter, **options):
    """A floor receding from the camera (footprints from round to 8:1) and a sphere, one MIP filter."""
    camera = jaxtex.PinholeCamera.look_at([0.0, -4.0, 1.0], [0.0, 0.0, 0.0], PROBE_SHAPE, fov_y=50.0)
    material = jaxtex.Material(texture=TEXTURE, filter=filter, **options)
    floor = jaxtex.SceneObject(jaxtex.Plane([-4.0, -4.0, -1.0], [8.0, 0.0, 0.0], [0.0, 8.0, 0.0]), material)
    sphere = jaxtex.SceneObject(jaxtex.Sphere([0.5, 0.0, 0.0], 0.8), material)
    return jaxtex.Scene(camera, (sphere, floor), (LIGHT,), ambient=0.1)


@pytest.mark.parametrize("filter", ["anisotropic", "ewa"])
def test_probe_filters_looked_up_per_block_are_render_pixel(filter):
    # `render` looks a probe filter up for a whole block (each tile of pixels its own count of
    # probes); the values are those of `render_pixel` pixel by pixel, in one block and in
    # `lax.map`'s blocks (the last one padded), float64.
    s = _probe_scene(filter, max_anisotropy=8)
    expected = np.asarray(render_pixels(s, jnp.asarray(PROBE_PIXELS))).reshape(PROBE_SHAPE + (3,))
    one_block = np.asarray(jaxtex.render(s, PROBE_SHAPE))
    blocks = np.asarray(jaxtex.render(s, PROBE_SHAPE, block_size=300))
    assert np.ptp(expected) > 0.1 and np.all(np.isfinite(expected))
    np.testing.assert_allclose(one_block, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(blocks, expected, rtol=1e-12, atol=1e-12)


def test_supersampled_probe_filter_is_the_mean_of_its_rays():
    s = _probe_scene("anisotropic", max_anisotropy=8)
    offsets = np.array([[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]])
    rays = jnp.asarray((PROBE_PIXELS[:, None, :] + offsets[None]).reshape(-1, 2))
    colours = np.asarray(render_pixels(s, rays))
    expected = colours.reshape(-1, 4, 3).mean(axis=1).reshape(PROBE_SHAPE + (3,))
    image = np.asarray(jaxtex.render(s, PROBE_SHAPE, supersample=2))
    np.testing.assert_allclose(image, expected, rtol=1e-12, atol=1e-12)


def test_plane_footprint_is_the_derivative_of_its_uv():
    # A plane's footprint is the closed form of its homography's Jacobian; it equals the
    # forward-mode derivative of the plane's uv through the pixel (float64), and a trilinear
    # plane's render has the finite differences' gradient in the plane's position.
    from jaxtex import _scene

    s = _probe_scene("trilinear")
    camera, floor = s.camera, s.objects[1]

    def closed_form(pixel):
        return _scene._footprint(camera, floor, pixel, _scene._hit(camera, floor, pixel))

    uv, jac = jax.jit(jax.vmap(closed_form))(jnp.asarray(PROBE_PIXELS))
    uv_ad, jac_ad = jaxtex.uv_jacobian(lambda p: _scene._hit(camera, floor, p).uv, jnp.asarray(PROBE_PIXELS))
    assert np.ptp(np.asarray(jac)) > 1e-3
    np.testing.assert_allclose(uv, uv_ad, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(jac, jac_ad, rtol=1e-10, atol=1e-14)

    def loss(origin):
        moved = eqx.tree_at(lambda q: q.objects[1].surface.origin, s, origin)
        return jnp.mean(jaxtex.render(moved, PROBE_SHAPE))

    origin = s.objects[1].surface.origin
    grad = jax.jit(jax.grad(loss))(origin)
    step, loss = 1e-6, jax.jit(loss)
    fd = [(loss(origin.at[i].add(step)) - loss(origin.at[i].add(-step))) / (2 * step) for i in range(3)]
    assert np.all(np.isfinite(grad)) and np.abs(grad).max() > 1e-3
    np.testing.assert_allclose(grad, fd, rtol=1e-4, atol=1e-7)
