"""What every benchmark shares, in one module: the machine, one way to time, peers, shared inputs.

No benchmark imports another benchmark; each imports this module (and the
public `jaxtex` API). `benchmarks/README.md` states the contract these
helpers keep: medians over interleaved rounds in one process, ratios only
within one run, every peer checked to compute the same thing before it is
timed, compilation excluded (except in `compile_times.py`).

Importing this module puts the repository root first on `sys.path`, so that
a script run as `python benchmarks/X.py` measures the `jaxtex/` of the
checkout it sits in, not whichever copy the interpreter has installed.
"""

import datetime
import importlib
import importlib.util
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any, NamedTuple

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import jax  # noqa: E402  (after the path: jaxtex below must be this checkout's)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxtex  # noqa: E402

# The peers, by the name the tables use → the module that provides them.
PEERS = {"opencv": "cv2", "kornia": "kornia", "skimage": "skimage", "torch": "torch"}
INNER_S = 0.02  # seconds of back-to-back calls per case per round (see `time_calls`)


# ---------------------------------------------------------------- the machine


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _git(*args: str) -> str:
    try:
        done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=30)
        return done.stdout if done.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def revision() -> dict[str, Any]:
    """The jaxtex commit measured, and the files of `jaxtex/` that differ from it."""
    return {
        "commit": _git("rev-parse", "HEAD").strip() or "unknown",
        "uncommitted": [line[3:] for line in _git("status", "--porcelain", "--", "jaxtex").splitlines()],
        "jaxtex_path": str(Path(jaxtex.__file__).resolve().parent),
    }


def have(peer: str) -> bool:
    """Whether a peer (a key of `PEERS`, or a module name) can be imported, without importing it."""
    return importlib.util.find_spec(PEERS.get(peer, peer)) is not None


def versions() -> dict[str, str]:
    """Python, jax, jaxlib, jaxtex and the version of every peer installed."""
    import jaxlib

    out = {"python": platform.python_version(), "jax": jax.__version__, "jaxlib": jaxlib.__version__}
    for module in ("cv2", "torch", "kornia", "skimage", "optimistix", "equinox"):
        if have(module):
            out[module] = getattr(importlib.import_module(module), "__version__", "?")
    return out


def machine() -> dict[str, Any]:
    """What was measured on: CPU, cores, JAX device, versions, threads, load average, commit, date."""
    device = jax.devices()[0]
    threads = {}
    if have("torch"):
        import torch

        threads["torch"] = torch.get_num_threads()
    if have("cv2"):
        import cv2

        threads["cv2"] = cv2.getNumThreads()
    return {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "cpu_model": cpu_model(),
        "cores": os.cpu_count(),
        "system": f"{platform.system()} {platform.release()}",
        "jax_device": f"{device.platform}: {device.device_kind} (x{jax.device_count()})",
        "versions": versions(),
        "threads": threads,
        "load_average": os.getloadavg(),
        **revision(),
    }


def load_text(load: tuple[float, ...]) -> str:
    return ", ".join(f"{x:.1f}" for x in load)


def machine_lines(info: dict[str, Any], load_at_end: tuple[float, ...] | None = None) -> list[str]:
    """Markdown bullets describing `machine()`'s record (and the load average at the end of a run)."""
    changed = info.get("uncommitted", [])
    load = f"load average (1, 5, 15 min) at start {load_text(info['load_average'])}"
    if load_at_end is not None:
        load += f", at end {load_text(load_at_end)}"
    # The load when the run starts is other jobs' (by its end, it is mostly the run's own).
    busy = info["load_average"][0] > 0.5 * (info["cores"] or 1)
    load += (
        " — the machine was shared with other jobs, so absolute times are noisy; compare ratios"
        if busy
        else " — the machine was otherwise idle"
    )
    return [
        f"- CPU: {info['cpu_model']}, {info['cores']} cores ({info['system']})",
        f"- JAX device: {info['jax_device']}",
        "- versions: " + ", ".join(f"{k} {v}" for k, v in info["versions"].items()),
        "- threads: " + (", ".join(f"{k} {v}" for k, v in info["threads"].items()) or "defaults"),
        f"- run: {info['date']}; {load}",
        f"- jaxtex: commit {info['commit'][:10]}"
        + (
            f", with uncommitted changes to {', '.join(changed)}"
            if changed
            else ", no uncommitted changes in jaxtex/"
        )
        + f" (imported from `{info['jaxtex_path']}`)",
    ]


