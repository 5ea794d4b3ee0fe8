#!/usr/bin/env bash
# The README's test command: everything a fresh machine needs, then every check.
#   bash scripts/test.sh
# 1. a Python environment (.venv) with the third-party readers the interop tests use and
#    maturin (which builds the Python module), .venv-pyarrow14 with an old pyarrow and
#    pandas, and a C compiler (the C example's test);
# 2. cargo fmt --check and cargo clippy (warnings are errors);
# 3. every test of the workspace, in release mode (the numeric tests fly minutes of
#    simulated flight; the README's run command shares the same compiled dependencies),
#    with the interop tests that run third-party readers and writers in Python (the
#    features below; a plain `cargo test --release --workspace` runs the others, no Python);
# 4. the ROS 1 tests (scripts/test-ros.sh: installs Debian's ROS 1 with apt when missing,
#    builds the nodes under ros/, starts and stops its own roscore; docs/controller.md).
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c 'import mcap_ros2, mcap_ros1, rosbags, pyulog, polars, pandas, pyarrow, scipy, maturin, blake3' 2>/dev/null; then
  echo "== setting up .venv (tests/python/requirements.txt)"
  python3 -m venv .venv
  .venv/bin/pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt
fi
export DNNCTL_PYTHON="$PWD/.venv/bin/python"
# An old reader of the dataset (pyarrow 14, pandas 2.1) in its own venv: tests/interop/old_readers.rs.
if [ ! -x .venv-pyarrow14/bin/python ] || ! .venv-pyarrow14/bin/python -c 'import pyarrow, pandas; assert pyarrow.__version__ == "14.0.2"' 2>/dev/null; then
  echo "== setting up .venv-pyarrow14 (tests/python/requirements-pyarrow14.txt)"
  python3 -m venv .venv-pyarrow14
  .venv-pyarrow14/bin/pip install --quiet --disable-pip-version-check -r tests/python/requirements-pyarrow14.txt
fi
export DNNCTL_PYTHON_PYARROW14="$PWD/.venv-pyarrow14/bin/python"
if ! command -v cc >/dev/null; then
  echo "== installing a C compiler (apt-get install gcc)"
  apt-get update -qq && apt-get install -y -qq gcc
fi

echo "== cargo fmt --check"
cargo fmt --all -- --check
# The interop test targets: tests/interop/ (the dnnctl binary), dnnctl-logs' and dnnctl-dataset's own.
INTEROP="dnnctl/interop,dnnctl-logs/interop,dnnctl-dataset/interop"
echo "== cargo clippy"
cargo clippy --release --workspace --all-targets --features "$INTEROP" -- -D warnings
echo "== cargo test"
cargo test --release --workspace --features "$INTEROP"
echo "== ROS 1 nodes over a real roscore (scripts/test-ros.sh)"
bash scripts/test-ros.sh
