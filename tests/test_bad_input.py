"""The systematic bad-input table: every public name, every argument kind, every kind of bad input.

Each row gives one bad input to one argument of one public function (or a
class's constructor or method) and says what the caller gets: a
`ValueError`/`TypeError` whose message names the argument, a documented
mask or status, or finite output documented as correct. No other exception
type may escape, and no internal JAX error text may reach the user.

Structural rows are traced through `jax.eval_shape` (their arrays passed as
its arguments, so nothing is compiled and the table costs seconds); value
rows (NaN, degenerate geometry) run the cheapest functions on tiny shapes.
`docs/errors.md` holds the table's summary; `test_the_error_page_matches_the_table`
checks it (`python tests/test_bad_input.py --write` rewrites the page's table).

A public name of `jaxtex` that no row covers fails `test_every_public_name_is_covered`,
unless it is in `NO_ARRAYS` with a reason.
"""

import dataclasses
import pathlib
import re
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jaxtex

F = np.float32
# Texts of JAX's internals that must never reach a user.
INTERNAL = (
    "gather op",
    "Slice size",
    "dot_general",
    "TracerBoolConversionError",
    "broadcast_shapes",
    "ConcretizationTypeError",
    "Incompatible shapes for broadcasting",
    "jaxlib",
)

# Public names that take no arrays (or are results, never built by users), each with the reason.
NO_ARRAYS = {
    "AbstractFilter": "abstract base class; its subclasses are covered",
    "AbstractSurface": "abstract base class; its subclasses are covered",
    "Nearest": "a filter spec without fields",
    "Bilinear": "a filter spec without fields",
    "Bicubic": "a filter spec without fields",
    "FitResult": "an enumeration of result codes, returned by the fits",
    "HomographyFit": "a result container, returned by `fit_homography`",
    "AlignmentFit": "a result container, returned by `align_images`",
    "PoseFit": "a result container, returned by the pose and surface fits",
    "MipMap": "a packed layout built by `build_mipmap` (covered); its fields are not written by hand",
}

# What a caller gets, as the page words it.
VALUE_ERROR = "`ValueError` naming the argument"
TYPE_ERROR = "`TypeError` naming the argument and the dtype"
CONVERTED = "accepted: promoted to a floating dtype by JAX's rules"
OUTCOMES = {"ValueError": VALUE_ERROR, "TypeError": TYPE_ERROR, "converted": CONVERTED}


@dataclasses.dataclass(frozen=True)
class Row:
    """One bad input: `call()` gives it to `argument` of `function`, in the `family` of functions."""

    family: str
    function: str
    argument: str
    kind: str
    bad: str
    call: Callable
    expect: str  # "ValueError", "TypeError", "converted", or a sentence (a mask, a status, finite output)
    check: Callable | None = None  # for an outcome that returns: a predicate on the result
    xfail: str | None = (
        None  # the owner module and what is wrong, for a row whose fix is not in this file's scope
    )

    @property
    def id(self):
        return f"{self.function}-{self.argument}-{self.bad}"

    @property
    def outcome(self):
        return OUTCOMES.get(self.expect, self.expect)


# ---------------------------------------------------------------- the bad inputs of each argument kind
# kind → [(bad input in words, how to make it from a good value, the expected error)]


def _int(x):
    return np.asarray(x).astype(np.int32)


def _bool(x):
    return np.asarray(x).astype(bool)


def _half(x):
    return np.asarray(x).astype(np.float16)


DTYPES = [("int32", _int, "TypeError"), ("bool", _bool, "TypeError"), ("float16", _half, "TypeError")]
BAD = {
    "points": [("wrong trailing shape", lambda x: x[..., :1], "ValueError"), *DTYPES],
    "point set": [("wrong rank", lambda x: x[0], "ValueError"), *DTYPES],
    "quad": [("three corners", lambda x: x[:3], "ValueError"), *DTYPES],
    "weights": [("wrong length", lambda x: x[:-1], "ValueError"), ("int32", _int, "TypeError")],
    "vector3": [("wrong shape", lambda x: x[..., :2], "ValueError"), *DTYPES],
    "uv": [("wrong shape", lambda x: x[..., :1], "ValueError"), *DTYPES],
    "matrix3": [("wrong rank", lambda x: x[None], "ValueError"), *DTYPES],
    "jacobian": [("wrong trailing shape", lambda x: x[..., :1], "ValueError"), *DTYPES],
    "image": [
        ("wrong rank", lambda x: x[..., 0], "ValueError"),
        ("empty", lambda x: x[:0], "ValueError"),
        ("uint8", lambda x: np.asarray(x).astype(np.uint8), "TypeError"),
        *DTYPES[1:],
    ],
    "height field": [("wrong rank", lambda x: x[..., 0], "ValueError"), ("int32", _int, "TypeError")],
    "scalar": [("wrong rank", lambda x: np.stack([x, x]), "ValueError"), ("int32", _int, "TypeError")],
    "values": [("int32", _int, "TypeError"), ("float16", _half, "TypeError")],
    "count": [
        ("zero", lambda x: 0, "ValueError"),
        ("negative", lambda x: -1, "ValueError"),
        ("float", lambda x: 2.5, "ValueError"),
    ],
    "option": [("unknown word", lambda x: "no-such-word", "ValueError")],
    "size": [
        ("zero size", lambda x: (0, 4), "ValueError"),
        ("negative size", lambda x: (-1, 4), "ValueError"),
        ("one number", lambda x: (4,), "ValueError"),
    ],
    "integer image": [
        ("float32", lambda x: np.asarray(x, F), "TypeError"),
        ("int32", _int, "TypeError"),
        ("bool", _bool, "TypeError"),
    ],
    "float image": [("int32", _int, "TypeError"), ("bool", _bool, "TypeError")],
    "grey image": [("wrong rank", lambda x: x[0], "ValueError")],
    "image of any layout": [("wrong rank", lambda x: x[0], "ValueError")],
    "one-channel image": [("three channels", lambda x: np.repeat(x, 3, axis=-1), "ValueError")],
}


