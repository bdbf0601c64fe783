#!/usr/bin/env bash
# Runs HomView's test suite. Installs Mesa lavapipe (software Vulkan) first when no Vulkan
# driver is present, so the GPU-vs-CPU kernel tests run on any Debian machine.
set -euo pipefail
cd "$(dirname "$0")/.."
# Installs Debian packages (as root, or with sudo) when what the tests need is missing.
apt_install() {
  echo "$1: installing ${*:2}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y "${@:2}"
}
ls /usr/share/vulkan/icd.d/*.json >/dev/null 2>&1 ||
  apt_install "no Vulkan driver found (the GPU-vs-CPU kernel tests need one)" mesa-vulkan-drivers libvulkan1
command -v ffmpeg >/dev/null 2>&1 || apt_install "ffmpeg not found (the video and live tests use it)" ffmpeg
command -v chromium >/dev/null 2>&1 ||
  apt_install "chromium not found (the HTML report test opens the page headless)" chromium
# The user guide's builder (tests/book.rs builds the guide and opens it in Chromium), pinned.
command -v mdbook >/dev/null 2>&1 || {
  echo "mdbook not found (the guide's tests build it): installing mdbook 0.5.4"
  cargo install mdbook --locked --version 0.5.4
}
# Lint and documentation gates first (fast, and they fail loudly): no clippy warning anywhere,
# and every public item documented.
cargo fmt --all --check
cargo clippy --release --all-targets -- -D warnings
cargo clippy --release -p homview-capi --all-targets -- -D warnings
RUSTDOCFLAGS="-D missing_docs -D warnings" cargo doc --no-deps --quiet
cargo test --release "$@"
# The C ABI: include/homview.h current, the C examples compiled with the system compiler and
# equal to the command line, bad inputs answered with errors.
command -v cc >/dev/null 2>&1 || apt_install "no C compiler (the C API tests compile examples/c)" gcc libc6-dev
cargo test --release -p homview-capi
# The GStreamer element (gst/): built against the GStreamer that Debian ships, found by
# gst-inspect-1.0 from the build, run in pipelines (decodebin needs -good and -libav).
pkg-config --exists gstreamer-video-1.0 2>/dev/null && command -v gst-launch-1.0 >/dev/null 2>&1 &&
  gst-inspect-1.0 avdec_h264 >/dev/null 2>&1 && gst-inspect-1.0 qtdemux >/dev/null 2>&1 ||
  apt_install "GStreamer 1.22 development files or plugins not found (the homviewtrack tests use them)" \
    pkg-config libgstreamer1.0-dev libgstreamer-plugins-base1.0-dev gstreamer1.0-tools \
    gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-libav
cargo clippy --release -p gst-homview --all-targets -- -D warnings
RUSTDOCFLAGS="-D missing_docs -D warnings" cargo doc --no-deps --quiet -p gst-homview
cargo build --release -p gst-homview
cargo test --release -p gst-homview
# The Python package as users install it: one abi3 wheel (scripts/build_wheel.sh, the
# extension and the command line inside), installed into a fresh virtual environment and tested
# with a PATH that holds no cargo (only the venv and the tools the tests call); the tests' CLI
# calls go to the wheel's `homview` command.
./scripts/build_wheel.sh
WVENV="$PWD/target/wheel-venv"
rm -rf "$WVENV"
python3 -m venv "$WVENV"
TOOLS="$PWD/target/wheel-test-tools"
rm -rf "$TOOLS"
mkdir -p "$TOOLS"
for t in ffmpeg ffprobe chromium; do
  if command -v "$t" >/dev/null 2>&1; then ln -s "$(command -v "$t")" "$TOOLS/$t"; fi
done
env -i HOME="$HOME" TMPDIR="${TMPDIR:-/tmp}" CI="${CI:-}" PATH="$WVENV/bin:$TOOLS" "$(command -v bash)" -c '
  set -euo pipefail
  if command -v cargo >/dev/null 2>&1; then echo "cargo is on the wheel test PATH" >&2; exit 1; fi
  # supervision (from the registry) for the homview.supervision adapter tests.
  python -m pip install --quiet --disable-pip-version-check target/wheels/homview-*.whl pytest supervision
  homview --version
  python -c "import homview; assert \"site-packages\" in homview.__file__, homview.__file__"
  HOMVIEW_BIN="$(command -v homview)" python -m pytest -q python/tests
'
