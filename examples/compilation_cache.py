"""The examples' `--cache-dir FOLDER` / `--no-cache` options: JAX's persistent compilation cache.

With the cache on, a second run of a script loads its compiled programs
from FOLDER instead of compiling them again (docs/scaling.md, "Compilation
cache"). jaxtex itself never changes JAX's configuration; a script that
wants the cache turns it on, as these do.
"""

import argparse
import pathlib

import jax

DEFAULT_FOLDER = pathlib.Path("~/.cache/jaxtex").expanduser()


def add_cache_options(parser: argparse.ArgumentParser) -> None:
    """Add `--cache-dir` (default ~/.cache/jaxtex) and `--no-cache` to a script's options."""
    group = parser.add_argument_group("compilation cache")
    group.add_argument(
        "--cache-dir", type=pathlib.Path, default=DEFAULT_FOLDER,
        help=f"folder of JAX's persistent compilation cache (default {DEFAULT_FOLDER})",
    )  # fmt: skip
    group.add_argument("--no-cache", action="store_true", help="compile everything afresh, cache nothing")


def use_cache(args: argparse.Namespace) -> None:
    """Turn the persistent cache on in `args.cache_dir`, unless `--no-cache` was given."""
    if args.no_cache:
        return
    args.cache_dir.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(args.cache_dir))
    # JAX's defaults store only programs that took ≥ 1 s to compile; a script
    # compiles many smaller ones, which together are most of its start.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
