"""pytest glue for the benchmark files, and nothing else: their helpers are in `common.py`.

Benchmarks are not part of the test run (pyproject's `testpaths = ["tests"]`);
run them with `python -m pytest benchmarks --benchmark-only`. Everything is
float32 (x64 stays off, unlike in `tests/`).
"""

import common
import pytest

# Taken when pytest loads this file, before the benchmarks run: the commit and the load at the start.
_AT_START = common.machine()


def pytest_benchmark_update_machine_info(config, machine_info):
    """Store `common.machine()` in the JSON, for `report.py`, with the load average at the end."""
    import os

    machine_info["jaxtex"] = {**_AT_START, "load_average_at_end": os.getloadavg()}


@pytest.fixture
def bench(benchmark):
    """`bench(case, problem, check, rounds, group=None)`: check a `common.Case` against jaxtex, then time it.

    Skips the case if its peer is not installed. The case's thunk is called
    once by the check (JAX's compilation excluded), then twice as warm-up
    rounds, then `rounds` rounds of one call each. `check`'s extra cells
    (errors, step counts) go to `extra_info`, with the peer's name.
    """

    def run(case, problem, check, rounds, group=None):
        absent = common.missing(case)
        if absent:
            pytest.skip(f"not installed: {', '.join(absent)}")
        call = case.build(problem)
        benchmark.extra_info.update(check(problem, case.convert(call())))
        benchmark.extra_info["peer"] = case.peer
        if group is not None:
            benchmark.group = group
        return benchmark.pedantic(call, rounds=rounds, iterations=1, warmup_rounds=2)

    return run
