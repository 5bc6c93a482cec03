"""Tests whose work is a script in an interpreter of its own, started once, early, and checked last.

The examples and the sharded-batch check each run `python SCRIPT` in a fresh
process (a few minutes of compiling in all). They run beside the in-process
tests instead of after them: when collection ends, each selected test's
script is started in the background, and those tests are moved to the end
of the run, where each waits for its own script and checks what it did.

A test marked `@pytest.mark.background.with_args(command)` gets its script's
outcome from `outcome(request)`; `command(workdir)` returns the script's
`(argv, env)`, `env` None for this process's environment. (Not
`pytest.mark.background(command)`: a mark given one function as its only
argument marks that function instead, and the test is silently lost.)

Once per run, with or without pytest-xdist. Under xdist every worker collects
every test and the controller collects none, so the run's folder is made by
the process that owns the run (the controller, or the only process) and
handed to the workers (`config.workerinput`); the first process to claim a
test's job folder (an atomic `mkdir`) starts its script. The script runs
under this file's own runner (`python background.py JOB`), detached, which
waits for it and then writes its exit status to `JOB/status` — so a test on
any worker can wait for a script that another worker started, even after
that worker has exited. The owner of the run kills what is still running
and removes the folder at the end.
"""

import contextlib
import dataclasses
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

TIMEOUT_S = 900  # how long a script may run before its runner kills it
_POLL_S = 0.5
_KEY = "jaxtex_background_dir"  # the run folder's key in xdist's workerinput
_RUN_DIR = pytest.StashKey[pathlib.Path]()


@dataclasses.dataclass
class Outcome:
    """What a finished script did: its exit status, its output, and the folder it ran in."""

    returncode: int
    stdout: str
    stderr: str
    workdir: pathlib.Path


# --- The run's folder: made by its owner, found by the workers ---------------------------


def is_owner(config) -> bool:
    """Whether this process owns the run: the xdist controller, or the one process without xdist."""
    return not hasattr(config, "workerinput")


def configure(config) -> None:
    """Make the run's folder (owner) or find it (xdist worker)."""
    if is_owner(config):
        config.stash[_RUN_DIR] = pathlib.Path(tempfile.mkdtemp(prefix="jaxtex-scripts-"))
    else:
        config.stash[_RUN_DIR] = pathlib.Path(config.workerinput[_KEY])


def configure_node(node) -> None:
    """Tell an xdist worker where the run's folder is."""
    node.workerinput[_KEY] = str(node.config.stash[_RUN_DIR])


def _run_dir(config) -> pathlib.Path:
    return config.stash[_RUN_DIR]


def _job_dir(config, nodeid: str) -> pathlib.Path:
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in nodeid)
    return _run_dir(config) / safe


# --- Starting and waiting ------------------------------------------------------------


def start(item) -> None:
    """Start the script of a collected test marked `background`, unless some process already has."""
    marker = item.get_closest_marker("background")
    if marker is None:
        return
    job = _job_dir(item.config, item.nodeid)
    try:
        job.mkdir()  # the claim: exactly one process of the run succeeds
    except FileExistsError:
        return
    workdir = job / "work"
    workdir.mkdir()
    argv, env = marker.args[0](workdir)
    (job / "spec.json").write_text(json.dumps({"argv": argv, "cwd": str(workdir)}))
    env = None if env is None else {**os.environ, **env}
    # Detached (its own session): it outlives the worker that started it, and
    # the owner can end it with its children by process group.
    runner = subprocess.Popen(
        [sys.executable, __file__, str(job)],
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=open(job / "runner.stderr", "w"),  # noqa: SIM115 (the runner's own errors, if any)
        start_new_session=True,
    )
    (job / "pid").write_text(str(runner.pid))


def outcome(request) -> Outcome:
    """Wait for this test's script (started when collection ended) and return what it did."""
    start(request.node)  # a no-op unless collection was bypassed
    job = _job_dir(request.config, request.node.nodeid)
    status = job / "status"
    deadline = time.monotonic() + TIMEOUT_S + 60  # the runner kills the script at TIMEOUT_S
    while not status.exists():
        if time.monotonic() > deadline:
            raise TimeoutError(f"no status from the script of {request.node.nodeid} in {job}")
        time.sleep(_POLL_S)
    returncode = int(status.read_text())
    stdout = (job / "stdout").read_text()
    stderr = (job / "stderr").read_text() + (job / "runner.stderr").read_text()
    return Outcome(returncode, stdout, stderr, job / "work")


def finish(config) -> None:
    """(Owner) End every script still running and remove the run's folder."""
    if not is_owner(config):
        return
    run_dir = _run_dir(config)
    for job in run_dir.iterdir() if run_dir.exists() else ():
        pid_file = job / "pid"
        if pid_file.exists() and not (job / "status").exists():
            with contextlib.suppress(ProcessLookupError, PermissionError, ValueError):
                os.killpg(int(pid_file.read_text()), signal.SIGKILL)
    shutil.rmtree(run_dir, ignore_errors=True)


# --- The runner: `python background.py JOB` ------------------------------------------------


def _run(job: pathlib.Path) -> None:
    """Run JOB's script with its output in files, then write its exit status, atomically."""
    spec = json.loads((job / "spec.json").read_text())
    # Output goes to files, not pipes: nobody reads it until the test runs.
    with open(job / "stdout", "w") as stdout, open(job / "stderr", "w") as stderr:
        process = subprocess.Popen(spec["argv"], cwd=spec["cwd"], stdout=stdout, stderr=stderr, text=True)
        try:
            returncode = process.wait(timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            stderr.write(f"\n[background.py: killed after {TIMEOUT_S} s]\n")
            returncode = process.returncode
    (job / "status.tmp").write_text(str(returncode))
    os.replace(job / "status.tmp", job / "status")


if __name__ == "__main__":
    _run(pathlib.Path(sys.argv[1]))
