#!/usr/bin/env bash
# Fuzz the scene and mesh loaders with libFuzzer (cargo-fuzz) on the stable toolchain.
#
#   tools/fuzz.sh                 # every target for 60 s each
#   FUZZ_SECONDS=600 tools/fuzz.sh scene obj
#
# cargo-fuzz needs nightly-only rustc flags (-Zsanitizer=address); RUSTC_BOOTSTRAP=1
# lets the stable compiler accept them. The first run installs cargo-fuzz from crates.io
# and builds the sanitized targets (~5 min on 2 cores); later runs reuse fuzz/target.
# Seeds: the bad-input corpus and the scenes. New inputs go to fuzz/corpus/<target>,
# crashes to fuzz/artifacts/<target> (both git-ignored); a crash fails this script: add
# the file to tests/bad_inputs/ with its expected message, fix the loader, rerun.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${FUZZ_SECONDS:-60}"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(scene obj gltf)
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
export RUSTC_BOOTSTRAP=1
cargo fuzz build -O
for target in "${targets[@]}"; do
  case "$target" in
    scene) seeds=(tests/bad_inputs/scene scenes) ;;
    obj) seeds=(tests/bad_inputs/mesh scenes) ;;
    gltf) seeds=(tests/bad_inputs/mesh) ;;
    *) echo "unknown target $target (scene, obj, gltf)" >&2; exit 2 ;;
  esac
  mkdir -p "fuzz/corpus/$target"
  echo "== fuzz $target for ${seconds}s"
  cargo fuzz run -O "$target" "fuzz/corpus/$target" "${seeds[@]}" -- \
    -max_total_time="$seconds" -max_len=65536 -timeout=10 -rss_limit_mb=4096 \
    -print_final_stats=1
done
