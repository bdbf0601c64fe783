#!/usr/bin/env bash
# Builds one abi3 wheel of the Python package (every CPython >= 3.8 on Linux x86-64, tagged with
# the manylinux level maturin finds for this machine's glibc) carrying the extension and the
# `homview` command-line program, into target/wheels/. Needs Rust here; the wheel then installs
# anywhere without it: pip install target/wheels/homview-*.whl
set -euo pipefail
cd "$(dirname "$0")/.."
echo "building the homview program (cargo build --release)"
cargo build --release --bin homview
mkdir -p python/homview/bin
cp target/release/homview python/homview/bin/homview
VENV="$PWD/target/wheel-build-venv"
[ -x "$VENV/bin/maturin" ] || {
  python3 -m venv "$VENV"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "maturin>=1.4,<2"
}
rm -f target/wheels/homview-*.whl
echo "building the wheel (maturin build --release)"
"$VENV/bin/maturin" build --release --manifest-path python/Cargo.toml --out target/wheels
ls target/wheels/homview-*.whl
