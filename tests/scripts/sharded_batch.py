"""Run under XLA_FLAGS=--xla_force_host_platform_device_count=4 (see tests/test_sharding.py).

Batched jaxtex work on arrays sharded over a 4-device CPU mesh must give the
same result as on one device, and keep the work split (output sharded).
Prints one line per check; exits non-zero on the first failure.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

import jaxtex

assert jax.device_count() == 4, f"expected 4 CPU devices, got {jax.device_count()}"
mesh = Mesh(np.array(jax.devices()), ("batch",))
batch = NamedSharding(mesh, P("batch"))
rng = np.random.default_rng(0)


def check(name, fn, *args, atol=1e-5):
    single = jax.jit(fn)(*args)
    sharded_args = [jax.device_put(a, batch) for a in args]
    sharded = jax.jit(fn)(*sharded_args)
    np.testing.assert_allclose(np.asarray(sharded), np.asarray(single), rtol=1e-5, atol=atol)
    devices = len(sharded.sharding.device_set)
    assert devices == 4, f"{name}: result lives on {devices} device(s), not split over 4"
    assert not sharded.sharding.is_fully_replicated, f"{name}: result is replicated, not split"
    print(f"ok {name}: equal to one device, split over {devices}")


images = jnp.asarray(rng.random((8, 20, 28, 3)), jnp.float32)
quads = jnp.asarray([[0, 0], [27, 0], [27, 19], [0, 19]], jnp.float32) + jnp.asarray(
    rng.normal(0, 1.5, (8, 4, 2)), jnp.float32
)
square = jnp.asarray([[0, 0], [27, 0], [27, 19], [0, 19]], jnp.float32)
Hs = jax.vmap(jaxtex.quad_to_quad, in_axes=(None, 0))(square, quads)

check("quad_to_quad", jax.vmap(jaxtex.quad_to_quad, in_axes=(None, 0)), square, quads)
warp = functools.partial(jaxtex.warp_backward, out_shape=(18, 30))
check("warp_backward", jax.vmap(warp), images, Hs)
aa = functools.partial(jaxtex.warp_backward, out_shape=(18, 30), filter="trilinear")
check("warp_backward trilinear", jax.vmap(aa), images, Hs)
src = jnp.asarray(rng.random((8, 12, 2)) * 30, jnp.float32)
dst = jax.vmap(jaxtex.apply_homography)(Hs, src)
check("homography_from_points", jax.vmap(jaxtex.homography_from_points), src, dst)
noisy = dst + jnp.asarray(rng.normal(0, 0.05, dst.shape), jnp.float32)
# An iterative float32 fit stops within its tolerance, not bit for bit where the
# one-device program stops: compare what the fitted maps do, in pixels.
fitted = jax.vmap(lambda s, d: jaxtex.apply_homography(jaxtex.fit_homography(s, d).H, s))
check("fit_homography", fitted, src, noisy, atol=0.02)

# Renders: a batch of scenes (one sphere centre each), and one scene's pixels split over the devices.
camera = jaxtex.PinholeCamera.look_at([0.0, -4.0, 0.0], [0.0, 0.0, 0.0], (8, 10), fov_y=30.0)
texture = jnp.asarray(rng.random((6, 8, 3)), jnp.float32)
light = jaxtex.PointLight([3.0, -3.0, 4.0], [1.0, 1.0, 1.0])


def scene(center):
    sphere = jaxtex.SceneObject(jaxtex.Sphere(center, 1.0), jaxtex.Material(texture=texture))
    return jaxtex.Scene(camera, (sphere,), (light,), ambient=0.1)


centers = jnp.asarray(rng.normal(0, 0.2, (8, 3)), jnp.float32)
check("render", jax.vmap(lambda c: jaxtex.render(scene(c), (8, 10))), centers)
pixels = jnp.asarray(rng.uniform(0, 9, (16, 2)), jnp.float32)
check("render_pixel", jax.vmap(lambda p: jaxtex.render_pixel(scene(jnp.zeros(3, jnp.float32)), p)), pixels)
print("all sharded checks passed")
