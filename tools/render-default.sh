#!/usr/bin/env bash
# One command on a fresh machine: install a Vulkan driver if needed, build, and render
# the default scene (the analytic plane) to out/plane.exr and out/plane.png.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cargo run --release -p beatnote-cli -- render "${1:-scenes/plane/scene.toml}" "${@:2}"
