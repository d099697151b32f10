#!/usr/bin/env python3
"""Points uniform in a box, for timing queries where nothing says where the particles are: N
points (default 1,000,000) uniform in [MIN, MAX] (e.g. a scene's bbox from `vkadf info --json`),
written as a samples file (uint64 count, then x, y, z, d float32; d is 0: these points have no
exact distance, so only the GPU-against-C++ check of `vkadf query --gpu --check` means anything).

    python3 scripts/box-points.py OUT.bin --min X Y Z --max X Y Z [--count N] [--seed S]
"""
import argparse
import array
import random
import struct

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("out")
parser.add_argument("--min", type=float, nargs=3, required=True)
parser.add_argument("--max", type=float, nargs=3, required=True)
parser.add_argument("--count", type=int, default=1_000_000)
parser.add_argument("--seed", type=int, default=1)
args = parser.parse_args()
if args.count < 1 or any(hi < lo for lo, hi in zip(args.min, args.max)):
    parser.error("--count must be at least 1 and --max at least --min on every axis")

rng = random.Random(args.seed)
points = array.array("f")
for _ in range(args.count):
    points.extend([rng.uniform(lo, hi) for lo, hi in zip(args.min, args.max)] + [0.0])
with open(args.out, "wb") as f:
    f.write(struct.pack("<Q", args.count))
    points.tofile(f)
