#!/usr/bin/env python3
"""Step latency of motion-matching sessions over HTTP (docs/api.md, "Sessions").

S sessions (default 8) on one graph of a running `mograph serve`, each stepped by its
own process over its own keep-alive connection, N steps (default 200) of F frames
(default 1: a 30 Hz client asking for the next frame), the commanded velocity turning
slowly (1.3 m/s, 45 deg/s, a different start heading per session). Latency = from
sending the request to having read the whole answer (the JSON is parsed afterwards,
outside the measurement). Prints the percentiles over all steps; exit 1 if a request
failed. One process per session, not one thread: with threads, a thread whose answer
had arrived waited for the interpreter lock while another parsed JSON (switch interval
5 ms), which put the client's own waits into the measured tail.

  python3 scripts/session_latency.py --url http://127.0.0.1:8080 --graph default \\
      --units-per-metre 17.73 [--sessions 8] [--steps 200] [--frames 1] [--token T]
"""

import argparse
import http.client
import json
import math
import multiprocessing
import socket
import sys
import time
import urllib.parse


class OneSendConnection(http.client.HTTPConnection):
    """http.client sends a request's headers and body in two send() calls. With Nagle's
    algorithm on (Python's default) the body then waits for the server's delayed ACK of the
    headers, up to 40 ms; with TCP_NODELAY the server may still wait for the second segment
    whenever the client is descheduled between the calls. Browsers and curl send a small
    request in one write; so does this client (and it sets TCP_NODELAY)."""

    def _send_output(self, message_body=None, encode_chunked=False):
        self._buffer.extend((b'', b''))
        msg = b'\r\n'.join(self._buffer)
        del self._buffer[:]
        self.send(msg + (message_body or b''))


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
        conn.request(method, path, body=None if body is None else json.dumps(body).encode(), headers=headers)
        r = conn.getresponse()
        data = r.read()
        if r.status >= 300:
            raise RuntimeError(f'{method} {path}: {r.status} {data[:300]!r}')
        return data

    base = f'/v1/graphs/{urllib.parse.quote(a.graph)}/sessions'
    ctx = multiprocessing.get_context('fork')
    start = ctx.Barrier(a.sessions)
    results = ctx.Queue()

    def run(s):  # one session, in its own process; puts (latencies ms, error or None)
        conn = OneSendConnection(u.hostname, u.port or 80, timeout=60)
        conn.connect()
        conn.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        mine = []
        try:
            created = json.loads(request(conn, 'POST', base, {'position': [0, 0], 'heading_rad': 0}))
            sid = created['id']
            dt = created['frame_time_s']
            start.wait()
            for k in range(a.steps):
                h = s + math.radians(45) * k * a.frames * dt
                v = 1.3 * a.units_per_metre
                body = {'velocity': [v * math.sin(h), v * math.cos(h)], 'frames': a.frames}
                t0 = time.perf_counter()
                data = request(conn, 'POST', f'{base}/{sid}/step', body)
                mine.append(1000 * (time.perf_counter() - t0))
                if len(json.loads(data)['frames']) != a.frames:
                    raise RuntimeError('step: wrong frame count')
            request(conn, 'DELETE', f'{base}/{sid}')
            results.put((mine, None))
        except Exception as e:  # reported below
            start.abort()
            results.put(([], str(e)))
        finally:
            conn.close()

    procs = [ctx.Process(target=run, args=(s,)) for s in range(a.sessions)]
    t0 = time.perf_counter()
    for p in procs:
        p.start()
    lat, errors = [], []
    for _ in procs:
        mine, err = results.get(timeout=600)
        lat.extend(mine)
        if err:
            errors.append(err)
    for p in procs:
        p.join()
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
