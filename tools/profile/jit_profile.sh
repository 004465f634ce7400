#!/usr/bin/env bash
# Where lavapipe's time goes inside a shader: samples the transport benchmark with perf,
# dumps llvmpipe's JIT code (anonymous executable mappings) with gdb while it runs, and
# prints the share of samples per loop of the compiled shaders (jit_loops.py).
# llvmpipe writes no symbol map, so this is the only view into the compiled WGSL.
#
#   tools/profile/jit_profile.sh --only b --spp 1024     # bench arguments
#   WARM=6 SECONDS_SAMPLED=4 tools/profile/jit_profile.sh --only a --spp 4096
#
# Needs perf, gdb and objdump (Debian: linux-perf, gdb, binutils). Sample well inside
# the trace (WARM past shader compilation, before the render ends): the bench runs the
# modulation stage after every tile, so its shader shows up as its own region.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${OUT_DIR:-target/jit-profile}
mkdir -p "$out"
rm -f "$out"/jit_*.bin "$out"/perf.data
bin=$(cargo bench -p beatnote-gpu --bench transport --no-run --message-format=json 2>/dev/null \
    | python3 -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "transport" and m.get("executable"):
        print(m["executable"])' | tail -1)
"$bin" "$@" >"$out/bench.log" 2>&1 &
pid=$!
sleep "${WARM:-6}"
perf record -q -o "$out/perf.data" -F 4000 -p "$pid" -- sleep "${SECONDS_SAMPLED:-4}" 2>/dev/null
if ! kill -0 "$pid" 2>/dev/null; then
    echo "the benchmark ended before its code could be dumped: sample earlier (WARM) or longer renders (--spp)" >&2
    exit 1
fi
{ grep -E 'r-xp 00000000 00:00 0 *$' "/proc/$pid/maps" || true; } | awk '{print $1}' | while read -r range; do
    echo "dump memory $out/jit_${range%-*}.bin 0x${range%-*} 0x${range#*-}"
done >"$out/gdb.cmds"
gdb -q -p "$pid" -batch -x "$out/gdb.cmds" >/dev/null 2>&1
kill "$pid" 2>/dev/null || true
perf script -i "$out/perf.data" -F ip 2>/dev/null | sort | uniq -c >"$out/samples.txt"
python3 tools/profile/jit_loops.py "$out"
