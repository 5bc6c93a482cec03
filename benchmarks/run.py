"""Every figure of issue 6 in one command, printed as the markdown of benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/run.py [--quick] > /tmp/issue6.md

In order, each in its own process so that one cannot disturb the next:
1. the pytest-benchmark groups against OpenCV, kornia and scikit-image — the
   warp (1024²×3 and a 16×256²×3 batch), its gradients, 10,000 quads and DLT
   problems → H, the MIP chain — then `report.py`'s tables of that run;
2. `compile_times.py`: first-call cost of the public functions;
3. `memory.py`: peak memory of the 1024² bilinear warp and of 4096² trilinear
   and EWA warps (EWA takes about half a minute; `--quick` leaves the 4096²
   rows out).
The machine's description is in the tables' header, JAX's device included.
Nothing here is CPU-specific: on a machine with a GPU, JAX picks the
accelerator and the peers stay on the CPU (not yet run on one: no GPU was
lent to the session that wrote this).
"""

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SPEED = ["test_bench_warp.py", "test_bench_homography.py", "test_bench_gradient.py", "test_bench_mipmap.py"]
MEMORY = [("bilinear", "1024"), ("trilinear", "4096"), ("ewa", "4096", "8")]


def _run(*args: str) -> str:
    """stdout of `python ARGS` in benchmarks/, or exit with its stderr."""
    done = subprocess.run([sys.executable, *args], cwd=HERE, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(
            f"`python {' '.join(args)}` failed ({done.returncode}):\n{done.stdout[-3000:]}{done.stderr[-3000:]}"
        )
    return done.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="leave out the 4096² memory rows")
    quick = parser.parse_args().quick
    with tempfile.TemporaryDirectory() as tmp:
        json_path = str(Path(tmp) / "bench.json")
        _run(
            "-m",
            "pytest",
            *SPEED,
            "--benchmark-only",
            f"--benchmark-json={json_path}",
            "-q",
            "-p",
            "no:cacheprovider",
        )
        print("## Speed against the peers\n")
        print(_run("report.py", json_path))
    print("## Compile time: first call of the public functions\n")
    print(_run("compile_times.py"))
    print("## Peak memory of one warp\n")
    print("| filter | size | input | output | peak RSS | wall time (incl. compile) |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for row in MEMORY[:1] if quick else MEMORY:
        print(_run("memory.py", *row).strip())


if __name__ == "__main__":
    main()