@dataclasses.dataclass(frozen=True)
class Spec:
    """A public callable with good arguments: `arrays` are traced by `jax.eval_shape`, `others` are not."""

    family: str
    call: Callable
    arrays: dict = dataclasses.field(default_factory=dict)  # name → (kind, good value)
    others: dict = dataclasses.field(default_factory=dict)  # name → (kind, good value)
    traced: bool = True  # False: called as is (a constructor of concrete values)
    expect: dict = dataclasses.field(default_factory=dict)  # (argument, bad) → outcome, where not the kind's
    promotes: bool = (
        False  # element-wise geometry: integer, bool and float16 arrays are promoted, not refused
    )


def a(*shape, fill=0.5):
    return np.full(shape, fill, F)


def _run(spec: Spec, arrays: dict, others: dict):
    if not spec.traced:
        return spec.call(**arrays, **others)
    return jax.eval_shape(lambda arr: spec.call(**arr, **others), arrays)


def rows_of(name: str, spec: Spec):
    arrays = {k: v for k, (_, v) in spec.arrays.items()}
    others = {k: v for k, (_, v) in spec.others.items()}
    for group, values in (("arrays", arrays), ("others", others)):
        for argument, (kind, good) in getattr(spec, group).items():
            for bad, make, expect in BAD[kind]:
                # bool and float16 once per callable (its first array), int32 on every array.
                if bad in ("bool", "float16") and argument != next(iter(spec.arrays), None):
                    continue
                changed = dict(values, **{argument: make(good)})
                pair = (changed, others) if group == "arrays" else (arrays, changed)
                if spec.promotes and bad in ("int32", "bool", "float16"):
                    expect = "converted"
                expect = spec.expect.get((argument, bad), expect)
                row = Row(
                    spec.family,
                    name,
                    argument,
                    kind,
                    bad,
                    call=lambda pair=pair: _run(spec, *pair),
                    expect=expect,
                    check=_floating if expect == "converted" else None,
                )
                yield row


def _floating(result) -> bool:
    """Every array of the result floating point (or a bool mask)."""
    leaves = jax.tree_util.tree_leaves(result)
    return all(
        jnp.issubdtype(x.dtype, jnp.floating) or x.dtype == bool for x in leaves if hasattr(x, "dtype")
    )


# ---------------------------------------------------------------- the callables and their good arguments

QUAD = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]], F)
SRC = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0], [2.0, 1.0]], F)
EYE = np.eye(3, dtype=F)
IMAGE = a(6, 5, 2)
SPHERE = jaxtex.Sphere(np.zeros(3, F), F(1.0))
CYLINDER = jaxtex.Cylinder(np.zeros(3, F), F(1.0), F(2.0))
PLANE = jaxtex.Plane(np.zeros(3, F), np.array([1.0, 0, 0], F), np.array([0, 1.0, 0], F))
CAMERA = jaxtex.PinholeCamera.look_at([0.0, -5.0, 0.0], [0.0, 0.0, 0.0], (8, 8))
MIPMAP = jaxtex.build_mipmap(a(8, 8, 1))
FLAT = lambda uv: jnp.zeros((), uv.dtype)  # noqa: E731
SCENE = jaxtex.Scene(CAMERA, (jaxtex.SceneObject(SPHERE),))
RAY = {
    "origin": ("vector3", np.array([0.0, -5.0, 0.0], F)),
    "direction": ("vector3", np.array([0.0, 1.0, 0.0], F)),
}

