"""Render time per effect: what each effect a scene asks for costs.

    .venv/bin/python benchmarks/test_bench_render.py [--quick]   # markdown table (run.py)
    .venv/bin/python -m pytest benchmarks/test_bench_render.py --benchmark-only

One textured sphere in front of a textured plane, 96×128 pixels, one point
light; each case switches on one effect over that base scene, so the
table's ratios to the base are the price of each effect. An effect a scene
does not ask for is not traced (tests/test_scene.py checks the programs);
here its absence is also visible as time. No peer renders the same scene:
the check is that the image is finite and differs from the base scene's
where the effect should show.
"""

import common
import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from common import Case

import jaxtex

SHAPE = (96, 128)
BASE = "base: texture, diffuse light"
EFFECTS = (BASE, "specular", "bump map (texture)", "displacement", "environment reflection",
           "trilinear filtering", "ewa filtering (max 8)", "supersample 2×2")  # fmt: skip


def ripple(uv):
    return 0.03 * jnp.sin(20 * jnp.pi * uv[0]) * jnp.sin(10 * jnp.pi * uv[1])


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
        "displacement": ({"displacement_function": ripple, "displacement_bound": 0.031}, {}, 1),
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
        sphere = jaxtex.SceneObject(jaxtex.Sphere([0.0, 0.0, 0.0], 1.0),
                                    jaxtex.Material(texture=p["texture"], **material))  # fmt: skip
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


@pytest.fixture(scope="module")
def scene():
    return problem()


@pytest.mark.benchmark(group="render per effect")
@pytest.mark.parametrize("name", CASES)
def test_render_effect(bench, scene, name):
    if name != BASE and "base_image" not in scene:
        check(scene, CASES[BASE].build(scene)())
    bench(CASES[name], scene, check, 10)


QUICK = (BASE, "bump map (texture)", "trilinear filtering")  # --quick's cases (each one compiles)


def main():
    args = common.script_args(__doc__.split("\n")[0])
    cases = {name: case for name, case in CASES.items() if not args.quick or name in QUICK}
    title = f"{SHAPE[0]}×{SHAPE[1]} pixels: a textured sphere over a textured plane, one point light"
    print(
        "\n".join(
            common.compare(title, problem(), cases, check, rounds=args.rounds, baseline=BASE, unit="base")
        )
    )


if __name__ == "__main__":
    main()
