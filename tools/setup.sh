#!/usr/bin/env bash
# Makes sure a Vulkan driver is present; installs Mesa's lavapipe (software Vulkan)
# when none is. Idempotent: does nothing on a machine that already has a driver.
set -euo pipefail

has_vulkan_icd() {
    for dir in /usr/share/vulkan/icd.d /etc/vulkan/icd.d /usr/local/share/vulkan/icd.d; do
        compgen -G "$dir/*.json" >/dev/null 2>&1 && return 0
    done
    return 1
}

if has_vulkan_icd; then
    exit 0
fi
echo "beatnote setup: no Vulkan driver found; installing mesa-vulkan-drivers (lavapipe)" >&2
if ! command -v apt-get >/dev/null; then
    echo "beatnote setup: no apt-get here; install your distribution's Mesa Vulkan drivers (lavapipe) by hand" >&2
    exit 1
fi
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
"${sudo_cmd[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq mesa-vulkan-drivers >/dev/null
has_vulkan_icd || { echo "beatnote setup: mesa-vulkan-drivers installed but no Vulkan ICD appeared" >&2; exit 1; }