SPECS: dict[str, Spec] = {
    # homographies
    "apply_homography": Spec(
        "homographies", jaxtex.apply_homography, {"H": ("matrix3", EYE), "points": ("points", a(3, 2))}
    ),
    "homography_from_points": Spec(
        "homographies",
        jaxtex.homography_from_points,
        {"src": ("point set", QUAD), "dst": ("point set", QUAD), "weights": ("weights", a(4))},
    ),
    "homography_jacobian": Spec(
        "homographies", jaxtex.homography_jacobian, {"H": ("matrix3", EYE), "points": ("points", a(3, 2))}
    ),
    "invert_homography": Spec("homographies", jaxtex.invert_homography, {"H": ("matrix3", EYE)}),
    "normalize_homography": Spec("homographies", jaxtex.normalize_homography, {"H": ("matrix3", EYE)}),
    "orient_homography": Spec(
        "homographies",
        jaxtex.orient_homography,
        {"H": ("matrix3", EYE), "points": ("point set", QUAD), "weights": ("weights", a(4))},
    ),
    "quad_is_valid": Spec("homographies", jaxtex.quad_is_valid, {"quad": ("quad", QUAD)}),
    "quad_to_quad": Spec(
        "homographies", jaxtex.quad_to_quad, {"src_quad": ("quad", QUAD), "dst_quad": ("quad", QUAD)}
    ),
    "quad_to_square": Spec("homographies", jaxtex.quad_to_square, {"quad": ("quad", QUAD)}),
    "square_to_quad": Spec("homographies", jaxtex.square_to_quad, {"quad": ("quad", QUAD)}),
    # coordinates and colour
    "pixel_to_uv": Spec(
        "coordinates and colour",
        jaxtex.pixel_to_uv,
        {"xy": ("points", a(3, 2))},
        {"shape": ("size", (6, 5))},
        promotes=True,
    ),
    "uv_to_pixel": Spec(
        "coordinates and colour",
        jaxtex.uv_to_pixel,
        {"uv": ("points", a(3, 2))},
        {"shape": ("size", (6, 5))},
        promotes=True,
    ),
    "srgb_to_linear": Spec("coordinates and colour", jaxtex.srgb_to_linear, {"srgb": ("values", a(4))}),
    "linear_to_srgb": Spec("coordinates and colour", jaxtex.linear_to_srgb, {"linear": ("values", a(4))}),
    # sampling and warps
    "sample": Spec(
        "sampling and warps",
        jaxtex.sample,
        {"texture": ("image", IMAGE), "uv": ("points", a(3, 2))},
        {"filter": ("option", "bilinear"), "wrap": ("option", "clamp")},
    ),
    "remap": Spec(
        "sampling and warps",
        jaxtex.remap,
        {"image": ("image", IMAGE), "source_xy": ("points", a(3, 2))},
        {"filter": ("option", "bilinear"), "wrap": ("option", "border")},
    ),
    "warp_backward": Spec(
        "sampling and warps",
        jaxtex.warp_backward,
        {"image": ("image", IMAGE), "H": ("matrix3", EYE)},
        {
            "out_shape": ("size", (4, 3)),
            "filter": ("option", "bilinear"),
            "wrap": ("option", "border"),
            "supersample": ("count", 1),
            "image_gradient": ("option", "auto"),
        },
    ),
    "warp_forward": Spec(
        "sampling and warps",
        jaxtex.warp_forward,
        {"image": ("image", IMAGE), "H": ("matrix3", EYE)},
        {"out_shape": ("size", (4, 3)), "splat": ("option", "nearest")},
    ),
    # MIP mapping and filters
    "build_mipmap": Spec(
        "MIP mapping and filters",
        jaxtex.build_mipmap,
        {"texture": ("image", a(8, 8, 1))},
        {"levels": ("count", 2)},
    ),
    "sample_mipmap": Spec(
        "MIP mapping and filters",
        jaxtex.sample_mipmap,
        {"uv": ("points", a(3, 2)), "jacobian": ("jacobian", a(3, 2, 2, fill=0.1))},
        {"mipmap": ("mipmap", MIPMAP), "filter": ("option", "trilinear"), "wrap": ("option", "clamp")},
    ),
    "mip_level": Spec(
        "MIP mapping and filters",
        jaxtex.mip_level,
        {"jacobian": ("jacobian", a(3, 2, 2))},
        {"texture_shape": ("size", (8, 8)), "measure": ("option", "gl")},
    ),
    "uv_jacobian": Spec(
        "MIP mapping and filters",
        lambda pixel: jaxtex.uv_jacobian(lambda p: p / 8, pixel),
        {"pixel": ("points", a(3, 2))},
    ),
    "ewa_tap_count": Spec(
        "MIP mapping and filters", jaxtex.ewa_tap_count, {}, {"max_anisotropy": ("count", 8)}, traced=False
    ),
    "Anisotropic": Spec(
        "MIP mapping and filters",
        jaxtex.Anisotropic,
        {},
        {"max_anisotropy": ("count", 8), "axes": ("option", "columns")},
        traced=False,
    ),
    "EWA": Spec("MIP mapping and filters", jaxtex.EWA, {}, {"max_anisotropy": ("count", 8)}, traced=False),
    "NearestMipmap": Spec(
        "MIP mapping and filters", jaxtex.NearestMipmap, {}, {"measure": ("option", "gl")}, traced=False
    ),
    "Trilinear": Spec(
        "MIP mapping and filters", jaxtex.Trilinear, {}, {"measure": ("option", "gl")}, traced=False
    ),
    # environment maps
    "latlong_uv": Spec("environment maps", jaxtex.latlong_uv, {"direction": ("vector3", a(3, 3))}),
    "spheremap_uv": Spec("environment maps", jaxtex.spheremap_uv, {"direction": ("vector3", a(3, 3))}),
    "cube_face_uv": Spec("environment maps", jaxtex.cube_face_uv, {"direction": ("vector3", a(3, 3))}),
    "reflect": Spec(
        "environment maps", jaxtex.reflect, {"d": ("vector3", a(3, 3)), "n": ("vector3", a(3, 3))}
    ),
    "cube_from_function": Spec(
        "environment maps",
        jaxtex.cube_from_function,
        {},
        {"f": ("callable", lambda d: d), "size": ("count", 2)},
    ),
    "sample_latlong": Spec(
        "environment maps",
        jaxtex.sample_latlong,
        {"env": ("image", a(4, 8, 2)), "direction": ("vector3", a(3, 3))},
        {"filter": ("option", "bilinear")},
    ),
    "sample_spheremap": Spec(
        "environment maps",
        jaxtex.sample_spheremap,
        {"env": ("image", a(4, 4, 2)), "direction": ("vector3", a(3, 3))},
        {"filter": ("option", "bilinear")},
    ),
    "sample_cube": Spec(
        "environment maps",
        jaxtex.sample_cube,
        {"direction": ("vector3", a(3, 3))},
        {"faces": ("cube faces", a(6, 2, 2, 1)), "filter": ("option", "bilinear")},
    ),
    # shading and displacement
    "phong": Spec(
        "shading and displacement",
        jaxtex.phong,
        {
            "normal": ("vector3", a(3)),
            "to_viewer": ("vector3", a(3)),
            "to_lights": ("vector3", a(2, 3)),
            "light_intensity": ("values", a(2, 3)),
        },
        promotes=True,
    ),
    "bump_normal": Spec(
        "shading and displacement",
        jaxtex.bump_normal,
        {
            "normal": ("vector3", a(3)),
            "p_u": ("vector3", a(3)),
            "p_v": ("vector3", a(3)),
            "b_u": ("scalar", F(0.1)),
            "b_v": ("scalar", F(0.1)),
        },
        promotes=True,
    ),
    "height_gradient": Spec(
        "shading and displacement",
        jaxtex.height_gradient,
        {"height_field": ("height field", a(4, 4, 1)), "uv": ("uv", a(2))},
        {"wrap": ("option", "repeat")},
    ),
    "displace": Spec(
        "shading and displacement",
        jaxtex.displace,
        {"point": ("vector3", a(3)), "normal": ("vector3", a(3)), "distance": ("scalar", F(0.1))},
        promotes=True,
    ),
    "displaced_point": Spec(
        "shading and displacement",
        lambda uv: jaxtex.displaced_point(SPHERE, FLAT, uv),
        {"uv": ("uv", a(2))},
        promotes=True,
    ),
    "displaced_normal": Spec(
        "shading and displacement",
        lambda uv: jaxtex.displaced_normal(SPHERE, FLAT, uv),
        {"uv": ("uv", a(2))},
        promotes=True,
    ),
    "intersect_displaced": Spec(
        "shading and displacement",
        lambda steps, **ray: jaxtex.intersect_displaced(SPHERE, FLAT, 0.1, **ray, steps=steps),
        RAY,
        {"steps": ("count", 4)},
        promotes=True,
    ),
    "o_map": Spec(
        "shading and displacement",
        lambda method, **kw: jaxtex.o_map(SPHERE, **kw, method=method),
        {"point": ("vector3", a(3)), "normal": ("vector3", a(3))},
        {"method": ("option", "object_normal")},
        promotes=True,
    ),
    # surfaces
    "Sphere": Spec(
        "surfaces", jaxtex.Sphere, {"center": ("vector3", a(3)), "radius": ("scalar", F(1.0))}, promotes=True
    ),
    "Cylinder": Spec(
        "surfaces",
        jaxtex.Cylinder,
        {
            "center": ("vector3", a(3)),
            "radius": ("scalar", F(1.0)),
            "height": ("scalar", F(2.0)),
            "world_from_local": ("matrix3", EYE),
        },
        promotes=True,
    ),
    "Plane": Spec(
        "surfaces",
        jaxtex.Plane,
        {
            "origin": ("vector3", a(3)),
            "u_axis": ("vector3", np.array([1.0, 0, 0], F)),
            "v_axis": ("vector3", np.array([0, 1.0, 0], F)),
        },
        promotes=True,
    ),
    # camera and scene
    "PinholeCamera": Spec(
        "camera and scene",
        jaxtex.PinholeCamera,
        {
            "focal": ("uv", a(2, fill=8.0)),
            "principal": ("uv", a(2)),
            "world_from_camera": ("camera pose", np.eye(3, 4, dtype=F)),
        },
        promotes=True,
    ),
    "PinholeCamera.ray": Spec("camera and scene", CAMERA.ray, {"pixel": ("uv", a(2))}, promotes=True),
    "PointLight": Spec(
        "camera and scene",
        jaxtex.PointLight,
        {"position": ("vector3", a(3)), "intensity": ("values", a(3))},
        promotes=True,
    ),
    "DirectionalLight": Spec(
        "camera and scene",
        jaxtex.DirectionalLight,
        {"direction": ("vector3", a(3)), "intensity": ("values", a(3))},
        promotes=True,
    ),
    "Material": Spec(
        "camera and scene",
        jaxtex.Material,
        {"texture": ("image", IMAGE)},
        {"wrap": ("option", "repeat"), "filter": ("option", "bilinear")},
    ),
    "SceneObject": Spec(
        "camera and scene", jaxtex.SceneObject, {}, {"surface": ("surface", SPHERE)}, traced=False
    ),
    "Scene": Spec(
        "camera and scene",
        jaxtex.Scene,
        {},
        {"camera": ("camera", CAMERA), "objects": ("objects", SCENE.objects)},
        traced=False,
    ),
    "render_pixel": Spec(
        "camera and scene",
        lambda pixel: jaxtex.render_pixel(SCENE, pixel),
        {"pixel": ("uv", a(2))},
        promotes=True,
    ),
    "render": Spec(
        "camera and scene",
        lambda **kw: jaxtex.render(SCENE, **kw),
        {},
        {"shape": ("size", (2, 2)), "supersample": ("count", 1), "block_size": ("count", 4)},
    ),
    # fits
    "fit_homography": Spec(
        "fits",
        jaxtex.fit_homography,
        {"src": ("point set", SRC), "dst": ("point set", SRC), "weights": ("weights", a(5))},
        {"loss": ("option", "transfer"), "max_steps": ("count", 2), "num_hypotheses": ("count", 2)},
    ),
    "align_images": Spec(
        "fits",
        jaxtex.align_images,
        {"template": ("image", a(8, 8, 1)), "image": ("image", a(8, 8, 1))},
        {"levels": ("count", 1), "filter": ("option", "bilinear"), "max_steps": ("count", 2)},
    ),
    "fit_camera_pose": Spec(
        "fits",
        lambda **kw: jaxtex.fit_camera_pose(**kw, camera=CAMERA),
        {"points": ("point set", a(6, 3)), "pixels": ("point set", a(6, 2)), "weights": ("weights", a(6))},
        {"max_steps": ("count", 2)},
    ),
    "fit_cylinder": Spec(
        "fits",
        lambda **kw: jaxtex.fit_cylinder(**kw, camera=CAMERA, init=CYLINDER),
        {"uv": ("point set", a(6, 2)), "pixels": ("point set", a(6, 2))},
        {"max_steps": ("count", 2)},
    ),
    "fit_sphere": Spec(
        "fits",
        lambda **kw: jaxtex.fit_sphere(**kw, camera=CAMERA, init=SPHERE),
        {"uv": ("point set", a(6, 2)), "pixels": ("point set", a(6, 2))},
        {"max_steps": ("count", 2)},
    ),  # images and other libraries
    "image_to_float": Spec(
        "images and other libraries",
        jaxtex.image_to_float,
        {"image": ("integer image", np.zeros((2, 3, 1), np.uint8))},
    ),
    "image_to_uint": Spec(
        "images and other libraries", jaxtex.image_to_uint, {"image": ("float image", a(2, 3, 1))}
    ),
    "add_channel_axis": Spec(
        "images and other libraries", jaxtex.add_channel_axis, {"image": ("grey image", a(2, 3))}
    ),
    "squeeze_channel_axis": Spec(
        "images and other libraries",
        jaxtex.squeeze_channel_axis,
        {"image": ("one-channel image", a(2, 3, 1))},
    ),
    "channels_last": Spec(
        "images and other libraries", jaxtex.channels_last, {"image": ("image of any layout", a(3, 2, 4))}
    ),
    "channels_first": Spec(
        "images and other libraries", jaxtex.channels_first, {"image": ("image of any layout", a(2, 4, 3))}
    ),
    "opencv_dsize": Spec(
        "images and other libraries", jaxtex.opencv_dsize, {}, {"shape": ("size", (6, 5))}, traced=False
    ),
    "shape_from_opencv_dsize": Spec(
        "images and other libraries",
        jaxtex.shape_from_opencv_dsize,
        {},
        {"dsize": ("size", (5, 6))},
        traced=False,
    ),
    "to_opencv_warp": Spec("images and other libraries", jaxtex.to_opencv_warp, {"H": ("matrix3", EYE)}),
    "from_opencv_warp": Spec("images and other libraries", jaxtex.from_opencv_warp, {"M": ("matrix3", EYE)}),
    "to_skimage_warp": Spec("images and other libraries", jaxtex.to_skimage_warp, {"H": ("matrix3", EYE)}),
    "to_kornia_normalized": Spec(
        "images and other libraries",
        jaxtex.to_kornia_normalized,
        {"H": ("matrix3", EYE)},
        {"src_shape": ("size", (6, 5)), "dst_shape": ("size", (4, 3))},
    ),
    "from_kornia_normalized": Spec(
        "images and other libraries",
        jaxtex.from_kornia_normalized,
        {"H_normalized": ("matrix3", EYE)},
        {"src_shape": ("size", (6, 5)), "dst_shape": ("size", (4, 3))},
    ),
    "plane_homography": Spec(
        "camera and scene",
        lambda **kw: jaxtex.plane_homography(CAMERA, PLANE, **kw),
        {},
        {"texture_shape": ("size", (6, 5))},
    ),
    "PinholeCamera.from_pose": Spec(
        "camera and scene",
        jaxtex.PinholeCamera.from_pose,
        {
            "K": ("matrix3", np.diag(np.array([8.0, 8.0, 1.0], F))),
            "R": ("matrix3", EYE),
            "t": ("vector3", a(3)),
        },
    ),
    "PinholeCamera.from_opencv": Spec(
        "camera and scene",
        jaxtex.PinholeCamera.from_opencv,
        {
            "K": ("matrix3", np.diag(np.array([8.0, 8.0, 1.0], F))),
            "rvec": ("vector3", a(3)),
            "tvec": ("vector3", a(3)),
        },
    ),
}

