"""Batched work sharded over a mesh of 4 fake CPU devices equals the one-device result.

The device count is fixed when XLA starts, so the check runs in a fresh
interpreter with XLA_FLAGS=--xla_force_host_platform_device_count=4, beside
the other tests (`tests/background.py`).
"""

import os
import pathlib
import sys

import background
import pytest

SCRIPT = pathlib.Path(__file__).parent / "scripts" / "sharded_batch.py"


def command(workdir):
    # The test process's own XLA flags (conftest.py) kept, the device count added.
    flags = f"{os.environ.get('XLA_FLAGS', '')} --xla_force_host_platform_device_count=4".strip()
    env = {"XLA_FLAGS": flags, "JAX_PLATFORMS": "cpu"}
    return [sys.executable, str(SCRIPT)], env


@pytest.mark.background.with_args(command)
def test_sharded_batches_match_one_device(request):
    done = background.outcome(request)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "all sharded checks passed" in done.stdout
    assert done.stdout.count("ok ") >= 7
