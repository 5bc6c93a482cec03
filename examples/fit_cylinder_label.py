"""Fit a can's pose and radius to clicked points of its label, and show the fit before and after.

A label (`label()`: checkered bands, lines of "text", scikit-image's astronaut
photograph in the middle) is wrapped once around a cylinder — a can of known
label height — seen by a known pinhole camera; `TRUTH` is the can's pose,
and the "observed" photo is `jaxtex.render` of it. Fourteen features of the
label, of known uv (corners of the photo and of the checkered bands), were
clicked in that photo (`CLICKS`: whole pixels, about half a pixel of hand
jitter). Starting from a wrong guess (`START`: upright, at the origin, too
wide, turned 25° the wrong way), `jaxtex.fit_cylinder` recovers the pose and
radius; the script prints the RMS reprojection error of the clicks and the
pose and radius errors before and after, and writes a picture: the photo
with the clicks (green), then the can rendered at the start ("before") and
at the fit ("after"), each blended half-and-half over the photo with its
predicted click positions (red), so misalignment shows as doubled edges.

    python examples/fit_cylinder_label.py --out fit_cylinder_label.png
"""

import argparse
import math

import equinox as eqx
import imageio.v3 as iio
import jax
import jax.numpy as jnp
import numpy as np
import skimage.data
import skimage.transform

import jaxtex
from jaxtex.cli.cache import add_cache_options, use_cache

SHAPE = (300, 400)  # (height, width) of the photo
CAMERA = jaxtex.PinholeCamera.look_at([0.4, -5.0, 0.45], [0.0, 0.0, 0.0], SHAPE, fov_y=24.0)
LABEL_HEIGHT = 1.5  # known: the label's length along the can's axis
LABEL_SHAPE = (200, 460)  # texels: the label's aspect ratio is 2πr : height for r ≈ 0.55


def rotation(axis, degrees):
    """The rotation by `degrees` about `axis` (Rodrigues' formula), numpy."""
    k = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    a = math.radians(degrees)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K


# The can as it stands (the photo's truth), and the guess the fit starts from.
# The label's middle (u = ½, local −x) faces the camera after a 90° turn.
TRUTH = jaxtex.Cylinder(
    [0.15, 0.1, -0.05], 0.55, LABEL_HEIGHT, rotation([1.0, 0.3, 0.0], 9.0) @ rotation([0, 0, 1], 84.0)
)
START = jaxtex.Cylinder([0.0, 0.0, 0.0], 0.75, LABEL_HEIGHT, rotation([0, 0, 1], 59.0))

# (label u, v) -> (photo x, y), as clicked.
CLICKS = [
    ((0.3478, 0.15), (152, 85)),  # the photo's corners
    ((0.6522, 0.15), (285, 94)),
    ((0.6522, 0.85), (275, 245)),
    ((0.3478, 0.85), (148, 232)),
    ((0.5, 0.15), (210, 97)),  # the middles of its top and bottom edges
    ((0.5, 0.85), (205, 251)),
    ((0.4348, 0.1), (179, 81)),  # corners of the checkered bands' squares
    ((0.5652, 0.1), (246, 85)),
    ((0.4348, 0.9), (175, 255)),
    ((0.5652, 0.9), (238, 262)),
    ((0.3043, 0.5), (146, 157)),  # the ends of the text lines, towards the silhouette
    ((0.6957, 0.5), (292, 167)),
    ((0.3043, 0.1), (147, 72)),
    ((0.6957, 0.9), (287, 249)),
]


