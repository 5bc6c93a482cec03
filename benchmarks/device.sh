#!/usr/bin/env bash
# The benchmarks once on a machine with an accelerator, in under 10 minutes, offline.
#
#     bash benchmarks/device.sh OUT_DIR [WHEELS_DIR]     # QUICK=1 for a smoke run
#
# Such a machine (see benchmarks/README.md, "On an accelerator") has its own Python
# and JAX, maybe another version, no network, and perhaps neither kornia nor OpenCV:
# peers that are missing are left out of the tables by the scripts themselves. jaxtex
# runs from this checkout (PYTHONPATH, no install); its pure-Python dependencies that
# the machine lacks are installed from WHEELS_DIR (default .wheels, filled on a
# machine with the registry by `pip download --no-deps -d .wheels optimistix lineax
# equinox jaxtyping wadler_lindig`) into a folder of their own.
#
# Runs the sections where the device changes the picture: the warps, the gradients
# with their scatter contention cases, the MIP chain, homographies and renders, and
# writes OUT_DIR/RESULTS-device.md (the page of benchmarks/run.py for those sections).
set -euo pipefail
out=${1:?usage: bash benchmarks/device.sh OUT_DIR [WHEELS_DIR]}
wheels=${2:-.wheels}
python=${PYTHON:-python3}
mkdir -p "$out"
deps="$out/.deps"
missing=$("$python" - <<'PY'
import importlib.util
print(" ".join(m for m in ("jaxtyping", "equinox", "lineax", "optimistix", "wadler_lindig")
               if importlib.util.find_spec(m) is None))
PY
)
if [ -n "$missing" ]; then
    echo "[device.sh] installing from $wheels: $missing"
    # shellcheck disable=SC2086  # one argument per package
    "$python" -m pip install --quiet --no-index --no-deps --find-links "$wheels" --target "$deps" $missing
fi
export PYTHONPATH="$PWD:$deps${PYTHONPATH:+:$PYTHONPATH}"
"$python" -c "import jax, jaxtex; print('[device.sh]', jax.__version__, jax.devices())"
timeout 560 "$python" benchmarks/run.py ${QUICK:+--quick} --only warps,gradients,mip,homographies,renders \
    --out "$out/RESULTS-device.md" || echo "[device.sh] run.py exited with $? (failed sections are in the page)"
