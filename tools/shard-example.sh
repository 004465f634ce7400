#!/usr/bin/env bash
# Runs the sharded-render examples of docs/outputs.md through local loops, as the batch engines
# would run them, and checks that every merged EXR and PNG is byte-identical to the
# unsharded render:
#   - Slurm job array: tools/batch/shards.sbatch once per array task with
#     SLURM_ARRAY_TASK_ID=0..7, then tools/batch/merge.sbatch;
#   - Kubernetes Indexed Job: the container command of tools/batch/shards-job.yaml once
#     per pod with JOB_COMPLETION_INDEX=0..7, then that of tools/batch/merge-job.yaml
#     (SCENE and OUT, which the manifests set for the pods, point at local paths here);
#   - GNU parallel: the docs' one-liner (xargs -P with the same {} substitution where
#     parallel is not installed).
# BEATNOTE=/path/to/beatnote skips the release build. Needs a Vulkan adapter (lavapipe).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
if [[ -z "${BEATNOTE:-}" ]]; then
    cargo build --release --quiet -p beatnote-cli
    BEATNOTE=$root/target/release/beatnote
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/bin"
ln -s "$(realpath "$BEATNOTE")" "$work/bin/beatnote"
export PATH="$work/bin:$PATH"
export SCENE=scenes/plane/scene.toml

same_as_unsharded() { # DIR WHAT
    cmp "$work/full/plane.exr" "$1/plane.exr"
    cmp "$work/full/plane.png" "$1/plane.png"
    echo "shard-example: $2: merged EXR and PNG byte-identical to the unsharded render"
}

beatnote render "$SCENE" --out "$work/full" >/dev/null

# Slurm: the batch script itself, once per array task (the #SBATCH lines are comments).
grep -q '^#SBATCH --array=0-7$' tools/batch/shards.sbatch
for i in 0 1 2 3 4 5 6 7; do
    SLURM_ARRAY_TASK_ID=$i OUT="$work/slurm" bash tools/batch/shards.sbatch >/dev/null
done
OUT="$work/slurm" bash tools/batch/merge.sbatch
same_as_unsharded "$work/slurm" "Slurm job array"

# Kubernetes: the container's `sh -c` command, once per pod index.
container_command() { sed -n '/^ *args:/{n;s/^ *- *//p;}' "$1"; }
grep -q '^  completionMode: Indexed$' tools/batch/shards-job.yaml
grep -q '^  completions: 8$' tools/batch/shards-job.yaml
render_cmd=$(container_command tools/batch/shards-job.yaml)
merge_cmd=$(container_command tools/batch/merge-job.yaml)
[[ $render_cmd == beatnote\ render* && $merge_cmd == beatnote\ merge* ]]
for i in 0 1 2 3 4 5 6 7; do
    JOB_COMPLETION_INDEX=$i OUT="$work/k8s" sh -c "$render_cmd" >/dev/null
done
OUT="$work/k8s" sh -c "$merge_cmd"
same_as_unsharded "$work/k8s" "Kubernetes Indexed Job"

# GNU parallel: one job slot per adapter, slot k renders on adapter k-1.
adapters=$(beatnote adapters 2>/dev/null | grep -c '^[0-9]')
out="$work/parallel"
if command -v parallel >/dev/null; then
    parallel -j "$adapters" beatnote --adapter '{= $_ = slot() - 1 =}' render "$SCENE" --out "$out" --shard {}/8 ::: 0 1 2 3 4 5 6 7 >/dev/null
else
    echo "shard-example: GNU parallel is not installed; running the same commands through xargs -P"
    printf '%s\n' 0 1 2 3 4 5 6 7 |
        xargs -P "$adapters" -I{} beatnote --adapter 0 render "$SCENE" --out "$out" --shard {}/8 >/dev/null
fi
beatnote merge --scene "$SCENE" "$out"/plane.part-*-of-8.bin
same_as_unsharded "$out" "GNU parallel"

# A part missing: the merge must fail and name it.
rm "$out/plane.part-5-of-8.bin" "$out/plane.exr"
if beatnote merge --scene "$SCENE" "$out"/plane.part-*-of-8.bin 2>"$work/err"; then
    echo "shard-example: merging 7 of 8 parts succeeded" >&2
    exit 1
fi
grep -q 'missing 1 of 8 shard(s): 5' "$work/err"
echo "shard-example: a missing part is refused: $(cat "$work/err")"