# Kinds whose bad inputs are the value rows below (or none: a callable, a pytree of the library's own).
for _kind in ("callable", "mipmap", "surface", "camera", "objects", "cube faces", "camera pose"):
    BAD.setdefault(_kind, [])
BAD["surface"] = [("not a surface", lambda x: np.zeros(3), "TypeError")]
BAD["cube faces"] = [("wrong rank", lambda x: x[0], "ValueError"), ("int32", _int, "TypeError")]
BAD["camera pose"] = [("wrong shape", lambda x: x[:, :3], "ValueError"), ("int32", _int, "TypeError")]

# Surface methods: the surface closed over, the method's arrays traced.
for _name, _surface in (("Sphere", SPHERE), ("Cylinder", CYLINDER), ("Plane", PLANE)):
    SPECS[f"{_name}.point"] = Spec("surfaces", _surface.point, {"uv": ("uv", a(2))}, promotes=True)
    SPECS[f"{_name}.uv"] = Spec("surfaces", _surface.uv, {"point": ("vector3", a(3))}, promotes=True)
    SPECS[f"{_name}.intersect"] = Spec("surfaces", _surface.intersect, RAY, promotes=True)
    SPECS[f"{_name}.height_above"] = Spec(
        "surfaces", _surface.height_above, {"point": ("vector3", a(3))}, promotes=True
    )


