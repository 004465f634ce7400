#!/usr/bin/env python3
"""Attributes perf samples to the loops of llvmpipe's JIT code (see jit_profile.sh).

Prints, per executable region that holds samples, its share; per loop (a backward jump
and its target) the share of samples, instructions, and how many of them touch the stack
(spills, and llvmpipe's per-lane scatter/gather through memory); and the hottest
instructions of the hottest loop. Shares are of all samples of the process.
"""
import collections
import pathlib
import re
import subprocess
import sys

out = pathlib.Path(sys.argv[1])
samples = collections.Counter()
for line in (out / "samples.txt").read_text().split("\n"):
    if line.strip():
        count, ip = line.split()
        samples[int(ip, 16)] += int(count)
total = sum(samples.values())
print(f"{total} samples")

for dump in sorted(out.glob("jit_*.bin")):
    base = int(dump.stem[4:], 16)
    end = base + dump.stat().st_size
    in_region = sum(n for ip, n in samples.items() if base <= ip < end)
    if in_region < total / 100:
        continue
    asm = subprocess.run(
        ["objdump", "-D", "-b", "binary", "-mi386:x86-64", f"--adjust-vma={base:#x}", str(dump)],
        capture_output=True, text=True, check=True).stdout
    ins = []
    for line in asm.split("\n"):
        m = re.match(r"\s+([0-9a-f]+):\t[0-9a-f ]+\t(.*)", line)
        if m:
            ins.append((int(m.group(1), 16), m.group(2)))
    print(f"\nregion {base:#x} ({dump.stat().st_size} B): {100 * in_region / total:.1f} %")
    loops = []
    for addr, text in ins:
        m = re.match(r"j\w+\s+0x([0-9a-f]+)", text)
        if m and int(m.group(1), 16) <= addr:
            loops.append((int(m.group(1), 16), addr))
    rows = []
    for lo, hi in loops:
        hits = sum(n for ip, n in samples.items() if lo <= ip <= hi + 8)
        if hits < total / 100:
            continue
        body = [t for a, t in ins if lo <= a <= hi]
        stack = sum("(%rsp" in t for t in body)
        rows.append((hits, lo, hi, len(body), stack))
    for hits, lo, hi, n, stack in sorted(rows, key=lambda r: r[1]):
        print(f"  loop {lo:#x}..{hi:#x}: {100 * hits / total:5.1f} %  {n} instructions, {stack} on the stack")
    # Innermost: holds no other listed loop.
    inner = [r for r in rows if not any(o is not r and r[1] <= o[1] and o[2] <= r[2] for o in rows)]
    if inner:
        hits, lo, hi, n, stack = max(inner)
        print(f"  hottest instructions of loop {lo:#x}:")
        hot = sorted(((samples.get(a, 0), a, t) for a, t in ins if lo <= a <= hi), reverse=True)
        for count, addr, text in hot[:8]:
            print(f"    {100 * count / total:4.1f} %  {addr:#x}  {text}")
