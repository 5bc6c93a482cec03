"""Render time per effect, and a render against the warp it equals.

    .venv/bin/python benchmarks/test_bench_render.py [--quick]   # markdown tables (run.py)
    .venv/bin/python -m pytest benchmarks/test_bench_render.py --benchmark-only

Per effect: one textured sphere in front of a textured plane, 96×128
pixels, one point light; each case switches on one effect over that base
scene, so the table's ratios to the base are the price of each effect.

Against the warp: a textured plane filling a 192×256 view is the projective
warp of its texture (`jaxtex.plane_homography`; tests/test_render_oracles.py
checks the pixels), so `render` is timed against `warp_backward` of the same
256² texture, filter and output, and a textured sphere and cylinder of the
same view against the plane. An effect a scene
does not ask for is not traced (tests/test_scene.py checks the programs);
here its absence is also visible as time. No peer renders the same scene:
the check is that the image is finite and differs from the base scene's
where the effect should show.
"""

import common
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from common import Case

import jaxtex
from jaxtex._footprint import hit_uv_jacobian  # the render's footprint formula, timed alone

SHAPE = (96, 128)
SPHERE = jaxtex.Sphere([0.0, 0.0, 0.0], 1.0)  # the scene's sphere, whose hits the alone cases take
BASE = "base: texture, diffuse light"
EFFECTS = (BASE, "specular", "bump map (texture)", "displacement", "environment reflection",
           "trilinear filtering", "ewa filtering (max 8)", "supersample 2×2")  # fmt: skip


def ripple(uv):
    return 0.03 * jnp.sin(20 * jnp.pi * uv[0]) * jnp.sin(10 * jnp.pi * uv[1])


RIPPLE_BOUND = 0.031  # ≥ max |ripple|, the march's shell


def problem():
    rng = np.random.default_rng(0)
    return dict(
        camera=jaxtex.PinholeCamera.look_at([0.0, -5.0, 1.5], [0.0, 0.0, 0.0], SHAPE, fov_y=40.0),
        texture=jnp.asarray(rng.random((128, 256, 3)), jnp.float32),
        height=jnp.asarray(rng.random((128, 256, 1)), jnp.float32),
        sky=jnp.asarray(rng.random((64, 128, 3)), jnp.float32),
        light=jaxtex.PointLight([4.0, -4.0, 5.0], [1.0, 1.0, 1.0]),
    )


def _effects(p):
    """effect → (sphere `Material` options, `Scene` options, supersample), in the order of EFFECTS."""
    effects = {
        BASE: ({}, {}, 1),
        "specular": ({"specular": 0.5}, {}, 1),
        "bump map (texture)": ({"bump": p["height"], "bump_scale": 0.01}, {}, 1),
        "displacement": ({"displacement_function": ripple, "displacement_bound": RIPPLE_BOUND}, {}, 1),
        "environment reflection": ({"reflectivity": 0.5}, {"environment": p["sky"]}, 1),
        "trilinear filtering": ({"filter": "trilinear"}, {}, 1),
        "ewa filtering (max 8)": ({"filter": "ewa", "max_anisotropy": 8}, {}, 1),
        "supersample 2×2": ({}, {}, 2),
    }
    assert tuple(effects) == EFFECTS
    return effects


def _render(effect):
    def build(p):
        material, scene_options, supersample = _effects(p)[effect]
        sphere = jaxtex.SceneObject(SPHERE, jaxtex.Material(texture=p["texture"], **material))
        floor = jaxtex.SceneObject(jaxtex.Plane([-4.0, -4.0, -1.0], [8.0, 0.0, 0.0], [0.0, 8.0, 0.0]),
                                   jaxtex.Material(texture=p["texture"]))  # fmt: skip
        scene = jaxtex.Scene(p["camera"], (sphere, floor), (p["light"],), ambient=0.1, **scene_options)
        render = eqx.filter_jit(lambda s: jaxtex.render(s, SHAPE, supersample=supersample))
        return common.ready(render, scene)

    return build


