#!/usr/bin/env bash
# Runs both test suites: the C++ tests (ctest, plain and with ASan + UBSan)
# (UBSan with float-cast-overflow and float-divide-by-zero, see CMakeLists.txt),
# the property tests against the sanitized extension (scripts/asan-pytest.sh)
# and the Python tests (pytest) against a fresh install of the package.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
JOBS="${JOBS:-$(nproc 2>/dev/null || echo 2)}"

echo "== build requirements (Eigen from cmeel-eigen when the system has none)"
"$PYTHON" -m pip install --quiet "cmeel-eigen>=3.4" "pybind11>=2.12" "scikit-build-core>=0.10" cmake ninja

echo "== C++ tests"
cmake -S . -B build/ctest -G Ninja -DCMAKE_BUILD_TYPE=Release -DCATSIM_BUILD_TESTS=ON \
  -DPython_EXECUTABLE="$(command -v "$PYTHON")"
cmake --build build/ctest -j "$JOBS"
ctest --test-dir build/ctest --output-on-failure

echo "== C++ tests under AddressSanitizer + UndefinedBehaviorSanitizer (with float-cast-overflow, float-divide-by-zero)"
cmake -S . -B build/asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCATSIM_BUILD_TESTS=ON -DCATSIM_SANITIZE=ON \
  -DPython_EXECUTABLE="$(command -v "$PYTHON")"
cmake --build build/asan -j "$JOBS"
ctest --test-dir build/asan --output-on-failure

echo "== property tests (hypothesis) against the sanitized extension (same build, with catsim._core)"
"$PYTHON" -m pip install --quiet "hypothesis>=6.100" "pytest>=7"
CATSIM_ASAN_BUILD_DIR=build/asan PYTHON="$PYTHON" JOBS="$JOBS" scripts/asan-pytest.sh

echo "== install catsim and run pytest"
"$PYTHON" -m pip install --quiet ".[test]"

# --- headless browser check (figures helper) -----------------------------------------
# tests/test_html.py renders the interactive page (catsim plot --html) in headless
# Chromium via selenium (both from the test extra / .ci/run). Say up front what is
# missing: under CI=true that test fails without a browser, locally it skips.
if command -v chromium >/dev/null 2>&1 && [ -x /usr/bin/chromedriver ]; then
  echo "== headless browser: $(chromium --version 2>/dev/null | head -n 1)"
else
  echo "== headless browser: chromium / chromium-driver missing (apt-get install chromium chromium-driver)"
fi
# --------------------------------------------------------------------------------------
# -- Dask (issue 13) ---------------------------------------------------------------
# The cluster tests (tests/test_dask.py) start their own 'dask scheduler' and two
# 'dask worker' processes on 127.0.0.1; under CI=true a missing 'dask' command fails
# them instead of skipping. Check it here so that the failure names the cause.
if ! command -v dask >/dev/null 2>&1; then
  echo "error: the 'dask' command is missing (pip install '.[dask]')" >&2
  exit 1
fi
# -- end Dask ----------------------------------------------------------------------

"$PYTHON" -m pytest
