"""Batched work sharded over a mesh of 4 fake CPU devices equals the one-device result.

The device count is fixed when XLA starts, so the check runs in a fresh
interpreter with XLA_FLAGS=--xla_force_host_platform_device_count=4.
"""

import os
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).parent / "scripts" / "sharded_batch.py"


def test_sharded_batches_match_one_device():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4", JAX_PLATFORMS="cpu")
    done = subprocess.run([sys.executable, str(SCRIPT)], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "all sharded checks passed" in done.stdout
    assert done.stdout.count("ok ") >= 7
