"""`jaxtex demo`: the lecture end to end, as a folder of pictures and a page that links them.

Everything is made here, without downloads: procedural textures, a
procedural sky, and scikit-image's bundled photographs (the astronaut, the
chelsea cat). Each picture is one function of the picture height; the page
`index.html` shows them in order with their captions, and the filter
comparison carries each filter's error against a supersampled reference
and its time, measured here after its compile (median of a few calls).
"""

import html
import pathlib
import statistics
import sys
import time
from collections.abc import Callable
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._camera import PinholeCamera
from .._projective import quad_to_quad
from .._sampling import sample
from .._scene import Material, PointLight, Scene, SceneObject, render
from .._surfaces import Cylinder, Plane, Sphere
from .._twopart import O_MAPS, o_map
from .._warp import warp_backward, warp_forward
from .files import ImageFileError, write_image

FILTERS = ("nearest", "bilinear", "trilinear", "anisotropic", "ewa")


class Picture(NamedTuple):
    name: str  # file stem
    title: str
    caption: str
    image: np.ndarray  # linear, (H, W, C)


def _photo(name: str, height: int) -> jnp.ndarray:
    import skimage.data
    import skimage.transform

    from .._colour import srgb_to_linear

    image = getattr(skimage.data, name)()
    width = round(image.shape[1] * height / image.shape[0])
    image = skimage.transform.resize(image, (height, width), anti_aliasing=True)
    return srgb_to_linear(jnp.asarray(image, jnp.float32))


def _checkerboard(size: int, squares: int) -> jnp.ndarray:
    i = np.arange(size) * squares // size
    board = ((i[:, None] + i[None, :]) % 2).astype(np.float32)
    return jnp.asarray(0.05 + 0.9 * board)[..., None].repeat(3, axis=-1)


def _side_by_side(*images, gap: int = 4) -> np.ndarray:
    height = max(im.shape[0] for im in images)
    parts = []
    for k, im in enumerate(np.asarray(i) for i in images):
        pad = np.ones((height - im.shape[0],) + im.shape[1:], im.dtype)
        parts.append(np.concatenate([im, pad], axis=0))
        if k < len(images) - 1:
            parts.append(np.ones((height, gap, im.shape[2]), im.dtype))
    return np.concatenate(parts, axis=1)


def forward_vs_backward(size: int) -> Picture:
    photo = _photo("astronaut", size // 2)
    h, w = photo.shape[:2]
    corners = jnp.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], jnp.float32)
    target = jnp.array([[0.1, 0.05], [0.95, 0.2], [0.85, 0.95], [0.05, 0.8]], jnp.float32) * (size - 1)
    H = quad_to_quad(corners, target)
    pushed, _ = warp_forward(photo, H, (size, size), splat="nearest")
    pulled = warp_backward(photo, H, (size, size))
    return Picture(
        "forward_vs_backward", "Forward vs backward mapping",
        "The same magnifying homography. Left: forward mapping pushes each source pixel to its image — "
        "the destination has holes. Right: backward mapping pulls each destination pixel from H⁻¹ p — none.",
        _side_by_side(pushed, pulled),
    )  # fmt: skip


def square_onto_quad(size: int) -> Picture:
    photo = _photo("chelsea", size)
    h, w = photo.shape[:2]
    corners = jnp.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], jnp.float32)
    width = round(size * 1.5)
    target = jnp.array([[0.3, 0.1], [0.9, 0.25], [0.95, 0.85], [0.05, 0.95]]) * jnp.array(
        [width - 1, size - 1]
    )
    H = quad_to_quad(corners, target.astype(jnp.float32))
    warped = warp_backward(photo, H, (size, width), filter="anisotropic", border=jnp.array([0.9, 0.9, 0.9]))
    return Picture(
        "square_to_quad", "A rectangle onto a quadrilateral",
        "`quad_to_quad` (Heckbert's closed form through the unit square) maps the photo's corner pixels "
        "onto four points; `warp_backward` with anisotropic filtering renders it.",
        warped,
    )  # fmt: skip


def _lights():
    return (PointLight([4.0, -4.0, 5.0], [0.9, 0.9, 0.9]), PointLight([-5.0, -2.0, 1.0], [0.3, 0.3, 0.4]))


def _render(scene: Scene, shape) -> np.ndarray:
    return np.asarray(render(scene, shape, supersample=2))