# ---------------------------------------------------------------- timing


class Timing(NamedTuple):
    """Seconds per call: medians over rounds of wall and CPU (process user + system) time; the first call."""

    wall: float
    cpu: float
    wall_min: float
    first: float
    rounds: int


def ready(fn: Callable, *args) -> Callable[[], Any]:
    """`fn(*args)` as a thunk that returns only when its result is computed (`jax.block_until_ready`)."""
    return lambda: jax.block_until_ready(fn(*args))


def time_calls(
    calls: dict[Hashable, Callable[[], Any]], rounds: int, inner_s: float = INNER_S, *, warm: bool = False
) -> dict:
    """Time thunks in interleaved rounds; `{key: Timing}`.

    Each thunk is called once first (for a jitted function: the compilation,
    recorded as `first` and excluded; skipped with `warm=True`, for thunks
    the caller has already called once, `first` then NaN) and once more to size its inner loop:
    a round calls it k = ⌈inner_s / one call⌉ times back to back and records
    the mean. Round r times every thunk once, in order, so a change of the
    machine's load during the run hits all cases alike; the medians over the
    rounds are returned. CPU time is `time.process_time` (all threads of the
    process), which another job's load hardly inflates.
    """
    inner, first = {}, {}
    for key, call in calls.items():
        first[key] = math.nan
        if not warm:
            t0 = time.perf_counter()
            call()
            first[key] = time.perf_counter() - t0
        t0 = time.perf_counter()
        call()
        inner[key] = max(1, math.ceil(inner_s / max(time.perf_counter() - t0, 1e-9)))
    wall: dict = {key: [] for key in calls}
    cpu: dict = {key: [] for key in calls}
    for _ in range(rounds):
        for key, call in calls.items():
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(inner[key]):
                call()
            wall[key].append((time.perf_counter() - t0) / inner[key])
            cpu[key].append((time.process_time() - c0) / inner[key])
    return {
        key: Timing(
            statistics.median(wall[key]), statistics.median(cpu[key]), min(wall[key]), first[key], rounds
        )
        for key in calls
    }


# ---------------------------------------------------------------- comparing peers


class Case(NamedTuple):
    """One timed entry of a comparison: which peer, what it needs installed, how to build its call.

    `build(problem)` returns a thunk computing the peer's result (blocking
    until it is ready); `convert` turns that result into the form the
    comparison's `check(problem, converted)` takes (outside the timed call:
    e.g. kornia's NCHW tensor to an HWC array); `check` raises if it differs
    from jaxtex's, else returns extra table cells (e.g. an error).
    """

    peer: str
    build: Callable[[dict], Callable[[], Any]]
    needs: tuple[str, ...] = ()
    convert: Callable[[Any], Any] = lambda result: result


def missing(case: Case) -> list[str]:
    return [m for m in case.needs if not have(m)]


