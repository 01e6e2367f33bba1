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
(cmu/ has ~10.3 min at 30 fps: 10 h is 58 copies). Deterministic for a given --seed,
whatever --jobs: the random draws are made in one fixed order before any file is
written, and each file depends only on its own draws. Files are written by --jobs worker
processes (default: every core), each to a temporary name renamed when complete.
Channels are read from the HIERARCHY (any rotation order, any joint names); a file that
does not parse, or has a frame with another number of values than its channels, is
reported and skipped.
"""
import argparse
import math
import multiprocessing
import os
import random
import sys

# (name, parse()) of every source clip, filled before the workers fork (they only read it).
CLIPS = []


def parse(path):
    """(head, rot, frame_time, frames, rows): rows[f] = the tokens of frame f, rotation
    channels as floats, the others as the file's own text (written back unchanged); rows is
    None when a frame has another number of values than the channels."""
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
    n = len(rot)
    rows = []
    for line in data:
        v = line.split()
        if len(v) != n:
            # Still a clip (its random draws are made, as for every clip), but never written.
            return head, rot, frame_time, frames, None
        rows.append([float(x) if r else x for x, r in zip(v, rot)])
    return head, rot, frame_time, frames, rows


def draws(rng, rot):
    """One copy's perturbation of one clip: offset, amplitude, period, phase per channel
    (offset and amplitude drawn for rotation channels only)."""
    offset = [rng.uniform(-2, 2) if r else 0.0 for r in rot]
    amp = [rng.uniform(-0.5, 0.5) if r else 0.0 for r in rot]
    period = [rng.uniform(0.5, 3.0) for _ in rot]
    phase = [rng.uniform(0, 2 * math.pi) for _ in rot]
    return offset, amp, period, phase


def write_copy(job):
    """Writes copy c of clip i; returns a message when the clip cannot be written."""
    out_dir, c, i, warp, (offset, amp, period, phase) = job
    name, (head, rot, ft, _, rows) = CLIPS[i]
    if rows is None:
        return f"make-benchmark-set: skipping {name}: a frame with other than {len(rot)} values"
    # value = x + offset + amp * sin(2 pi t / period + phase), t = f * ft (the source's
    # frame time: the wobble follows the source frames), printed with 4 decimals; the
    # other channels as read. Evaluated in this order, so the digits are those of the
    # one-value-at-a-time form.
    idx = [j for j, r in enumerate(rot) if r]
    chan = [(j, offset[j], amp[j], period[j], phase[j]) for j in idx]
    fmt = " ".join("%.4f" if r else "%s" for r in rot) + "\n"
    sin = math.sin
    two_pi = 2 * math.pi
    parts = [head, "MOTION\n", f"Frames: {len(rows)}\n", f"Frame Time: {ft * warp:.8f}\n"]
    row_out = [None] * len(rot)
    for f, row in enumerate(rows):
        w = two_pi * (f * ft)
        row_out[:] = row
        for j, o, a, p, ph in chan:
            row_out[j] = row[j] + o + a * sin(w / p + ph)
        parts.append(fmt % tuple(row_out))
    path = os.path.join(out_dir, f"{name}_c{c:02d}.bvh")
    tmp = path + ".part"
    with open(tmp, "w") as fh:
        fh.write("".join(parts))
    os.replace(tmp, path)
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--src", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--hours", type=float, default=10)
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (default: every core)")
    a = ap.parse_args()
    for name in sorted(os.listdir(a.src)):
        if not name.lower().endswith(".bvh"):
            continue
        try:
            CLIPS.append((name[:-4], parse(os.path.join(a.src, name))))
        except (ValueError, IndexError, OSError) as e:
            print(f"make-benchmark-set: skipping {name}: {e}", file=sys.stderr)
    if not CLIPS:
        sys.exit("make-benchmark-set: no usable .bvh in " + a.src)
    seconds = sum(frames * ft for _, (_, _, ft, frames, _) in CLIPS)
    copies = max(1, math.ceil(a.hours * 3600 / seconds))
    os.makedirs(a.out, exist_ok=True)
    # Every draw first, in the order copy, then clip (the order of the files' content).
    rng = random.Random(a.seed)
    jobs = []
    for c in range(copies):
        warp = math.exp(rng.uniform(math.log(0.8), math.log(1.25)))
        for i, (_, (_, rot, _, _, _)) in enumerate(CLIPS):
            jobs.append((a.out, c, i, warp, draws(rng, rot)))
    # Largest files first, so that the last worker does not finish long after the others.
    jobs.sort(key=lambda j: -CLIPS[j[2]][1][3])
    if a.jobs > 1:
        with multiprocessing.get_context("fork").Pool(a.jobs) as pool:
            messages = list(pool.imap_unordered(write_copy, jobs, chunksize=1))
    else:
        messages = [write_copy(j) for j in jobs]
    for m in sorted({m for m in messages if m}):
        print(m, file=sys.stderr)
    print(f"make-benchmark-set: {copies} copies of {len(CLIPS)} clips ({seconds / 60:.1f} min each pass, "
          f"{copies * seconds / 3600:.2f} h at the source rates, before time warps) in {a.out}")


if __name__ == "__main__":
    main()
