#!/usr/bin/env python3
"""Helpers for scripts/behaviour-check.sh (graph file layout: graph/graph_file.h).

  graph_sections.py diff A.graph B.graph
      Compares two graph files section by section. Every section must be byte-equal,
      except "STAT" (the build report), whose records must be equal but for the wall
      times (stage_seconds, total_seconds). Prints one line per section; exit 1 on a
      difference.
  graph_sections.py paths GRAPH OUTDIR
      Writes the four named quality paths of tests/path_suite.h (straight 10 m,
      90-degree turn, S curve, circle r = 3 m) as OUTDIR/NAME.json, in the file units
      of GRAPH (its report's units_per_metre).
"""
import json
import math
import os
import struct
import sys

TIMING_KEYS = {"stage_seconds", "total_seconds"}


def sections(path):
    data = open(path, "rb").read()
    if data[:8] != b"MOGRAPH\0":
        sys.exit(f"{path}: not a graph file")
    header_size = struct.unpack_from("<I", data, 12)[0]
    payload_size = struct.unpack_from("<Q", data, 16)[0]
    pos, end = header_size, header_size + payload_size
    out = []
    while pos < end:
        tag = data[pos:pos + 4].decode("ascii")
        size = struct.unpack_from("<Q", data, pos + 4)[0]
        out.append((tag, data[pos + 12:pos + 12 + size]))
        pos += 12 + size
    return out


def records(blob):
    """Key/value records: u32 count; per record string key, u8 type, value."""
    pos = 0

    def u32():
        nonlocal pos
        v = struct.unpack_from("<I", blob, pos)[0]
        pos += 4
        return v

    def string():
        nonlocal pos
        n = u32()
        s = blob[pos:pos + n].decode("utf-8")
        pos += n
        return s

    out = {}
    for _ in range(u32()):
        key = string()
        t = blob[pos]
        pos += 1
        if t == 0:
            v = struct.unpack_from("<q", blob, pos)[0]
            pos += 8
        elif t == 1:
            v = struct.unpack_from("<d", blob, pos)[0]
            pos += 8
        elif t == 2:
            v = string()
        elif t == 3:
            v = [string() for _ in range(u32())]
        elif t == 4:
            n = u32()
            v = list(struct.unpack_from(f"<{n}d", blob, pos))
            pos += 8 * n
        else:
            sys.exit(f"unknown record type {t} for {key}")
        out[key] = v
    return out


def diff(a, b):
    sa, sb = sections(a), sections(b)
    bad = False
    if [t for t, _ in sa] != [t for t, _ in sb]:
        print(f"section tags differ: {[t for t, _ in sa]} vs {[t for t, _ in sb]}")
        return 1
    for (tag, x), (_, y) in zip(sa, sb):
        if tag == "STAT":
            ra, rb = records(x), records(y)
            keys = sorted(set(ra) | set(rb))
            differing = [k for k in keys if k not in TIMING_KEYS and ra.get(k) != rb.get(k)]
            if differing:
                bad = True
                for k in differing:
                    print(f"STAT {k}: {ra.get(k)!r} vs {rb.get(k)!r}")
            else:
                print(f"STAT equal but timings ({len(keys)} records; "
                      f"transitions {ra.get('transitions')}, nodes {ra.get('nodes')}, edges {ra.get('edges')})")
        elif x == y:
            print(f"{tag} byte-equal ({len(x)} bytes)")
        else:
            bad = True
            print(f"{tag} DIFFERS ({len(x)} vs {len(y)} bytes)")
    return 1 if bad else 0


def arc(pts, r, heading, turn, step):
    """tests/path_suite.h AppendArc, same arithmetic."""
    fx, fz = pts[-1]
    sign = 1.0 if turn > 0 else -1.0
    nx, nz = math.cos(heading), -math.sin(heading)
    cx, cz = fx + sign * r * nx, fz + sign * r * nz
    n = max(2, int(math.ceil(abs(turn) * r / step)))
    for i in range(1, n + 1):
        h = heading + turn * i / n
        pts.append([cx - sign * r * math.cos(h), cz + sign * r * math.sin(h)])


def paths(graph, outdir):
    stat = dict(sections(graph))["STAT"]
    upm = records(stat)["units_per_metre"]
    if not upm > 0:
        sys.exit(f"{graph}: units_per_metre not estimated")
    step = 0.1 * upm
    s = [[0.0, 0.0]]
    arc(s, 3 * upm, 0.0, math.pi / 2, step)
    arc(s, 3 * upm, math.pi / 2, -math.pi / 2, step)
    c = [[0.0, 0.0]]
    arc(c, 3 * upm, 0.0, 2 * math.pi, step)
    named = {
        "straight": [[0, 0], [0, 10 * upm]],
        "turn": [[0, 0], [0, 5 * upm], [5 * upm, 5 * upm]],
        "s_curve": s,
        "circle": c,
    }
    os.makedirs(outdir, exist_ok=True)
    for name, pts in named.items():
        with open(os.path.join(outdir, name + ".json"), "w") as f:
            json.dump(pts, f)
        print(name)
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "diff":
        sys.exit(diff(sys.argv[2], sys.argv[3]))
    if len(sys.argv) == 4 and sys.argv[1] == "paths":
        sys.exit(paths(sys.argv[2], sys.argv[3]))
    sys.exit(__doc__)
