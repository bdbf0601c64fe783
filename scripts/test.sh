#!/usr/bin/env bash
# Runs HomView's test suite. Installs Mesa lavapipe (software Vulkan) first when no Vulkan
# driver is present, so the GPU-vs-CPU kernel tests run on any Debian machine.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ls /usr/share/vulkan/icd.d/*.json >/dev/null 2>&1; then
  echo "no Vulkan driver found: installing Mesa lavapipe (mesa-vulkan-drivers libvulkan1)"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y mesa-vulkan-drivers libvulkan1
fi
if ! command -v ffmpeg >/dev/null 2>&1; then
  echo "ffmpeg not found: installing it (the video input tests use it)"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y ffmpeg
fi
if ! command -v chromium >/dev/null 2>&1; then
  echo "chromium not found: installing it (the HTML report test opens the page headless)"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y chromium
fi
# Lint and documentation gates first (fast, and they fail loudly): no clippy warning anywhere,
# and every public item documented.
cargo fmt --all --check
cargo clippy --release --all-targets -- -D warnings
RUSTDOCFLAGS="-D missing_docs -D warnings" cargo doc --no-deps --quiet
cargo test --release "$@"
# The Python package (python/): built with maturin by pip into a virtual environment under
# target/ (never the system's Python), then its tests against the binary.
cargo build --release --bin homview
VENV="$PWD/target/python-venv"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
# supervision (from the registry) for the homview.supervision adapter's tests.
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check ./python pytest supervision
HOMVIEW_BIN="$PWD/target/release/homview" "$VENV/bin/python" -m pytest -q python/tests
