#!/usr/bin/env bash
# One command runs every test: installs a Vulkan driver if needed (GPU tests run on
# lavapipe and fail, never skip, without an adapter), then the whole workspace, then the
# Python module's tests (tools/test-python.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
# Generate (once, optimised) the cached meshes the scene tests load; see tools/README.md.
cargo run --release -q -p beatnote-tools --no-default-features -- ensure >/dev/null
# Not --all-targets: that would also run the transport benchmark (minutes on lavapipe).
cargo test --workspace "$@"
tools/test-python.sh
