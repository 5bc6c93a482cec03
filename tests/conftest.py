"""Test-process settings: float64 available, rank promotion an error, bounded hypothesis,
and the scripts of `background`-marked tests started early, once per run (`tests/background.py`).

x64 is enabled for the whole process so that gradients can be checked
against finite differences in float64; tests of float32 inputs still assert
float32 outputs (see `tests/helpers.py:assert_dtype`).
"""

import os

# XLA's CPU backend at optimization level 0 (no LLVM optimization passes) and
# with its classic loop emitters rather than the MLIR fusion emitters, for the
# tests: their programs are small and run once or twice, so compiling them is
# most of the suite's time, and running them unoptimized costs little. The
# classic emitters compile about 2.5× faster (the DLT's program 2.0 → 0.8 s,
# its gradient 4.9 → 2.0 s); the HLO, and so every value up to rounding, is
# the same. The scripts of `background` tests inherit them; the benchmarks run
# with XLA's defaults.
os.environ["XLA_FLAGS"] = " ".join(
    [
        os.environ.get("XLA_FLAGS", ""),
        "--xla_backend_optimization_level=0",
        "--xla_cpu_use_fusion_emitters=false",
    ]
).strip()

import background
import jax
import pytest
from hypothesis import settings

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

# Values are drawn, never shapes (a new shape recompiles); no deadline, since
# the first example of a test pays for compilation.
settings.register_profile("jaxtex", deadline=None, max_examples=25, derandomize=True)
settings.load_profile("jaxtex")


def pytest_sessionstart(session):
    # The test extra pins the CPU build of torch; a CUDA build means the
    # install went wrong (several GB pulled for nothing).
    import torch

    if torch.version.cuda is not None:
        pytest.exit(f"torch {torch.__version__} is a CUDA build; install torch==2.13.0 (CPU).", returncode=3)


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "background(command): the test checks a script started at collection (tests/background.py)"
    )
    background.configure(config)


@pytest.hookimpl(optionalhook=True)  # an xdist hook: absent without xdist or with -p no:xdist
def pytest_configure_node(node):
    background.configure_node(node)


def pytest_collection_modifyitems(items):
    # Last, so that their scripts have had the rest of the run to finish (a stable sort).
    items.sort(key=lambda item: item.get_closest_marker("background") is not None)


def pytest_collection_finish(session):
    if session.config.option.collectonly:
        return
    for item in session.items:
        background.start(item)


def pytest_unconfigure(config):
    background.finish(config)