def label():
    """The label texture, `LABEL_SHAPE + (3,)`: red paper, checkered bands, lines of text, a photo."""
    h, w = LABEL_SHAPE
    texture = np.empty((h, w, 3))
    texture[:] = [0.72, 0.12, 0.1]
    rows, cols = np.mgrid[0:h, 0:w]
    # Checkered bands, 20-texel squares, top and bottom (v < 0.1, v > 0.9).
    band = (rows < 20) | (rows >= h - 20)
    texture[band] = np.where(((rows[band] // 20 + cols[band] // 20) % 2)[:, None] == 0, 0.95, 0.08)
    # "Text": short white bars in lines, either side of the photo.
    for left, right in [(40, 140), (320, 420)]:
        for line in range(50, 150, 14):
            for start in range(left, right, 17):
                length = 6 + (start * 7 + line * 3) % 9
                texture[line : line + 6, start : min(start + length, right)] = 0.95
    # The photo, u ∈ [0.348, 0.652], v ∈ [0.15, 0.85].
    photo = skimage.transform.resize(skimage.data.astronaut(), (140, 140), anti_aliasing=True)
    texture[30:170, 160:300] = photo
    return jnp.asarray(texture, jnp.float32)


def mark(image, points, colour, radius=3):
    out = image.copy()
    for x, y in np.round(points).astype(int):
        out[max(y - radius, 0) : y + radius + 1, max(x - radius, 0) : x + radius + 1] = colour
    return out


def axis_angle_degrees(a, b):
    """The angle between the axes (local z) of two cylinders, in degrees."""
    za, zb = np.asarray(a.world_from_local)[:, 2], np.asarray(b.world_from_local)[:, 2]
    return math.degrees(math.acos(np.clip(za @ zb, -1.0, 1.0)))


def rotation_degrees(a, b):
    """The angle of the rotation between the frames of two cylinders (tilt and turn), in degrees."""
    relative = np.asarray(a.world_from_local) @ np.asarray(b.world_from_local).T
    return math.degrees(math.acos(np.clip((np.trace(relative) - 1) / 2, -1.0, 1.0)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="fit_cylinder_label.png", help="PNG file to write")
    add_cache_options(parser)
    args = parser.parse_args()
    use_cache(args)

    uv = jnp.array([u for u, _ in CLICKS])
    clicked = jnp.array([p for _, p in CLICKS], jnp.float32)
    fit = jaxtex.fit_cylinder(uv, clicked, CAMERA, init=START)
    print(f"fit_cylinder: {fit}")

    def reprojected(can):
        pixels, _ = eqx.filter_vmap(CAMERA.project)(eqx.filter_vmap(can.point)(uv))
        return np.asarray(pixels)

    header = ["RMS px (clicks)", "centre err", "radius err", "axis err °", "frame err °"]
    print(f"{'':8s}" + "".join(f"{h:>16s}" for h in header))
    for name, can in [("before", START), ("after", fit.value)]:
        rms = np.sqrt(np.mean(np.sum((reprojected(can) - np.asarray(clicked)) ** 2, axis=1)))
        centre = np.linalg.norm(np.asarray(can.center) - np.asarray(TRUTH.center))
        radius = abs(float(can.radius) - float(TRUTH.radius))
        angles = axis_angle_degrees(can, TRUTH), rotation_degrees(can, TRUTH)
        print(f"{name:8s}{rms:16.2f}{centre:16.4f}{radius:16.4f}{angles[0]:16.3f}{angles[1]:16.3f}")
    print(f"fit.rms_error = {float(fit.rms_error):.3f} px (clicks are whole pixels, ≈ 0.5 px of jitter)")

    texture = label()
    lights = (jaxtex.PointLight([3.0, -5.0, 4.0], [0.8, 0.8, 0.8]),)
    background = jnp.array([0.55, 0.6, 0.65])
    # One program for the three cans: their numbers as float32 arrays, so neither a Python float
    # (static to filter_jit) nor a weakly typed array (another cache key) compiles it again.
    render_can = eqx.filter_jit(
        lambda can: jaxtex.render(
            jaxtex.Scene(
                CAMERA,
                (jaxtex.SceneObject(can, jaxtex.Material(texture=texture, filter="trilinear")),),
                lights,
                ambient=0.35,
                background=background,
            ),
            SHAPE,
            supersample=2,
        )
    )

    def render(can):
        return render_can(jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), can))

    photo = np.asarray(render(TRUTH))

    def blended(can):
        image = 0.5 * photo + 0.5 * np.asarray(render(can))
        return mark(image, reprojected(can), [0.95, 0.1, 0.1], radius=2)

    panels = [mark(photo, np.asarray(clicked), [0.1, 0.9, 0.1]), blended(START), blended(fit.value)]
    gap = np.ones((SHAPE[0], 8, 3), np.float32)
    picture = np.concatenate([panels[0], gap, panels[1], gap, panels[2]], axis=1)
    iio.imwrite(args.out, (np.clip(picture, 0, 1) * 255).astype(np.uint8))
    print(f"wrote {args.out}: photo with clicks | before (the start) | after (the fit)")


if __name__ == "__main__":
    main()