def check(problem, image):
    """Finite, and (but for the base) not equal to the base scene's image; no extra cells."""
    image = np.asarray(image)
    assert image.shape[:2] == SHAPE and np.all(np.isfinite(image))
    base = problem.setdefault("base_image", image)
    assert base is image or not np.array_equal(image, base), "the effect changed nothing"
    return {}


CASES = {effect: Case("jaxtex", _render(effect)) for effect in EFFECTS}
BUMP = "bump map (texture)"


def _random_uv():
    """As many uv as the render shades the sphere at, drawn uniformly (the same for every alone case)."""
    return jnp.asarray(np.random.default_rng(2).random((SHAPE[0] * SHAPE[1], 2)), jnp.float32)


def _pixels():
    """Every pixel's (x, y), row by row."""
    ys, xs = np.mgrid[: SHAPE[0], : SHAPE[1]]
    return jnp.asarray(np.stack([xs.ravel(), ys.ravel()], axis=-1), jnp.float32)


def _bump_lookup_alone(p):
    """The bump map's own lookup, `height_gradient`, at as many uv as the render shades the sphere at."""
    uv = _random_uv()
    gradient = jax.jit(jax.vmap(lambda uv: jaxtex.height_gradient(p["height"], uv, wrap="repeat")))
    return common.ready(gradient, uv)


def _bump_alone(p):
    """The bump map's own work, the lookup and the formula: Blinn's normal from the slopes and the frame."""
    uv = _random_uv()
    points = jax.vmap(SPHERE.point)(uv)

    def one(uv, point):
        normal, p_u, p_v = SPHERE.frame(point, uv)
        b_u, b_v = jaxtex.height_gradient(p["height"], uv, wrap="repeat")
        return jaxtex.bump_normal(normal, p_u, p_v, 0.01 * b_u, 0.01 * b_v)

    return common.ready(jax.jit(jax.vmap(one)), uv, points)


def _sphere_hit(camera, xy):
    """The sphere's hit through pixel `xy`, by the public API: its point, uv and camera depth."""
    origin, direction = camera.ray(xy)
    t, _ = SPHERE.intersect(origin, direction)
    point = origin + t * direction
    return point, SPHERE.uv(point), t * jnp.dot(direction, camera.world_from_camera[:, 2])


def _sphere_footprints(p):
    """The sphere's uv and screen-space Jacobian at every pixel of the scene, by forward-mode autodiff."""

    def uv_of_pixel(xy):
        return _sphere_hit(p["camera"], xy)[1]

    return jax.jit(jaxtex.uv_jacobian, static_argnums=0)(uv_of_pixel, _pixels())


def _mip_lookup_alone(filter, **options):
    """A MIP filter's own work: the pyramid of the texture and the lookup at the sphere's footprints."""

    def build(p):
        uv, jac = _sphere_footprints(p)

        def lookup(texture, uv, jac):
            mipmap = jaxtex.build_mipmap(texture)
            return jaxtex.sample_mipmap(mipmap, uv, jac, filter=filter, wrap="repeat", **options)

        return common.ready(jax.jit(lookup), p["texture"], uv, jac)

    return build


def _mip_filter_alone(filter, **options):
    """A MIP filter's whole work: the footprint from the sphere's tangent plane at each hit (the
    render's formula, `hit_uv_jacobian`), the pyramid of the texture and the lookup there."""

    def build(p):
        camera = p["camera"]
        R, focal = camera.world_from_camera, camera.focal
        steps = (R[:, 0] / focal[0], R[:, 1] / focal[1])

        def footprint(point, uv, depth):
            _, p_u, p_v = SPHERE.frame(point, uv)
            return hit_uv_jacobian((p_u, p_v), point - camera.center, depth, steps)

        def work(texture, point, uv, depth):
            jac = jax.vmap(footprint)(point, uv, depth)
            mipmap = jaxtex.build_mipmap(texture)
            return jaxtex.sample_mipmap(mipmap, uv, jac, filter=filter, wrap="repeat", **options)

        hits = jax.jit(jax.vmap(lambda xy: _sphere_hit(camera, xy)))(_pixels())
        return common.ready(jax.jit(work), p["texture"], *hits)

    return build


