#!/bin/bash
# Joins the 8 parts of tools/batch/shards.sbatch into $OUT/plane.exr and plane.png,
# byte-identical to an unsharded render. Needs no GPU.
#SBATCH --job-name=beatnote-merge
#SBATCH --time=00:10:00
set -euo pipefail
SCENE=${SCENE:-scenes/plane/scene.toml}
OUT=${OUT:-/shared/beatnote/plane}
beatnote merge --scene "$SCENE" "$OUT"/plane.part-*-of-8.bin
