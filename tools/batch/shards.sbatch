#!/bin/bash
# Slurm job array: 8 shards of one render, one GPU each (README, "Sharded renders").
#   jid=$(sbatch --parsable tools/batch/shards.sbatch)
#   sbatch --dependency=afterok:"$jid" tools/batch/merge.sbatch
# Slurm sets SLURM_ARRAY_TASK_ID to 0..7 in the array's tasks. OUT must be a directory
# every node sees (a shared file system); the parts land there.
#SBATCH --job-name=beatnote-shards
#SBATCH --array=0-7
#SBATCH --gpus=1
#SBATCH --time=01:00:00
set -euo pipefail
SCENE=${SCENE:-scenes/plane/scene.toml}
OUT=${OUT:-/shared/beatnote/plane}
beatnote render "$SCENE" --out "$OUT" --shard "$SLURM_ARRAY_TASK_ID/8"
