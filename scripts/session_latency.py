#!/usr/bin/env python3
"""Step latency of motion-matching sessions over HTTP (docs/api.md, "Sessions").

S sessions (default 8) on one graph of a running `mograph serve`, each stepped by its
own thread over its own keep-alive connection, N steps (default 200) of F frames
(default 1: a 30 Hz client asking for the next frame), the commanded velocity turning
slowly (1.3 m/s, 45 deg/s, a different start heading per session). Latency = from
sending the request to having read the whole answer (the JSON is parsed afterwards,
outside the measurement). Prints the percentiles over all steps; exit 1 if a request
failed.

  python3 scripts/session_latency.py --url http://127.0.0.1:8080 --graph default \\
      --units-per-metre 17.73 [--sessions 8] [--steps 200] [--frames 1] [--token T]
"""

import argparse
import http.client
import json
import math
import sys
import threading
import time
import urllib.parse


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--url', default='http://127.0.0.1:8080')
    ap.add_argument('--graph', default='default')
    ap.add_argument('--sessions', type=int, default=8)
    ap.add_argument('--steps', type=int, default=200)
    ap.add_argument('--frames', type=int, default=1)
    ap.add_argument('--units-per-metre', type=float, default=100.0)
    ap.add_argument('--token', default='')
    a = ap.parse_args()
    u = urllib.parse.urlparse(a.url)
    headers = {'Content-Type': 'application/json'}
    if a.token:
        headers['Authorization'] = 'Bearer ' + a.token

    def request(conn, method, path, body=None):
        conn.request(method, path, body=None if body is None else json.dumps(body), headers=headers)
        r = conn.getresponse()
        data = r.read()
        if r.status >= 300:
            raise RuntimeError(f'{method} {path}: {r.status} {data[:300]!r}')
        return data

    base = f'/v1/graphs/{urllib.parse.quote(a.graph)}/sessions'
    lat, errors, ids = [], [], []
    lock = threading.Lock()
    start = threading.Barrier(a.sessions)
    dt = [1 / 30]

    def run(s):
        conn = http.client.HTTPConnection(u.hostname, u.port or 80, timeout=60)
        try:
            created = json.loads(request(conn, 'POST', base, {'position': [0, 0], 'heading_rad': 0}))
            sid = created['id']
            dt[0] = created['frame_time_s']
            with lock:
                ids.append(sid)
            start.wait()
            mine = []
            for k in range(a.steps):
                h = s + math.radians(45) * k * a.frames * dt[0]
                v = 1.3 * a.units_per_metre
                body = {'velocity': [v * math.sin(h), v * math.cos(h)], 'frames': a.frames}
                t0 = time.perf_counter()
                data = request(conn, 'POST', f'{base}/{sid}/step', body)
                mine.append(1000 * (time.perf_counter() - t0))
                if len(json.loads(data)['frames']) != a.frames:
                    raise RuntimeError('step: wrong frame count')
            request(conn, 'DELETE', f'{base}/{sid}')
            with lock:
                lat.extend(mine)
        except Exception as e:  # reported below
            with lock:
                errors.append(str(e))
            start.abort()
        finally:
            conn.close()

    threads = [threading.Thread(target=run, args=(s,)) for s in range(a.sessions)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    if errors:
        print('session_latency: ' + errors[0], file=sys.stderr)
        return 1
    lat.sort()

    def pct(p):
        return lat[min(len(lat) - 1, int(p * len(lat)))]

    print(f'{a.sessions} sessions x {a.steps} steps of {a.frames} frame(s) over HTTP, {wall:.2f} s wall: '
          f'step latency ms p50 {pct(0.5):.3f} p90 {pct(0.9):.3f} p99 {pct(0.99):.3f} max {lat[-1]:.3f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
