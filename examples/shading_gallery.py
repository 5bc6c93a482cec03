"""The lecture's second half as pictures: intermediate surfaces, bump vs displacement, environment maps.

Writes four PNGs into --out-dir:
- surfaces.png: a photograph mapped onto a cylinder and a sphere (S-mapping u = φ/2π),
- bump.png: a bump-mapped sphere under two Phong lights,
- mirror.png: a mirror sphere reflecting a lat-long environment,
- bump_vs_displacement.png: a displaced sphere (real bumps: the silhouette is bumpy)
  next to its bump-mapped twin (fake bumps: the silhouette stays round).

    python examples/shading_gallery.py --out-dir gallery
"""

import argparse
import pathlib

import equinox as eqx
import imageio.v3 as iio
import jax.numpy as jnp
import numpy as np
import skimage.data
import skimage.transform

import jaxtex
from jaxtex.cli.cache import add_cache_options, use_cache
from jaxtex.cli.demo import sky


def save(path: pathlib.Path, image) -> None:
    iio.imwrite(path, (np.clip(np.asarray(image), 0, 1) * 255).astype(np.uint8))
    print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", default="gallery", type=pathlib.Path)
    parser.add_argument("--size", default=160, type=int, help="image height in pixels")
    add_cache_options(parser)
    args = parser.parse_args()
    use_cache(args)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    shape = (args.size, args.size * 3 // 2)
    render = eqx.filter_jit(lambda scene: jaxtex.render(scene, shape, supersample=2))

    photo = skimage.transform.resize(skimage.data.astronaut(), (128, 256), anti_aliasing=True)
    photo = jnp.asarray(photo, jnp.float32)
    camera = jaxtex.PinholeCamera.look_at([0.0, -5.0, 1.2], [0.0, 0.0, 0.0], shape, fov_y=40.0)
    lights = (
        jaxtex.PointLight([4.0, -4.0, 5.0], [0.9, 0.9, 0.9]),
        jaxtex.PointLight([-5.0, -2.0, 1.0], [0.3, 0.3, 0.4]),
    )

    # 1. S-mapping onto a cylinder and a sphere; trilinear filtering by exact derivatives.
    textured = jaxtex.Material(texture=photo, filter="trilinear")
    scene = jaxtex.Scene(
        camera,
        (
            jaxtex.SceneObject(jaxtex.Cylinder([-1.1, 0.0, 0.0], 0.8, 1.8), textured),
            jaxtex.SceneObject(jaxtex.Sphere([1.1, 0.0, 0.0], 0.9), textured),
        ),
        lights,
        ambient=0.25,
        background=jnp.array([0.1, 0.1, 0.12]),
    )
    save(args.out_dir / "surfaces.png", render(scene))

    # 2. Blinn bump mapping: the normals are tilted by the height's gradient, the sphere is not moved.
    def dimples(uv):
        return 0.5 + 0.5 * jnp.sin(24 * jnp.pi * uv[0]) * jnp.sin(12 * jnp.pi * uv[1])

    bumpy = jaxtex.Material(
        colour=jnp.array([0.8, 0.35, 0.2]),
        bump_function=dimples,
        bump_scale=0.03,
        specular=0.6,
        shininess=40.0,
    )
    scene = jaxtex.Scene(
        camera, (jaxtex.SceneObject(jaxtex.Sphere([0.0, 0.0, 0.0], 1.2), bumpy),), lights, ambient=0.15
    )
    save(args.out_dir / "bump.png", render(scene))

    # 3. Environment mapping: the reflected view ray indexes a lat-long map.
    mirror = jaxtex.Material(colour=jnp.array([0.9, 0.9, 0.9]), reflectivity=0.9)
    scene = jaxtex.Scene(
        camera, (jaxtex.SceneObject(jaxtex.Sphere([0.0, 0.0, 0.0], 1.2), mirror),), environment=sky()
    )
    save(args.out_dir / "mirror.png", render(scene))

    # 4. Real bump (displacement) vs fake bump (bump mapping) of the same height field.
    def ridges(uv):
        return 0.08 * jnp.sin(16 * jnp.pi * uv[0]) * jnp.sin(jnp.pi * uv[1])

    clay = dict(colour=jnp.array([0.75, 0.75, 0.7]), specular=0.3, shininess=20.0)
    real = jaxtex.Material(displacement_function=ridges, displacement_bound=0.085, **clay)
    fake = jaxtex.Material(bump_function=ridges, **clay)
    scene = jaxtex.Scene(
        camera,
        (
            jaxtex.SceneObject(jaxtex.Sphere([-1.2, 0.0, 0.0], 0.95), real),
            jaxtex.SceneObject(jaxtex.Sphere([1.2, 0.0, 0.0], 0.95), fake),
        ),
        lights,
        ambient=0.15,
        background=jnp.array([0.1, 0.1, 0.12]),
    )
    save(args.out_dir / "bump_vs_displacement.png", render(scene))


if __name__ == "__main__":
    main()