# ---------------------------------------------------------------- value rows: degenerate geometry, NaN


VALUE_ROWS = [
    Row(
        "surfaces",
        "Sphere",
        "radius",
        "scalar",
        "zero radius",
        lambda: jaxtex.Sphere(a(3), 0.0),
        "ValueError",
    ),
    Row(
        "surfaces",
        "Sphere",
        "radius",
        "scalar",
        "negative radius",
        lambda: jaxtex.Sphere(a(3), -1.0),
        "ValueError",
    ),
    Row("surfaces", "Sphere", "radius", "scalar", "NaN", lambda: jaxtex.Sphere(a(3), np.nan), "ValueError"),
    Row(
        "surfaces",
        "Cylinder",
        "radius",
        "scalar",
        "zero radius",
        lambda: jaxtex.Cylinder(a(3), 0.0, 1.0),
        "ValueError",
    ),
    Row(
        "surfaces",
        "Cylinder",
        "height",
        "scalar",
        "zero height",
        lambda: jaxtex.Cylinder(a(3), 1.0, 0.0),
        "ValueError",
    ),
    Row(
        "surfaces",
        "Cylinder",
        "world_from_local",
        "matrix3",
        "zero-length axis",
        lambda: jaxtex.Cylinder(a(3), 1.0, 1.0, np.diag([1.0, 1.0, 0.0])),
        "ValueError",
    ),
    Row(
        "surfaces",
        "Plane",
        "u_axis",
        "vector3",
        "parallel axes",
        lambda: jaxtex.Plane(a(3), [1.0, 0, 0], [2.0, 0, 0]),
        "ValueError",
    ),
    Row(
        "surfaces",
        "Plane",
        "v_axis",
        "vector3",
        "zero axis",
        lambda: jaxtex.Plane(a(3), [1.0, 0, 0], [0.0, 0, 0]),
        "ValueError",
    ),
    Row(
        "camera and scene",
        "Scene",
        "reflectivity",
        "scalar",
        "reflectivity without environment",
        lambda: jaxtex.Scene(CAMERA, (jaxtex.SceneObject(SPHERE, jaxtex.Material(reflectivity=1.0)),)),
        "ValueError",
    ),
]


