"""Tests whose work is a script in an interpreter of its own, started early and checked last.

The examples and the sharded-batch check each run `python SCRIPT` in a fresh
process (about 3½ minutes of compiling in all, one after another). The
in-process tests keep about one of the two cores busy, since XLA compiles on
one thread, so these scripts run beside them instead: `conftest.py` starts
every selected test's script when collection ends and moves those tests to
the end of the run, where each waits for its own script and checks what it
did. A test marked `@pytest.mark.background.with_args(command)` gets its
script's outcome from `outcome(request)`; `command(workdir)` returns the
script's `(argv, env)`, `env` None for this process's environment. (Not
`pytest.mark.background(command)`: a mark given one function as its only
argument marks that function instead, and the test is silently lost.)
"""

import dataclasses
import os
import pathlib
import shutil
import subprocess
import tempfile

TIMEOUT_S = 900  # how long a test waits for its script before killing it


@dataclasses.dataclass
class Outcome:
    """What a finished script did: its exit status, its output, and the folder it ran in."""

    returncode: int
    stdout: str
    stderr: str
    workdir: pathlib.Path


@dataclasses.dataclass
class _Job:
    process: subprocess.Popen
    workdir: pathlib.Path
    stdout: object
    stderr: object


_jobs: dict[str, _Job] = {}


def start(item) -> None:
    """Start the script of a collected test marked `background`, once."""
    marker = item.get_closest_marker("background")
    if marker is None or item.nodeid in _jobs:
        return
    workdir = pathlib.Path(tempfile.mkdtemp(prefix="jaxtex-script-"))
    argv, env = marker.args[0](workdir)
    # Output goes to files, not pipes: nobody reads a pipe until the test runs,
    # and a full pipe would stall the script.
    stdout, stderr = open(workdir / ".stdout", "w+"), open(workdir / ".stderr", "w+")
    env = None if env is None else {**os.environ, **env}
    process = subprocess.Popen(argv, cwd=workdir, env=env, stdout=stdout, stderr=stderr, text=True)
    _jobs[item.nodeid] = _Job(process, workdir, stdout, stderr)


def outcome(request) -> Outcome:
    """Wait for this test's script (started at collection) and return what it did."""
    start(request.node)  # a no-op unless collection was bypassed
    job = _jobs[request.node.nodeid]
    try:
        job.process.wait(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        job.process.kill()
        job.process.wait()
    job.stdout.seek(0)
    job.stderr.seek(0)
    return Outcome(job.process.returncode, job.stdout.read(), job.stderr.read(), job.workdir)


def stop_all() -> None:
    """End every script still running and remove the folders they ran in."""
    for job in _jobs.values():
        if job.process.poll() is None:
            job.process.kill()
            job.process.wait()
        job.stdout.close()
        job.stderr.close()
        shutil.rmtree(job.workdir, ignore_errors=True)
    _jobs.clear()
