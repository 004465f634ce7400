#!/usr/bin/env bash
# Makes sure a Vulkan driver is present (installs Mesa's lavapipe, software Vulkan, when
# none is) and a TrueType font for the figures' text (fonts-dejavu-core). Idempotent:
# does nothing on a machine that already has both.
set -euo pipefail

has_vulkan_icd() {
    for dir in /usr/share/vulkan/icd.d /etc/vulkan/icd.d /usr/local/share/vulkan/icd.d; do
        compgen -G "$dir/*.json" >/dev/null 2>&1 && return 0
    done
    return 1
}

# Where crates/beatnote-cli/src/plot.rs looks for a font (figures, bench plot) (besides $BEATNOTE_FONT).
has_font() {
    [ -n "${BEATNOTE_FONT:-}" ] && [ -f "$BEATNOTE_FONT" ] && return 0
    for f in /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf /usr/share/fonts/dejavu/DejaVuSans.ttf \
        /usr/share/fonts/TTF/DejaVuSans.ttf /usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf \
        /usr/local/share/fonts/DejaVuSans.ttf /usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf; do
        [ -f "$f" ] && return 0
    done
    return 1
}

packages=()
has_vulkan_icd || packages+=(mesa-vulkan-drivers)
has_font || packages+=(fonts-dejavu-core)
if [ ${#packages[@]} -eq 0 ]; then
    exit 0
fi
echo "beatnote setup: installing ${packages[*]} (lavapipe: software Vulkan; a font for the figures)" >&2
if ! command -v apt-get >/dev/null; then
    echo "beatnote setup: no apt-get here; install your distribution's Mesa Vulkan drivers (lavapipe)" \
        "and a DejaVu Sans font (or set BEATNOTE_FONT to a .ttf) by hand" >&2
    exit 1
fi
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
"${sudo_cmd[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${packages[@]}" >/dev/null
has_vulkan_icd || { echo "beatnote setup: mesa-vulkan-drivers installed but no Vulkan ICD appeared" >&2; exit 1; }
has_font || { echo "beatnote setup: fonts-dejavu-core installed but DejaVuSans.ttf did not appear" >&2; exit 1; }