def compare(
    title: str,
    problem: dict,
    cases: dict[str, Case],
    check: Callable[[dict, Any], dict[str, str]],
    *,
    rounds: int,
    baseline: str,
    unit: str | None = None,
    note: str = "",
) -> list[str]:
    """Check every available case against jaxtex, time them interleaved, and return a markdown table.

    Rows are sorted by median wall time; the ratio column divides each median
    by the `baseline` case's median of this same run (headed `× unit`; by
    default the baseline's peer, or its name where several cases share the peer).
    """
    calls, extras, skipped = {}, {}, []
    for name, case in cases.items():
        if missing(case):
            skipped.append(f"`{name}` (not installed: {', '.join(missing(case))})")
            continue
        call = case.build(problem)
        extras[name] = check(problem, case.convert(call()))
        calls[name] = call
    times = time_calls(calls, rounds, warm=True)  # the check's call compiled each
    extra_columns = list(dict.fromkeys(c for cells in extras.values() for c in cells))
    base = times[baseline].wall if baseline in times else None
    peers = [case.peer for case in cases.values()]
    if unit is None:
        unit = cases[baseline].peer if peers.count(cases[baseline].peer) == 1 else baseline
    lines = [f"### {title}", ""]
    if note:
        lines += [note, ""]
    lines += [
        f"| peer | case | median (ms) | min (ms) | CPU (ms) | × {unit} |"
        + "".join(f" {c} |" for c in extra_columns),
        "| --- | --- | ---: | ---: | ---: | ---: |" + " ---: |" * len(extra_columns),
    ]
    for name, t in sorted(times.items(), key=lambda item: item[1].wall):
        ratio = f"{t.wall / base:.2f}" if base else ""
        cells = "".join(f" {extras[name].get(c, '')} |" for c in extra_columns)
        times_text = f"{ms(t.wall)} | {ms(t.wall_min)} | {ms(t.cpu)}"
        lines.append(f"| {cases[name].peer} | {name} | {times_text} | {ratio} |{cells}")
    rounds_text = f"{rounds} interleaved rounds, medians; compile excluded."
    lines += ["", rounds_text + (" Skipped: " + ", ".join(skipped) + "." if skipped else ""), ""]
    return lines


def ms(seconds: float) -> str:
    """Milliseconds to three significant figures (whole numbers from 100 up)."""
    x = seconds * 1e3
    return f"{x:.3f}" if x < 1 else f"{x:.2f}" if x < 10 else f"{x:.1f}" if x < 100 else f"{x:.0f}"


def script_args(description: str, quick_rounds: int = 3, full_rounds: int = 10):
    """The command line every benchmark script takes: `--quick` (a smoke run: fewer rounds, and
    smaller or fewer cases where the script says so) and `--rounds`."""
    import argparse

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--quick", action="store_true", help=f"{quick_rounds} rounds and smaller cases")
    parser.add_argument("--rounds", type=int, default=None, help=f"timed rounds (default {full_rounds})")
    args = parser.parse_args()
    if args.rounds is None:
        args.rounds = quick_rounds if args.quick else full_rounds
    return args


# ---------------------------------------------------------------- shared inputs

# The 1024² warp's homography: the image corners to a quad in perspective (Δ3 ≠ 0: not affine).
WARP_SIZE = 1024
WARP_CORNERS = [[60, 30], [980, 110], [1010, 990], [20, 900]]


def random_image(shape: tuple[int, ...], seed: int = 0) -> np.ndarray:
    """Uniform float32 values in [0, 1): the test image of the speed benchmarks."""
    return np.random.default_rng(seed).random(shape, dtype=np.float32)


def corners_homography(size: int, corners_to) -> np.ndarray:
    """dst_from_src (float32, writable numpy) taking a size² image's pixel-centre corners to `corners_to`."""
    n = size - 1
    src = np.array([[0, 0], [n, 0], [n, n], [0, n]], np.float32)
    return np.array(jaxtex.quad_to_quad(jnp.asarray(src), jnp.asarray(corners_to, jnp.float32)))


def homography_numpy(src, dst) -> np.ndarray:
    """dst_from_src of 4 point pairs, H[2, 2] = 1, by numpy's solve of the 8×8 system (no jaxtex compile)."""
    rows, rhs = [], []
    for (x, y), (u, v) in zip(np.asarray(src, np.float64), np.asarray(dst, np.float64)):
        rows += [[x, y, 1, 0, 0, 0, -u * x, -u * y], [0, 0, 0, x, y, 1, -v * x, -v * y]]
        rhs += [u, v]
    return np.append(np.linalg.solve(np.array(rows), np.array(rhs)), 1.0).reshape(3, 3)


def warp_problem() -> tuple[np.ndarray, np.ndarray]:
    """The 1024²×3 float32 image and the perspective H of the warp and gradient benchmarks."""
    H = corners_homography(WARP_SIZE, WARP_CORNERS)
    assert abs(H[2, 0]) + abs(H[2, 1]) > 1e-5, "the benchmark's H must not be affine"
    return random_image((WARP_SIZE, WARP_SIZE, 3)), H