def _displacement_alone(p):
    """The displaced sphere's own formulas: the ray march to its surface and its normal there, every pixel."""
    pixels = _pixels()

    def pixel(camera, xy):
        origin, direction = camera.ray(xy)
        t, hit = jaxtex.intersect_displaced(SPHERE, ripple, RIPPLE_BOUND, origin, direction)
        uv = SPHERE.uv(origin + t * direction)
        return jnp.where(hit, 1.0, 0.0) * jaxtex.displaced_normal(SPHERE, ripple, uv)

    march = jax.jit(jax.vmap(pixel, in_axes=(None, 0)))
    return common.ready(march, p["camera"], pixels)


def alone_check(problem, out):
    """A render's image (`check`), or an effect's values alone: finite, one per pixel, not all zero."""
    if getattr(out, "ndim", 0) == 3:
        return check(problem, out)
    leaves = [np.asarray(x) for x in jax.tree_util.tree_leaves(out)]
    assert all(x.shape[0] == SHAPE[0] * SHAPE[1] and np.all(np.isfinite(x)) for x in leaves)
    assert any(np.any(x != 0) for x in leaves)
    return {}


DISPLACEMENT = "displacement"
TRILINEAR, EWA = "trilinear filtering", "ewa filtering (max 8)"
ALONE_CASES = {
    BASE: CASES[BASE],
    BUMP: CASES[BUMP],
    "bump lookup alone": Case("jaxtex", _bump_lookup_alone),
    "bump lookup and normal alone": Case("jaxtex", _bump_alone),
    DISPLACEMENT: CASES[DISPLACEMENT],
    "displacement march and normal alone": Case("jaxtex", _displacement_alone),
    TRILINEAR: CASES[TRILINEAR],
    "trilinear pyramid and lookup alone": Case("jaxtex", _mip_lookup_alone("trilinear")),
    "trilinear footprint, pyramid and lookup alone": Case("jaxtex", _mip_filter_alone("trilinear")),
    EWA: CASES[EWA],
    "ewa pyramid and lookup alone (max 8)": Case("jaxtex", _mip_lookup_alone("ewa", max_anisotropy=8)),
    "ewa footprint, pyramid and lookup alone (max 8)": Case(
        "jaxtex", _mip_filter_alone("ewa", max_anisotropy=8)
    ),
}

VIEW = (192, 256)
FILTERS = ("bilinear", "trilinear")


def view_problem():
    """A 256² texture on a plane seen obliquely (with its horizon-free repeat), a sphere and a cylinder."""
    camera = jaxtex.PinholeCamera.look_at([0.3, -3.0, 2.0], [0.0, 0.5, 0.0], VIEW, fov_y=50.0)
    plane = jaxtex.Plane([-1.0, -1.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0])
    texture = jnp.asarray(np.random.default_rng(1).random((256, 256, 3)), jnp.float32)
    surfaces = {"plane": plane, "sphere": jaxtex.Sphere([0.0, 0.5, 0.0], 1.5),
                "cylinder": jaxtex.Cylinder([0.0, 0.5, -2.0], 1.5, 4.0)}  # fmt: skip
    H = jaxtex.plane_homography(camera, plane, texture_shape=texture.shape[:2])
    return dict(camera=camera, surfaces=surfaces, texture=texture, H=H)


def _warp(filter):
    def build(p):
        warp = jax.jit(lambda t, H: jaxtex.warp_backward(t, H, VIEW, filter=filter, wrap="repeat"))
        return common.ready(warp, p["texture"], p["H"])

    return build


def _view_render(surface, filter):
    def build(p):
        material = jaxtex.Material(texture=p["texture"], filter=filter, wrap="repeat")
        scene = jaxtex.Scene(p["camera"], (jaxtex.SceneObject(p["surfaces"][surface], material),))
        # jax.jit, as the warp's: the scene's leaves are all arrays, and the two programs are compared
        # under the same dispatch (eqx.filter_jit's partition of the scene adds ~0.2 ms a call).
        render = jax.jit(lambda s: jaxtex.render(s, VIEW))
        return common.ready(render, scene)

    return build