def surfaces(size: int) -> Picture:
    shape = (size, size * 2)
    texture = _photo("astronaut", 128)
    camera = PinholeCamera.look_at([0.0, -6.0, 2.0], [0.0, 0.0, 0.0], shape, fov_y=40.0)
    textured = Material(texture=texture, filter="trilinear")
    objects = (
        SceneObject(Plane([0.0, 0.0, -0.9], [2.5, 0.0, 0.0], [0.0, 2.5, 0.0]), textured),  # the floor, tiled
        SceneObject(Cylinder([-1.3, 0.0, 0.0], 0.8, 1.8), textured),
        SceneObject(Sphere([1.3, 0.0, 0.0], 0.9), textured),
    )
    scene = Scene(camera, objects, _lights(), ambient=0.3, background=jnp.array([0.1, 0.1, 0.12]))
    return Picture(
        "surfaces", "One texture on a plane, a cylinder and a sphere",
        "The S-mappings: each intermediate surface's own uv (the floor's repeats), filtered trilinearly "
        "with the level chosen from the exact screen-space derivatives of uv.",
        _render(scene, shape),
    )  # fmt: skip


def _o_mapped(method: str, size: int, texture) -> jnp.ndarray:
    """A sphere whose colour comes through a cylinder by one of the O-maps, ray cast per pixel."""
    camera = PinholeCamera.look_at([0.0, -4.0, 1.0], [0.0, 0.0, 0.0], (size, size), fov_y=35.0)
    ball = Sphere([0.0, 0.0, 0.0], 1.0)
    wrapper = Cylinder([0.0, 0.0, -1.5], 1.3, 3.0)
    y, x = jnp.mgrid[0:size, 0:size].astype(jnp.float32)

    def shade(pixel):
        origin, direction = camera.ray(pixel)
        t, hit = ball.intersect(origin, direction)
        point = origin + t * direction
        normal = ball.normal(ball.uv(point))
        uv, _ = o_map(wrapper, point, normal, method=method, centroid=jnp.zeros(3), view=direction)
        texel = sample(texture, uv, wrap="repeat")
        light = jnp.clip(jnp.dot(normal, jnp.array([0.5, -0.6, 0.6])), 0.0, 1.0) * 0.7 + 0.3
        return jnp.where(hit, texel * light, 0.1)

    pixels = jnp.stack([x, y], axis=-1).reshape(-1, 2)
    return eqx.filter_jit(jax.vmap(shade))(pixels).reshape(size, size, -1)


def o_maps(size: int) -> Picture:
    texture = _checkerboard(256, 16) * jnp.array([1.0, 0.6, 0.3]) + jnp.array([0.0, 0.2, 0.4])
    images = [_o_mapped(method, size, texture) for method in O_MAPS]
    names = ", ".join(f"`{m}`" for m in O_MAPS)
    return Picture(
        "o_maps", "The four O-maps",
        f"Bier & Sloan's two-part mapping: a checkerboard on a cylinder (S-map), carried to a sphere inside "
        f"it by each O-map, left to right {names}.",
        _side_by_side(*images),
    )  # fmt: skip


def sky(height: int = 64, width: int = 128) -> jnp.ndarray:
    """A lat-long sky: blue above the horizon, a checkered ground below, a bright sun (also the examples')."""
    v, u = np.mgrid[0:height, 0:width]
    theta = (v + 0.5) / height * np.pi
    phi = (1 - (u + 0.5) / width) * 2 * np.pi  # a panorama: φ decreases to the right
    up = np.cos(theta)[..., None]
    sky = np.array([0.35, 0.55, 0.95]) * (0.6 + 0.4 * up) + 0.2
    ground = 0.25 + 0.5 * ((np.floor(phi * 4 / np.pi) + np.floor(theta * 8 / np.pi)) % 2)[..., None]
    env = np.where(up > 0, sky, ground * np.array([0.9, 0.8, 0.6]))
    sun = np.exp(-((theta - 0.6) ** 2 + (phi - 1.0) ** 2) / 0.01)[..., None]
    return jnp.asarray(np.clip(env + 2.0 * sun, 0, 3), jnp.float32)


def mirror_sphere(size: int) -> Picture:
    shape = (size, round(size * 1.5))
    camera = PinholeCamera.look_at([0.0, -5.0, 1.2], [0.0, 0.0, 0.0], shape, fov_y=40.0)
    mirror = Material(colour=jnp.array([0.9, 0.9, 0.9]), reflectivity=0.9)
    scene = Scene(camera, (SceneObject(Sphere([0.0, 0.0, 0.0], 1.2), mirror),), environment=sky())
    return Picture(
        "mirror_sphere", "A mirror sphere in an environment",
        "Environment mapping: the view ray reflected at the sphere indexes a lat-long map of the sky, "
        "which is also the background.",
        _render(scene, shape),
    )  # fmt: skip


