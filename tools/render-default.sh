#!/usr/bin/env bash
# One command on a fresh machine: install a Vulkan driver if needed, build, and render
# the default scene (the analytic plane) to out/plane.exr and out/plane.png.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
# Meshes too large to commit (the bust) are generated here on first use and cached.
cargo run --release -q -p beatnote-tools --no-default-features -- ensure >/dev/null
cargo run --release -p beatnote-cli -- render "${1:-scenes/plane/scene.toml}" "${@:2}"