def _jit_intersect(make):
    """`make(value).intersect` of a ray through the origin, with `value` traced."""
    ray = (jnp.array([0.0, -5.0, 0.0]), jnp.array([0.0, 1.0, 0.0]))
    return jax.jit(lambda v: make(v).intersect(*ray))


NO_HIT = "mask: `intersect` gives hit = False, t = 0"
INTERSECTS = {
    "zero radius (traced)": ("Sphere", "radius", lambda r: jaxtex.Sphere(jnp.zeros(3), r), 0.0),
    "negative radius (traced)": ("Sphere", "radius", lambda r: jaxtex.Sphere(jnp.zeros(3), r), -1.0),
    "zero height (traced)": ("Cylinder", "height", lambda h: jaxtex.Cylinder(jnp.zeros(3), 1.0, h), 0.0),
    "zero-length axis (traced)": (
        "Cylinder",
        "world_from_local",
        lambda s: jaxtex.Cylinder(jnp.zeros(3), 1.0, 1.0, jnp.diag(jnp.stack([jnp.cos(s), jnp.cos(s), s]))),
        0.0,
    ),
    "parallel axes (traced)": (
        "Plane",
        "u_axis",
        lambda s: jaxtex.Plane(
            jnp.zeros(3), jnp.array([1.0, 0, 0]), jnp.stack([s, jnp.zeros(()), jnp.zeros(())])
        ),
        1.0,
    ),
}
for _bad, (_fn, _arg, _make, _value) in INTERSECTS.items():
    VALUE_ROWS.append(
        Row(
            "surfaces",
            f"{_fn}.intersect",
            _arg,
            "scalar" if _fn != "Plane" else "vector3",
            _bad,
            lambda m=_make, v=_value: _jit_intersect(m)(v),
            NO_HIT,
            check=lambda out: not bool(out[1]) and float(out[0]) == 0.0,
        )
    )

