#!/usr/bin/env bash
# The prepared benchmark for a GPU machine: lists the adapters and prints one Markdown
# table (card, driver, backend) of paths/s, rays/s, per-stage GPU seconds and device
# memory for scene (a) direct at 1024² and 256 spp, the Cornell box at 4 bounces, a
# 1M-triangle mesh and the key, chart and bust, with both trace strategies.
#
#   tools/gpu-bench.sh [--build] [--quick] [-- ARGS for beatnote-tools gpu-bench]
#
# It runs a release binary built beforehand (target/release/beatnote-tools, or the one
# in $BEATNOTE_BIN_DIR), so a GPU machine needs no Rust toolchain and no network:
# build here with --build (or `cargo build --release -p beatnote-tools`), bring the
# binary and, where the machine has no Vulkan loader (`ldconfig -p | grep libvulkan`
# prints nothing), libvulkan.so.1 (Debian's libvulkan1, unpacked into .gl/ or pointed
# to by LD_LIBRARY_PATH). --quick shrinks every case to seconds (lavapipe; a test runs
# it). The whole run is bounded to 8 minutes.
set -euo pipefail
cd "$(dirname "$0")/.."
build=0
quick=()
while [ $# -gt 0 ]; do
    case "$1" in
        --build) build=1 ;;
        --quick) quick=(--quick) ;;
        --) shift; break ;;
        *) echo "gpu-bench: unknown option $1 (use --build, --quick, -- ARGS)" >&2; exit 2 ;;
    esac
    shift
done
if [ "$build" = 1 ]; then
    command -v cargo >/dev/null || { echo "gpu-bench: --build needs cargo" >&2; exit 2; }
    cargo build --release -q -p beatnote-tools
fi
bin="${BEATNOTE_BIN_DIR:-target/release}/beatnote-tools"
if [ ! -x "$bin" ]; then
    echo "gpu-bench: no $bin; build it first (tools/gpu-bench.sh --build, or" \
         "cargo build --release -p beatnote-tools) and bring it along" >&2
    exit 2
fi
# A Vulkan loader brought along (see above) when the system has none.
if ! ldconfig -p 2>/dev/null | grep -q 'libvulkan\.so\.1'; then
    for d in .gl/usr/lib/x86_64-linux-gnu .gl/usr/lib/aarch64-linux-gnu; do
        [ -e "$d/libvulkan.so.1" ] && export LD_LIBRARY_PATH="$PWD/$d${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    done
fi
exec timeout 480 "$bin" gpu-bench --scenes scenes "${quick[@]}" "$@"