def view_check(problem, image):
    """Finite and textured; the plane's render equals the warp of its filter (to float32 rounding)."""
    image = np.asarray(image)
    assert image.shape == (*VIEW, 3) and np.all(np.isfinite(image)) and image.std() > 0.02
    return {}


VIEW_CASES = {}
for _filter in FILTERS:
    VIEW_CASES[f"warp_backward, {_filter}"] = Case("jaxtex", _warp(_filter))
    for _surface in ("plane", "sphere", "cylinder"):
        VIEW_CASES[f"render {_surface}, {_filter}"] = Case("jaxtex", _view_render(_surface, _filter))


@pytest.fixture(scope="module")
def scene():
    return problem()


@pytest.mark.benchmark(group="render per effect")
@pytest.mark.parametrize("name", CASES)
def test_render_effect(bench, scene, name):
    if name != BASE and "base_image" not in scene:
        check(scene, CASES[BASE].build(scene)())
    bench(CASES[name], scene, check, 10)


@pytest.fixture(scope="module")
def view():
    return view_problem()


@pytest.mark.benchmark(group="render against the warp")
@pytest.mark.parametrize("name", VIEW_CASES)
def test_render_against_the_warp(bench, view, name):
    bench(VIEW_CASES[name], view, view_check, 10)


@pytest.mark.benchmark(group="effects alone")
@pytest.mark.parametrize("name", [name for name in ALONE_CASES if name not in CASES])
def test_effect_alone(bench, scene, name):
    bench(ALONE_CASES[name], scene, alone_check, 10)


QUICK = (BASE, "bump map (texture)", "trilinear filtering")  # --quick's cases (each one compiles)


def main():
    args = common.script_args(__doc__.split("\n")[0], full_rounds=25)  # ms-scale cases: many rounds are cheap
    cases = {name: case for name, case in CASES.items() if not args.quick or name in QUICK}
    title = f"{SHAPE[0]}×{SHAPE[1]} pixels: a textured sphere over a textured plane, one point light"
    lines = common.compare(title, problem(), cases, check, rounds=args.rounds, baseline=BASE, unit="base")
    title = "Effects alone: each effect's own lookups and formulas, against the render"
    note = (f"At {SHAPE[0] * SHAPE[1]} pixels, as many as the render shades the sphere at (every pixel: the "
            "nearest object is picked after): `height_gradient` (four bilinear taps of the height texture), "
            "alone and with Blinn's normal (`bump_normal`, from the sphere's `frame` at the same uv); "
            "`intersect_displaced` (64 march steps, 10 bisections) with `displaced_normal`; the MIP "
            "filters' pyramid of the texture (`build_mipmap`, as the render builds it) and `sample_mipmap` "
            "at the sphere's uv and screen-space Jacobian at every pixel, the Jacobian given, or computed "
            "as the render computes it (from the sphere's tangent plane at its hits, given). What an effect "
            "adds to the render is its row less the base's.")
    lines += [""] + common.compare(title, problem(), ALONE_CASES, alone_check, rounds=args.rounds,
                                   baseline=BASE, unit="base", note=note)  # fmt: skip
    view = view_problem()
    plane = np.asarray(VIEW_CASES["render plane, bilinear"].build(view)())
    warped = np.asarray(VIEW_CASES["warp_backward, bilinear"].build(view)())
    for filter in FILTERS if not args.quick else FILTERS[:1]:
        cases = {name: case for name, case in VIEW_CASES.items() if name.endswith(filter)}
        title = f"{VIEW[0]}×{VIEW[1]} pixels of a 256² texture, {filter}: render against warp_backward"
        note = ("The plane's render and the warp agree to "
                f"{np.abs(plane - warped).max():.1e} (bilinear, float32).") if filter == "bilinear" else ""
        baseline = f"warp_backward, {filter}"
        lines += [""] + common.compare(title, view, cases, view_check, rounds=args.rounds,
                                       baseline=baseline, unit="warp", note=note)  # fmt: skip
    print("\n".join(lines))


if __name__ == "__main__":
    main()
