#!/usr/bin/env python3
"""Points near a mesh's surface, for timing queries: N points (default 1,000,000), each one of the
near-surface points of a reference samples file (its second half: surface points moved by up to
0.01 x the bbox diagonal) moved again by a random displacement uniform in the ball of radius
R x the bbox diagonal (default 0.002). Written as a samples file (uint64 count, then x, y, z, d float32);
d is the reference point's exact distance, which the second move makes approximate (within R x
the diagonal): for throughput and GPU-against-C++ checks, not for error against exact distances.

    python3 scripts/near-surface-points.py ../shared/reference/bunny.samples.bin out/bunny-1m.bin
"""
import argparse
import array
import math
import random
import struct

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("reference")
parser.add_argument("out")
parser.add_argument("--count", type=int, default=1_000_000)
parser.add_argument("--radius", type=float, default=0.002)
parser.add_argument("--seed", type=int, default=1)
args = parser.parse_args()

with open(args.reference, "rb") as f:
    (count,) = struct.unpack("<Q", f.read(8))
    samples = array.array("f", f.read(count * 16))
lo = [min(samples[k::4]) for k in range(3)]
hi = [max(samples[k::4]) for k in range(3)]
reach = args.radius * math.dist(lo, hi)
rng = random.Random(args.seed)
out = array.array("f")
for _ in range(args.count):
    i = 4 * rng.randrange(count // 2, count)
    while True:  # a uniform point of the unit ball
        v = [rng.uniform(-1.0, 1.0) for _ in range(3)]
        if sum(c * c for c in v) <= 1.0:
            break
    out.extend([samples[i] + reach * v[0], samples[i + 1] + reach * v[1], samples[i + 2] + reach * v[2], samples[i + 3]])
with open(args.out, "wb") as f:
    f.write(struct.pack("<Q", args.count))
    f.write(out.tobytes())