_APPLY = jax.jit(lambda H, p: jaxtex.apply_homography(H, p, return_valid=True))
_SQUARE_TO_QUAD = jax.jit(jaxtex.square_to_quad)
_SAMPLE = jax.jit(lambda uv: jaxtex.sample(IMAGE, uv))
NAN_H = EYE.copy()
NAN_H[0, 1] = np.nan
INF_POINTS = np.array([[np.inf, 0.0], [1.0, 1.0]], F)
COLLINEAR = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.0, 2.0]], F)
VALUE_ROWS += [
    # An empty image with a MIP filter is refused as empty, not with a `levels` range the user never gave.
    Row(
        "sampling and warps",
        "warp_backward",
        "image",
        "image",
        "empty, with a MIP filter",
        lambda: jax.eval_shape(
            lambda im: jaxtex.warp_backward(im, EYE, (4, 3), filter="trilinear"), a(0, 3, 1)
        ),
        "ValueError",
    ),
    Row(
        "homographies",
        "apply_homography",
        "H",
        "matrix3",
        "NaN",
        lambda: _APPLY(NAN_H, a(2, 2)),
        "status: `return_valid=True` gives valid = False",
        check=lambda out: not np.any(out[1]),
    ),
    Row(
        "homographies",
        "apply_homography",
        "points",
        "points",
        "inf",
        lambda: _APPLY(EYE, INF_POINTS),
        "status: `return_valid=True` gives valid = False",
        check=lambda out: not out[1][0] and out[1][1],
    ),
    Row(
        "homographies",
        "square_to_quad",
        "quad",
        "quad",
        "three corners collinear",
        lambda: _SQUARE_TO_QUAD(COLLINEAR),
        "finite: the zero matrix (its warp covers nothing)",
        check=lambda H: np.all(np.asarray(H) == 0),
    ),
    Row(
        "sampling and warps",
        "sample",
        "uv",
        "points",
        "NaN",
        lambda: _SAMPLE(np.full((1, 2), np.nan, F)),
        "finite: the border value (0)",
        check=lambda out: np.all(np.asarray(out) == 0),
    ),
]


def all_rows() -> list[Row]:
    rows = [row for name, spec in SPECS.items() for row in rows_of(name, spec)]
    return rows + VALUE_ROWS


ROWS = all_rows()


# ---------------------------------------------------------------- the checks


def names_argument(message: str, argument: str) -> bool:
    """Whether `message` names `argument`: in backticks, maybe qualified (`Sphere.radius`), or `argument=`."""
    name = re.escape(argument)
    return bool(re.search(rf"`(?:[\w\[\]]+\.)*{name}`|\b{name}=", message))


def check_row(row: Row) -> None:
    try:
        result = row.call()
    except (ValueError, TypeError) as error:
        message = str(error)
        assert not any(text in message for text in INTERNAL), f"internal JAX text reached the user: {message}"
        assert type(error).__name__ == row.expect, (
            f"expected {row.outcome}, got {type(error).__name__}: {message}"
        )
        assert names_argument(message, row.argument), f"the message does not name `{row.argument}`: {message}"
        return
    assert row.expect not in ("ValueError", "TypeError"), f"expected {row.outcome}, got a result"
    if row.check is not None:
        assert row.check(result), f"expected {row.outcome}, got {result}"


def _param(row):
    marks = [pytest.mark.xfail(strict=True, reason=row.xfail)] if row.xfail else []
    return pytest.param(row, id=row.id, marks=marks)


@pytest.mark.parametrize("row", [_param(r) for r in ROWS])
def test_bad_input(row):
    check_row(row)