def map_points(H, points) -> np.ndarray:
    """Map (B, N, 2) points through (B, 3, 3) H in float64 numpy (independent of jaxtex)."""
    H = np.asarray(H, np.float64)
    p = np.concatenate([points, np.ones(points.shape[:-1] + (1,))], axis=-1) @ np.swapaxes(H, -1, -2)
    return p[..., :2] / p[..., 2:]


# ------------------------------------------- the anti-aliasing scenes (accuracy.py, aa_cost.py)

SCENE_TEXTURE = 512


def checkerboard(size: int = SCENE_TEXTURE, square: int = 8) -> np.ndarray:
    i = np.arange(size) // square
    return ((i[:, None] + i[None, :]) % 2).astype(np.float64)[..., None]


def ground_plane_homography(
    out_shape, *, tex=SCENE_TEXTURE, horizon=8.0, far_above_horizon=6.0, focal=384.0, width=6.0, lateral=0.4
):
    """dst_from_src of a texture lying on a ground plane, seen by a pinhole camera.

    Texture pixel (sx, sy) → s = (sx + ½)/tex, t = (sy + ½)/tex ∈ [0, 1];
    world X = width · (s − lateral), depth Z = Z_far − (Z_far − 1) t (the
    near edge t = 1 at depth 1); image x = cx + f X / Z, y = horizon + f h / Z,
    with f h chosen so that the near edge falls on the bottom row's lower
    edge and Z_far so that the far edge is `far_above_horizon` rows below
    the horizon.
    """
    out_h, out_w = out_shape
    fh = (out_h - 0.5) - horizon
    z_far = fh / far_above_horizon
    cx = (out_w - 1) / 2
    st = np.array([[1 / tex, 0, 0.5 / tex], [0, 1 / tex, 0.5 / tex], [0, 0, 1]])
    world = np.array([[width, 0, -width * lateral], [0, -(z_far - 1), z_far], [0, 0, 1]])
    camera = np.array([[focal, cx, 0], [0, horizon, fh], [0, 1, 0]])
    return camera @ world @ st


def photo_homography() -> np.ndarray:
    t = SCENE_TEXTURE
    src = np.array([[-0.5, -0.5], [t - 0.5, -0.5], [t - 0.5, t - 0.5], [-0.5, t - 0.5]])
    dst = np.array([[100.0, 24.0], [165.0, 36.0], [246.0, 182.0], [8.0, 170.0]])
    with jax.enable_x64(True):
        return np.asarray(jaxtex.quad_to_quad(jnp.asarray(src), jnp.asarray(dst)))


def scenes() -> list[dict]:
    """The two anti-aliasing scenes (described in `accuracy.py`'s docstring), float64 numpy."""
    import skimage.data

    astronaut = skimage.data.astronaut().astype(np.float64) / 255.0
    return [
        {
            "name": "checker",
            "title": "(a) checkerboard on a ground plane towards the horizon",
            "texture": checkerboard(),
            "out_shape": (256, 384),
            "wrap": "repeat",
            "H": ground_plane_homography((256, 384)),
            "ref_n": 64,
        },
        {
            "name": "astronaut",
            "title": "(b) skimage astronaut, minified and strongly tilted",
            "texture": astronaut,
            "out_shape": (192, 256),
            "wrap": "border",
            "H": photo_homography(),
            "ref_n": 32,
        },
    ]


def export_revision(rev: str, into: Path) -> str:
    """`jaxtex/` at git revision `rev`, as the package `jaxtex_at_rev` under `into`; returns its name.

    For before/after comparisons in one process: jaxtex's imports are
    relative, so the copy runs as it was at `rev`.
    """
    import io
    import tarfile

    archive = subprocess.run(
        ["git", "archive", rev, "jaxtex"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    (into / "jaxtex").rename(into / "jaxtex_at_rev")
    return "jaxtex_at_rev"
