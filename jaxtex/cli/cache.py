"""`--cache-dir FOLDER` / `--no-cache`: JAX's persistent compilation cache, for the command line and examples.

With the cache on, a second run loads its compiled programs from FOLDER
instead of compiling them again (docs/scaling.md, "Compilation cache").
The library never changes JAX's configuration on import; an application
that wants the cache turns it on, as the command line and the examples do.
The default folder is `$JAXTEX_CACHE_DIR`, else `~/.cache/jaxtex`.
"""

import argparse
import os
import pathlib

import jax


def default_folder() -> pathlib.Path:
    return pathlib.Path(os.environ.get("JAXTEX_CACHE_DIR", "~/.cache/jaxtex")).expanduser()


def add_cache_options(parser: argparse.ArgumentParser) -> None:
    """Add `--cache-dir` and `--no-cache` to a program's options."""
    group = parser.add_argument_group("compilation cache")
    group.add_argument(
        "--cache-dir", type=pathlib.Path, default=default_folder(),
        help=f"folder of JAX's persistent compilation cache (default {default_folder()}; $JAXTEX_CACHE_DIR)",
    )  # fmt: skip
    group.add_argument("--no-cache", action="store_true", help="compile everything afresh, cache nothing")


def use_cache(args: argparse.Namespace) -> None:
    """Turn the persistent cache on in `args.cache_dir`, unless `--no-cache` was given."""
    if args.no_cache:
        return
    args.cache_dir.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(args.cache_dir))
    # JAX's defaults store only programs that took ≥ 1 s to compile; a run
    # compiles many smaller ones, which together are most of its start.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
