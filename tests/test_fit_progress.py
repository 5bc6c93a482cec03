"""Progress on long work: every fit's `verbose=True` prints each solver step, under jit too.

The lines come from `jax.debug.print`, which runs a Python callback from the
runtime and writes to `sys.stdout`: pytest's `capsys` captures it once
`jax.effects_barrier()` has flushed the pending prints.

Compile time dominates, so the printing itself is run for two fits (one
eager, one under the caller's jit, small problems); that all five hold the
print, and that `verbose=False` holds none (no operation at all: the default
program is unchanged), is checked on their lowered programs (no compile).
"""

import functools
import re

import jax
import jax.numpy as jnp
import numpy as np
from helpers import host_callbacks

import jaxtex

STEP = r"step \d+, loss "


def _points(n=8, seed=0):
    rng = np.random.default_rng(seed)
    src = rng.uniform(0, 100, (n, 2))
    H = np.array([[1.05, 0.02, 3.0], [-0.01, 0.97, -2.0], [1e-4, 2e-5, 1.0]])
    p = np.concatenate([src, np.ones((n, 1))], axis=1) @ H.T
    dst = p[:, :2] / p[:, 2:] + rng.normal(0, 0.3, (n, 2))
    return jnp.asarray(src, jnp.float32), jnp.asarray(dst, jnp.float32)


def _camera_problem(n=8, seed=1):
    """Points in front of a camera at the origin looking along +z, and their pixels (float32)."""
    rng = np.random.default_rng(seed)
    points = np.concatenate([rng.uniform(-1, 1, (n, 2)), rng.uniform(4, 6, (n, 1))], axis=1)
    focal, principal = np.array([200.0, 200.0]), np.array([80.0, 60.0])
    pixels = focal * points[:, :2] / points[:, 2:] + principal + rng.normal(0, 0.2, (n, 2))
    camera = jaxtex.PinholeCamera(
        jnp.asarray(focal, jnp.float32), jnp.asarray(principal, jnp.float32), jnp.eye(3, 4, dtype=jnp.float32)
    )
    return jnp.asarray(points, jnp.float32), jnp.asarray(pixels, jnp.float32), camera


def _images(size=32):
    """A smooth random image and the same shifted by (0.7, −0.4) px (float32, one channel)."""
    rng = np.random.default_rng(2)
    y, x = np.mgrid[0:size, 0:size].astype(np.float64)
    freqs = rng.uniform(0.05, 0.3, (6, 2))
    phases = rng.uniform(0, 2 * np.pi, 6)

    def image(dx, dy):
        return sum(np.sin(f[0] * (x - dx) + f[1] * (y - dy) + ph) for f, ph in zip(freqs, phases))[..., None]

    return jnp.asarray(image(0, 0), jnp.float32), jnp.asarray(image(0.7, -0.4), jnp.float32)


def _surfaces():
    """A cylinder, a sphere, a camera, uv and pixels (lowered only: the values do not matter)."""
    camera = jaxtex.PinholeCamera.look_at(jnp.array([3.0, -4.0, 1.5]), jnp.zeros(3), (120, 160))
    cylinder = jaxtex.Cylinder(jnp.zeros(3), 0.5, 1.0, jnp.eye(3))
    sphere = jaxtex.Sphere(jnp.zeros(3), 0.5, jnp.eye(3))
    uv = jnp.asarray(np.random.default_rng(3).uniform(0.1, 0.9, (8, 2)), jnp.float32)
    return camera, cylinder, sphere, uv, jnp.zeros((8, 2), jnp.float32)


def _lines(capsys, label):
    jax.effects_barrier()
    out = capsys.readouterr().out
    return [line for line in out.splitlines() if line.startswith(label)], out


def test_verbose_prints_each_step_eagerly_and_under_the_callers_jit(capsys):
    src, dst = _points()
    fit = jaxtex.fit_homography(src, dst, verbose=True)
    lines, out = _lines(capsys, "fit_homography: ")
    assert len(lines) == int(fit.num_steps) and lines, out
    assert all(re.search(STEP, line) for line in lines), out
    assert lines[0].startswith("fit_homography: step 0, loss ")

    template, image = _images()
    align = jax.jit(functools.partial(jaxtex.align_images, levels=2, max_steps=8, verbose=True))
    aligned = align(template, image)
    _, out = _lines(capsys, "")
    for k in (0, 1):  # every level says which it is; the coarsest runs first
        level = [line for line in out.splitlines() if line.startswith(f"align_images level {k}: ")]
        assert len(level) == int(aligned.num_steps[k]) and level, out
        assert all(re.search(STEP, line) for line in level), out
    assert out.index("align_images level 1: ") < out.index("align_images level 0: ")


def test_every_fit_holds_the_print_only_with_verbose(capsys):
    # The printing fits' programs hold a host callback; the default ones none.
    src, dst = _points()
    points, pixels, pinhole = _camera_problem()
    camera, cylinder, sphere, uv, observed = _surfaces()
    template, image = _images()
    calls = {
        "fit_homography": lambda **o: jaxtex.fit_homography(src, dst, **o),
        "fit_camera_pose": lambda **o: jaxtex.fit_camera_pose(points, pixels, pinhole, **o),
        "fit_cylinder": lambda **o: jaxtex.fit_cylinder(uv, observed, camera, init=cylinder, **o),
        "fit_sphere": lambda **o: jaxtex.fit_sphere(uv, observed, camera, init=sphere, **o),
        "align_images": lambda **o: jaxtex.align_images(template, image, levels=2, **o),
    }
    for name, call in calls.items():
        assert host_callbacks(functools.partial(call, verbose=True)), name
    # The default: no print, indeed no host callback of any kind (the other three fits'
    # default programs are checked in tests/test_fit.py and tests/test_surface_fit.py).
    for name in ("fit_sphere", "align_images"):
        assert host_callbacks(calls[name]) == set(), name
    jax.effects_barrier()
    assert capsys.readouterr().out == ""  # tracing prints nothing either