def bump_vs_displacement(size: int) -> Picture:
    shape = (size, round(size * 1.5))
    camera = PinholeCamera.look_at([0.0, -5.0, 1.2], [0.0, 0.0, 0.0], shape, fov_y=40.0)

    def ridges(uv):
        return 0.08 * jnp.sin(16 * jnp.pi * uv[0]) * jnp.sin(jnp.pi * uv[1])

    clay = dict(colour=jnp.array([0.75, 0.75, 0.7]), specular=0.3, shininess=20.0)
    real = Material(displacement_function=ridges, displacement_bound=0.085, **clay)
    fake = Material(bump_function=ridges, **clay)
    objects = (
        SceneObject(Sphere([-1.2, 0.0, 0.0], 0.95), fake),
        SceneObject(Sphere([1.2, 0.0, 0.0], 0.95), real),
    )
    scene = Scene(camera, objects, _lights(), ambient=0.15, background=jnp.array([0.1, 0.1, 0.12]))
    return Picture(
        "bump_vs_displacement", "Phong with a bump map, beside true displacement",
        "The same height field. Left: Blinn's bump mapping tilts the normals; the silhouette stays round. "
        "Right: displacement moves the surface; the silhouette and the self-shadowing change.",
        _render(scene, shape),
    )  # fmt: skip


def _median_seconds(call: Callable[[], jnp.ndarray], repeats: int = 3) -> float:
    jax.block_until_ready(call())  # compile
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(call())
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def filters(size: int) -> Picture:
    board = _checkerboard(512, 64)
    H = quad_to_quad(
        jnp.array([[0, 0], [511, 0], [511, 511], [0, 511]], jnp.float32),
        jnp.array([[0.42, 0.02], [0.58, 0.02], [1.4, 0.98], [-0.4, 0.98]], jnp.float32) * (size - 1),
    )
    shape = (size, size)
    reference = warp_backward(board, H, shape, filter="bilinear", supersample=8)
    images, notes = [], []
    for name in FILTERS:
        seconds = _median_seconds(lambda name=name: warp_backward(board, H, shape, filter=name))
        image = warp_backward(board, H, shape, filter=name)
        rms = float(jnp.sqrt(jnp.mean((image - reference) ** 2)))
        images.append(image)
        notes.append(f"`{name}` RMS error {rms:.4f}, {seconds * 1e3:.1f} ms")
    return Picture(
        "filters", "Aliasing and each filter, on a checkerboard to the horizon",
        "Left to right: " + "; ".join(notes) + ". Error against bilinear supersampled 8×8 per pixel; "
        "time per warp on this machine, after its compile (median of 3).",
        _side_by_side(*images),
    )  # fmt: skip


GALLERY = (
    forward_vs_backward,
    square_onto_quad,
    surfaces,
    o_maps,
    mirror_sphere,
    bump_vs_displacement,
    filters,
)


def page_html(pictures: list[Picture]) -> str:
    body = "\n".join(
        f'<h2>{html.escape(p.title)}</h2>\n<img src="{p.name}.png" alt="{html.escape(p.title)}">\n'
        f"<p>{html.escape(p.caption)}</p>"
        for p in pictures
    )
    return (
        '<!doctype html>\n<meta charset="utf-8">\n<title>jaxtex demo</title>\n'
        "<style>body{font-family:sans-serif;max-width:60em;margin:auto}img{max-width:100%}</style>\n"
        f"<h1>jaxtex demo</h1>\n{body}\n"
    )


def _progress(items):
    """`items`, with a progress bar on stderr (tqdm's, or one line per item without tqdm)."""
    try:
        from tqdm import tqdm
    except ImportError:
        for k, item in enumerate(items):
            print(f"jaxtex demo: {k + 1}/{len(items)} {item.__name__}", file=sys.stderr, flush=True)
            yield item
        return
    yield from tqdm(items, desc="jaxtex demo", unit="picture", file=sys.stderr)


def demo(args) -> str:
    """Write every picture of `GALLERY` at height `args.size` into `args.out`, and `index.html`."""
    out = pathlib.Path(args.out)
    if args.size < 32:
        raise ImageFileError(f"--size {args.size}: the pictures need at least 32 pixels")
    if out.exists() and not out.is_dir():
        raise ImageFileError(f"{out} exists and is not a folder")
    page = out / "index.html"
    if page.exists() and not args.force:
        raise ImageFileError(f"{out} holds a demo already; pass --force to overwrite it")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ImageFileError(f"{out}: cannot create ({error.strerror or error})") from error
    pictures = []
    for make in _progress(GALLERY):
        picture = make(args.size)
        write_image(out / f"{picture.name}.png", picture.image, force=True)
        pictures.append(picture)
    page.write_text(page_html(pictures))
    return f"wrote {len(pictures)} pictures and {page}"
