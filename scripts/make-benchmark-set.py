#!/usr/bin/env python3
"""Writes a large BVH benchmark set from a small one (nothing is committed).

  python3 scripts/make-benchmark-set.py --src ../shared/data/bvh/cmu --out /tmp/bench10h --hours 10

Copy c of every source clip is the clip with
  - a time warp: Frame Time multiplied by w_c (uniform in [0.8, 1.25], so the copy plays
    slower or faster and the build resamples it to another number of frames), and
  - a perturbation: every rotation channel of every frame offset by a per-copy,
    per-channel constant (uniform in +-2 degrees) plus a smooth per-frame wobble
    (+-0.5 degree, a sine of a random period of 0.5-3 s), position channels untouched,
so no two copies are identical and every copy is still plausible motion on the same
skeleton. Copies are added until the set holds --hours of motion at the source rate
(cmu/ has ~10.3 min at 30 fps: 10 h is 58 copies). Deterministic for a given --seed.
Channels are read from the HIERARCHY (any rotation order, any joint names); a file that
does not parse is reported and skipped.
"""
import argparse
import math
import os
import random
import sys


def parse(path):
    text = open(path, encoding="utf-8", errors="replace").read()
    head, sep, motion = text.partition("MOTION")
    if not sep:
        raise ValueError("no MOTION section")
    rot = []  # per channel index: True for rotation channels
    for line in head.splitlines():
        t = line.split()
        if t and t[0] == "CHANNELS":
            rot += [c.lower().endswith("rotation") for c in t[2:2 + int(t[1])]]
    lines = motion.strip().splitlines()
    frames = int(lines[0].split(":")[1])
    frame_time = float(lines[1].split(":")[1])
    data = [l for l in lines[2:] if l.strip()]
    if len(data) != frames:
        raise ValueError(f"{frames} frames announced, {len(data)} found")
    return head, rot, frame_time, data


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--src", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--hours", type=float, default=10)
    ap.add_argument("--seed", type=int, default=16)
    a = ap.parse_args()
    clips = []
    for name in sorted(os.listdir(a.src)):
        if not name.lower().endswith(".bvh"):
            continue
        try:
            clips.append((name[:-4], parse(os.path.join(a.src, name))))
        except (ValueError, IndexError, OSError) as e:
            print(f"make-benchmark-set: skipping {name}: {e}", file=sys.stderr)
    if not clips:
        sys.exit("make-benchmark-set: no usable .bvh in " + a.src)
    seconds = sum(len(d) * ft for _, (_, _, ft, d) in clips)
    copies = max(1, math.ceil(a.hours * 3600 / seconds))
    os.makedirs(a.out, exist_ok=True)
    rng = random.Random(a.seed)
    for c in range(copies):
        warp = math.exp(rng.uniform(math.log(0.8), math.log(1.25)))
        for name, (head, rot, ft, data) in clips:
            n = len(rot)
            offset = [rng.uniform(-2, 2) if r else 0.0 for r in rot]
            amp = [rng.uniform(-0.5, 0.5) if r else 0.0 for r in rot]
            period = [rng.uniform(0.5, 3.0) for _ in rot]
            phase = [rng.uniform(0, 2 * math.pi) for _ in rot]
            out = [head, "MOTION\n", f"Frames: {len(data)}\n", f"Frame Time: {ft * warp:.8f}\n"]
            for f, line in enumerate(data):
                v = line.split()
                if len(v) != n:
                    break
                t = f * ft
                row = []
                for i, x in enumerate(v):
                    if rot[i]:
                        row.append(f"{float(x) + offset[i] + amp[i] * math.sin(2 * math.pi * t / period[i] + phase[i]):.4f}")
                    else:
                        row.append(x)
                out.append(" ".join(row) + "\n")
            else:
                with open(os.path.join(a.out, f"{name}_c{c:02d}.bvh"), "w") as fh:
                    fh.writelines(out)
                continue
            print(f"make-benchmark-set: skipping {name}: a frame with other than {n} values", file=sys.stderr)
    print(f"make-benchmark-set: {copies} copies of {len(clips)} clips ({seconds / 60:.1f} min each pass, "
          f"{copies * seconds / 3600:.2f} h at the source rates, before time warps) in {a.out}")


if __name__ == "__main__":
    main()