def test_every_public_name_is_covered():
    public = {n for n in dir(jaxtex) if not n.startswith("_") and n != "__version__"}
    public -= {n for n in public if not callable(getattr(jaxtex, n))}
    covered = {row.function.split(".")[0] for row in ROWS}
    missing = sorted(public - covered - set(NO_ARRAYS))
    assert not missing, f"public names without a bad-input row (add them to SPECS or NO_ARRAYS): {missing}"
    assert not set(NO_ARRAYS) & covered, "a name in NO_ARRAYS has rows: remove it from NO_ARRAYS"


# ---------------------------------------------------------------- drawn by hypothesis


@settings(max_examples=10, deadline=None)
@given(st.floats(max_value=0.0, allow_infinity=True) | st.just(float("nan")))
def test_any_radius_that_is_not_positive_is_refused_naming_it(radius):
    with pytest.raises(ValueError, match=r"`Sphere\.radius` must be positive"):
        jaxtex.Sphere(np.zeros(3), radius)
    with pytest.raises(ValueError, match=r"`Cylinder\.radius` must be positive"):
        jaxtex.Cylinder(np.zeros(3), radius, 1.0)


@settings(max_examples=10, deadline=None)
@given(st.floats(-1e3, 1e3, allow_nan=False), st.floats(1e-3, 1e3))
def test_parallel_plane_axes_of_any_length_are_refused(scale, length):
    u = np.array([length, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"`Plane\.u_axis` and `Plane\.v_axis` must span a plane"):
        jaxtex.Plane(np.zeros(3), u, scale * u)


@settings(max_examples=15, deadline=None)
@given(st.text(min_size=1, max_size=12))
def test_an_unknown_option_word_is_refused_naming_the_option(word):
    for option, supported in (
        ("wrap", ("clamp", "border", "repeat", "mirror")),
        ("filter", ("nearest", "bilinear", "bicubic")),
    ):
        if word in supported:
            continue
        with pytest.raises(ValueError, match=rf"Unknown {option}="):
            jax.eval_shape(lambda uv, option=option: jaxtex.sample(IMAGE, uv, **{option: word}), a(2))


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 8), st.sampled_from([np.nan, np.inf, -np.inf]))
def test_a_non_finite_entry_of_H_gives_valid_false(entry, value):
    H = EYE.copy()
    H.flat[entry] = value
    _, valid = _APPLY(H, a(2, 2))
    assert not np.any(valid)


def test_offset_shells_keep_their_radius_and_hit_as_before():
    # `offset` is the internal path: a shell's radius may be ≤ 0 (no error), and it
    # still intersects as a sphere of radius |r|, as the displacement march expects.
    inner = SPHERE.offset(-1.5)
    assert float(inner.radius) == -0.5
    t, hit = inner.intersect(np.array([0.0, -5.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    assert bool(hit) and float(t) == pytest.approx(4.5)


def test_a_traced_reflectivity_without_environment_is_documented_as_no_effect():
    # Built under a trace the value cannot be checked; nothing raises (see `Scene`'s docstring).
    material = jax.eval_shape(lambda r: jaxtex.Material(reflectivity=r), F(1.0))
    assert material.reflectivity.shape == ()
    scene = jaxtex.Scene(CAMERA, (jaxtex.SceneObject(SPHERE, jaxtex.Material(reflectivity=0.0)),))
    assert scene.environment is None  # a zero reflectivity is harmless, so accepted


# ---------------------------------------------------------------- docs/errors.md

PAGE = pathlib.Path(__file__).parent.parent / "docs" / "errors.md"
BEGIN, END = "<!-- table: begin -->", "<!-- table: end -->"
HEADER = "| family | argument kind | bad input | what you get | functions |\n| --- | --- | --- | --- | --- |"


def page_table() -> list[str]:
    """The page's table, one line per (family, argument kind, bad input, outcome), with its functions."""
    groups: dict[tuple, set] = {}
    for row in ROWS:
        outcome = row.outcome + (" — pending, see below" if row.xfail else "")
        groups.setdefault((row.family, row.kind, row.bad, outcome), set()).add(f"`{row.function}`")
    order = list(dict.fromkeys(spec.family for spec in SPECS.values()))
    keys = sorted(groups, key=lambda k: (order.index(k[0]), k))
    return [f"| {' | '.join(k)} | {', '.join(sorted(groups[k]))} |" for k in keys]


def test_the_error_page_matches_the_table():
    text = PAGE.read_text()
    assert BEGIN in text and END in text, f"{PAGE} must hold the table between {BEGIN} and {END}"
    body = text.split(BEGIN)[1].split(END)[0].strip().splitlines()[2:]  # after the header and the rule
    assert body == page_table(), "docs/errors.md is out of date: run `python tests/test_bad_input.py --write`"


def write_page() -> None:
    """Replace the page's table by the one the rows give."""
    head, rest = PAGE.read_text().split(BEGIN)
    tail = rest.split(END)[1]
    PAGE.write_text(f"{head}{BEGIN}\n{HEADER}\n" + "\n".join(page_table()) + f"\n{END}{tail}")


if __name__ == "__main__":
    # `python tests/test_bad_input.py --write` updates docs/errors.md; without it, prints the table.
    import sys

    if "--write" in sys.argv:
        write_page()
    else:
        print(HEADER)
        print("\n".join(page_table()))
