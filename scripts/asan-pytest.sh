#!/usr/bin/env bash
# Runs the property tests (tests/test_properties.py) against catsim._core built with
# AddressSanitizer + UndefinedBehaviorSanitizer (with float-cast-overflow and
# float-divide-by-zero, see CMakeLists.txt).
#
# The sanitized extension is built into CATSIM_ASAN_BUILD_DIR (build/asan-py;
# run-tests.sh passes its ctest sanitizer build, so the core compiles once) and copied, with the Python
# sources, into a temporary package folder; pytest runs from there with the ASan
# runtime preloaded (the interpreter itself is not sanitized). A sanitizer report
# aborts the process (halt_on_error, -fno-sanitize-recover), so pytest's exit code is
# non-zero; the script also requires pytest's summary to report passed tests.
#
# Environment: PYTHON (python3), JOBS (nproc), CATSIM_HYPOTHESIS_EXAMPLES (100 per
# property test), CATSIM_ASAN_BUILD_DIR (build/asan-py).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$PWD"
PYTHON="${PYTHON:-python3}"
JOBS="${JOBS:-$(nproc 2>/dev/null || echo 2)}"
BUILD="${CATSIM_ASAN_BUILD_DIR:-build/asan-py}"
export CATSIM_HYPOTHESIS_EXAMPLES="${CATSIM_HYPOTHESIS_EXAMPLES:-100}"

pybind11_dir="$("$PYTHON" -m pybind11 --cmakedir)"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCATSIM_SANITIZE=ON -DCATSIM_BUILD_PYTHON=ON \
  -DPython_EXECUTABLE="$(command -v "$PYTHON")" -Dpybind11_DIR="$pybind11_dir"
cmake --build "$BUILD" -j "$JOBS" --target _core

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/pkg"
cp -r python/catsim "$work/pkg/catsim"
find "$work/pkg/catsim" \( -name '_core*.so' -o -name '__pycache__' \) -prune -exec rm -rf {} +
cp "$BUILD"/_core*.so "$work/pkg/catsim/"
cp -r tests pyproject.toml "$work/"
ln -s "$ROOT/scenarios" "$work/scenarios"  # the repository's built-in scenarios

asan_runtime="$(gcc -print-file-name=libasan.so)"
if [ ! -e "$asan_runtime" ]; then
  echo "asan-pytest: no ASan runtime found (gcc -print-file-name=libasan.so)" >&2
  exit 1
fi

# libstdc++ is preloaded too: python3 does not link it, and ASan's __cxa_throw
# interceptor finds no real __cxa_throw when libstdc++ arrives later with the
# extension ("CHECK failed: asan_interceptors.cpp ... real___cxa_throw") - the
# first C++ exception (every refused input) would abort the process.
cxx_runtime="$(gcc -print-file-name=libstdc++.so)"
cd "$work"
export LD_PRELOAD="$asan_runtime $cxx_runtime"
export ASAN_OPTIONS=detect_leaks=0:halt_on_error=1:exitcode=86
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:exitcode=87
export PYTHONPATH="$work/pkg" PYTHONDONTWRITEBYTECODE=1
# The extension under test must be the sanitized one.
"$PYTHON" -c "
import catsim._core as c, sys
sys.exit(0 if c.__file__.startswith('$work/pkg/') else 'catsim._core comes from ' + c.__file__)
"
status=0
# --capture=sys: pytest's default fd capture would swallow a sanitizer's report
# (written to fd 2 by the runtime) when the process is halted mid-test.
"$PYTHON" -m pytest tests/test_properties.py -q -p no:cacheprovider --capture=sys \
  2>&1 | tee "$work/pytest.log" || status=$?

if grep -qE "runtime error:|ERROR: AddressSanitizer|SUMMARY: (Address|UndefinedBehavior)Sanitizer" "$work/pytest.log"; then
  echo "asan-pytest: a sanitizer reported an error (above; pytest exit status $status)" >&2
  exit 1
fi
if ! "$PYTHON" - "$work/pytest.log" <<'EOF'
import re, sys
text = open(sys.argv[1], encoding="utf-8", errors="replace").read()
# Tests must have run (a summary line such as "23 passed in 30.1s").
sys.exit(0 if re.search(r"^\d+ passed", text, re.M) else 1)
EOF
then
  echo "asan-pytest: pytest did not report passed tests" >&2
  exit 1
fi
exit "$status"
