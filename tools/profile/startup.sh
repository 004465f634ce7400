#!/usr/bin/env bash
# Whole-process render time (start to EXR) cold and warm, alternating: cold = no
# compiled shaders anywhere (beatnote's pipeline cache and Mesa's shader cache emptied),
# warm = both as the previous run left them; "warm, no Mesa cache" isolates what the
# driver's own disk cache buys (MESA_SHADER_CACHE_DISABLE). Prints every run, then the
# fastest of each and the range.
#   tools/profile/startup.sh [SCENE] [ROUNDS]   (default scenes/plane/scene.toml, 3)
set -euo pipefail
scene=${1:-scenes/plane/scene.toml}
rounds=${2:-3}
bin=${BEATNOTE_BIN:-target/release/beatnote}
[ -x "$bin" ] || cargo build --release -q -p beatnote-cli
cache=$(mktemp -d)
mesa=$(mktemp -d)
out=$(mktemp -d)
trap 'rm -rf "$cache" "$mesa" "$out"' EXIT
export BEATNOTE_CACHE_DIR=$cache MESA_SHADER_CACHE_DIR=$mesa XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$out}
run() { # label, extra env...
    local label=$1; shift
    local t0 t1
    t0=$(date +%s.%N)
    env "$@" "$bin" render "$scene" --out "$out" >"$out/log" 2>&1 || { cat "$out/log"; exit 1; }
    t1=$(date +%s.%N)
    local upload
    upload=$(grep -o "upload [0-9.]*s" "$out/log" | head -1 || true)
    printf '%-22s %.3f s  (%s)\n' "$label" "$(echo "$t1 - $t0" | bc)" "$upload"
    printf "%s %.3f\n" "$label" "$(echo "$t1 - $t0" | bc)" >>"$out/times"
}
for _ in $(seq "$rounds"); do
    rm -rf "${cache:?}"/* "${mesa:?}"/*
    run cold
    run warm
    run "warm, no Mesa cache" MESA_SHADER_CACHE_DISABLE=true
done
echo "fastest (range) of $rounds, $("$bin" adapters 2>/dev/null | head -1 || true):"
for label in cold warm "warm, no Mesa cache"; do
    grep "^$label [0-9]" "$out/times" | awk -v l="$label" '{v=$NF; if(min==""||v<min)min=v; if(max==""||v>max)max=v} END {printf "  %-22s %.3f s (%.3f–%.3f)\n", l, min, min, max}'
done
echo "beatnote pipeline cache: $(cat "$cache"/* 2>/dev/null | wc -c) bytes on disk (lavapipe's VkPipelineCache holds only its header)"
