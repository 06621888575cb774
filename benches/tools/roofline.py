#!/usr/bin/env python3
"""Instructions per particle-step by class, from two callgrind runs of a bench that differ only
in their number of steps (see docs/performance.md, "The roofline"):

    python3 benches/tools/roofline.py SHORT.out LONG.out BINARY EXTRA_STEPS PARTICLES

Both runs need `--dump-instr=yes`. Self costs per instruction address of BINARY's own code are
subtracted (LONG − SHORT), so the setup, the fixture and divan's overhead cancel; the
difference is divided by EXTRA_STEPS × PARTICLES and classified by mnemonic (`objdump -d`).
"""
import collections
import re
import subprocess
import sys

POSITION = re.compile(r"^(0x[0-9a-f]+|\+\d+|-\d+|\*)\s+\S+\s+(\d+)$")
NAMED = re.compile(r"^c?ob=\((\d+)\)(?: (.*))?$")

CLASSES = [
    ("packed f32 arithmetic", r"v(add|sub|mul|div|sqrt|max|min)ps$"),
    ("packed f32 FMA", r"vf(n?)m(add|sub)\d+ps$"),
    ("packed f64 arithmetic", r"v(add|sub|mul|div|sqrt|max|min)pd$"),
    ("scalar floating point", r"v?(add|sub|mul|div|sqrt|max|min)s[sd]$"),
    ("vector moves (loads, stores, spills)", r"vmov(aps|ups|apd|upd|dqa|dqu)$"),
    ("shuffles, inserts, broadcasts", r"v(shuf|unpck|perm|insert|extract|blend|broadcast)"),
    ("compares and branches", r"(j|cmp|test)"),
]


def self_costs(path, binary):
    """Instruction address -> executed count, for the objects whose name contains `binary`."""
    counts = collections.Counter()
    objects, current, last, after_call = {}, "", 0, False
    for line in open(path):
        line = line.rstrip("\n")
        named = NAMED.match(line)
        if named:
            if named.group(2):
                objects[named.group(1)] = named.group(2)
            if line.startswith("ob="):
                current = objects.get(named.group(1), "")
            continue
        if line.startswith("calls="):
            after_call = True  # the next cost line is the call's inclusive cost
            continue
        m = POSITION.match(line)
        if not m:
            continue
        a = m.group(1)
        if a.startswith("0x"):
            last = int(a, 16)
        elif a[0] == "+":
            last += int(a[1:])
        elif a[0] == "-":
            last -= int(a[1:])
        if not after_call and binary in current:
            counts[last] += int(m.group(2))
        after_call = False
    return counts


def main():
    if len(sys.argv) != 6:
        sys.exit(__doc__)
    short, long_, binary, steps, particles = sys.argv[1:]
    a, b = self_costs(short, binary), self_costs(long_, binary)
    extra = {k: b[k] - a.get(k, 0) for k in b if b[k] > a.get(k, 0)}
    mnemonic = {}
    listing = subprocess.run(
        ["objdump", "-d", "--no-show-raw-insn", binary], capture_output=True, text=True, check=True
    ).stdout
    for line in listing.splitlines():
        m = re.match(r"^\s+([0-9a-f]+):\s+(\S+)", line)
        if m and int(m.group(1), 16) in extra:
            mnemonic[int(m.group(1), 16)] = m.group(2)
    by_class = collections.Counter()
    for address, count in extra.items():
        op = mnemonic.get(address, "?")
        name = next((n for n, p in CLASSES if re.match(p, op)), "other")
        by_class[name] += count
    norm = float(steps) * float(particles)
    print(f"instructions per particle-step: {sum(by_class.values()) / norm:.0f}")
    for name, count in by_class.most_common():
        print(f"  {name}: {count / norm:.0f}")
    lanes = by_class["packed f32 arithmetic"] * 8 + by_class["packed f32 FMA"] * 16
    print(f"f32 lane operations per particle-step (8 per packed op, 16 per FMA): {lanes / norm:.0f}")


if __name__ == "__main__":
    main()
