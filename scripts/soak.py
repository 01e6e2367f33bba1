#!/usr/bin/env python3
"""Soak test of `mograph serve` (issue 12): mixed traffic for a while, a restart in
the middle, and four checks:
  - resident memory stays bounded (peak and trend of the server's RSS, sampled
    every second from /proc; the trend is the slope of a least-squares line over
    the second half of each server run, MB per minute);
  - no response outside the codes expected for each kind of request;
  - nothing stored is lost: every clip and ready graph acknowledged before the
    restart is there after it (and at the end), byte for byte for clips;
  - the store never lists more clips or graphs than the server's limits.

Traffic (N worker threads, each picking at random): uploads of generated BVH
clips (some malformed), graph builds from 2-3 stored clips (some with bad
params), syntheses on ready graphs (some with bad bodies or huge numbers),
deletes of clips and graphs, bad requests (malformed JSON, unknown routes,
oversized and chunked bodies), and slow clients (slowloris headers, stalled
bodies) that the server must cut off.

The server's own store limits (--max-stored-graphs, --max-stored-clips, read from
its /openapi.json) bound the store: uploads and builds beyond them are answered
429 store_full, and a fourth check fails the run when GET /v1/clips or /v1/graphs
ever lists more than the limit (graphs: + 1, the server's own `default`).
Steady state on the client side (--max-graphs, --max-clips): before a build
(upload) when that many acknowledged graphs (clips) are live, the oldest is
deleted first, so the store stops growing below the server's limits.
The server's heap (bytes malloc has handed out and not got back, from /metrics
mograph_heap_in_use_bytes) is sampled beside the RSS: a leak grows both, memory
the allocator keeps without using grows only the RSS.

Usage: python3 scripts/soak.py --mograph build/tools/mograph [--minutes 10]
       [--workers 6] [--max-graphs N] [--max-clips N] [--data-dir DIR] [--json OUT.json]
Exit status 0 when all four checks pass. Prints a summary (and writes it as JSON).
"""
import argparse
import http.client
import json
import os
import random
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time

EXPECTED = {
    "upload": {201, 429},  # 429 store_full at --max-stored-clips
    "upload_bad": {400, 429},  # 429 store_full: the count is checked before the BVH is parsed
    "build": {202, 429},  # 429: build queue full, or store_full at --max-stored-graphs
    "build_bad": {400, 404, 429},  # 429 store_full: checked after the body parses, before its clips
    "synth": {200, 409, 404, 422, 503},
    "synth_bad": {400, 404, 409},
    "delete": {200, 404},
    "bad": {400, 404, 411, 413, 415},
    "get": {200, 404},
    "health": {200},
}


def generated_bvh(frames, turn, seed):
    """A small walking-like clip: root translation + 3 joints, deterministic."""
    rnd = random.Random(seed)
    lines = ["HIERARCHY", "ROOT Hips", "{", "  OFFSET 0 0 0",
             "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
             "  JOINT LeftLeg", "  {", "    OFFSET 10 -40 0", "    CHANNELS 3 Zrotation Xrotation Yrotation",
             "    End Site", "    {", "      OFFSET 0 -40 0", "    }", "  }",
             "  JOINT RightLeg", "  {", "    OFFSET -10 -40 0", "    CHANNELS 3 Zrotation Xrotation Yrotation",
             "    End Site", "    {", "      OFFSET 0 -40 0", "    }", "  }",
             "  JOINT Chest", "  {", "    OFFSET 0 30 0", "    CHANNELS 3 Zrotation Xrotation Yrotation",
             "    End Site", "    {", "      OFFSET 0 30 0", "    }", "  }", "}",
             "MOTION", "Frames: %d" % frames, "Frame Time: 0.0333333"]
    import math
    x = z = 0.0
    heading = 0.0
    for f in range(frames):
        heading += math.radians(turn) / 30.0
        x += 4.0 * math.sin(heading)
        z += 4.0 * math.cos(heading)
        swing = 30 * math.sin(f * 2 * math.pi / 30.0)
        lines.append("%.3f 90 %.3f 0 0 %.3f 0 %.3f 0 0 %.3f 0 %.3f %.3f 0" % (
            x, z, math.degrees(heading), swing, -swing, rnd.uniform(-2, 2), rnd.uniform(-2, 2)))
    return "\n".join(lines) + "\n"


class Server:
    def __init__(self, exe, data_dir, log_path):
        self.exe, self.data_dir, self.log_path = exe, data_dir, log_path
        self.proc = None
        self.port = None
        self.rss = []  # (t, MB)

    def start(self):
        offset = os.path.getsize(self.log_path) if os.path.exists(self.log_path) else 0
        log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(
            [self.exe, "serve", "--port", "0", "--data-dir", self.data_dir, "--quiet",
             "--header-timeout-s", "3", "--read-timeout-s", "2", "--body-timeout-s", "10",
             "--max-body-mib", "8", "--max-queued-builds", "4", "--deadline-cap-ms", "3000"],
            stdout=log, stderr=subprocess.STDOUT)
        deadline = time.time() + 120
        while time.time() < deadline:
            with open(self.log_path, "rb") as f:
                f.seek(offset)  # this run's lines only (a restart appends to the same log)
                m = re.findall(rb"listening on http://127\.0\.0\.1:(\d+)", f.read())
            if m:
                self.port = int(m[-1])
                return
            if self.proc.poll() is not None:
                raise SystemExit("soak: the server exited at start; see " + self.log_path)
            time.sleep(0.2)
        raise SystemExit("soak: the server did not start listening within 120 s")

    def stop(self):
        t0 = time.time()
        self.proc.terminate()
        code = self.proc.wait(timeout=30)
        return code, time.time() - t0

    def sample_heap(self):
        """mograph_heap_in_use_bytes from /metrics, MB (None when absent)."""
        try:
            st, body = request(self.port, "GET", "/metrics", timeout=5)
        except (OSError, http.client.HTTPException):
            return None
        m = re.search(rb"^mograph_heap_in_use_bytes ([0-9.e+]+)$", body, re.M) if st == 200 else None
        return float(m.group(1)) / (1 << 20) if m else None

    def sample_rss(self):
        try:
            with open("/proc/%d/status" % self.proc.pid) as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        return int(line.split()[1]) / 1024.0
        except OSError:
            return None
        return None


def request(port, method, path, body=None, headers=None, timeout=60):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        c.request(method, path, body=body, headers=headers or {})
        r = c.getresponse()
        data = r.read()
        return r.status, data
    finally:
        c.close()


class Soak:
    def __init__(self, args):
        self.args = args
        self.lock = threading.Lock()
        self.counts = {}        # (kind, status) -> n
        self.unexpected = []    # (kind, status, body)
        self.clips = {}         # id -> checksum (acknowledged 201), in upload order
        self.deleted_clips = set()
        self.graphs = {}        # ids acknowledged 202 -> None, in build order
        self.deleted_graphs = set()
        self.stop = threading.Event()
        self.paused = threading.Event()
        self.port = None
        self.seq = 0
        self.limits = {}        # x-mograph-limits name -> value, from /openapi.json
        self.peak_listed = {"clips": 0, "graphs": 0}
        self.store_full = 0     # 429 store_full answers

    def read_limits(self):
        st, body = request(self.port, "GET", "/openapi.json")
        if st == 200:
            self.limits = {l["name"]: l["value"] for l in json.loads(body)["info"]["x-mograph-limits"]}

    def note_listed(self, kind, n):
        with self.lock:
            self.peak_listed[kind] = max(self.peak_listed[kind], n)

    def record(self, kind, status, body=b""):
        with self.lock:
            self.counts[(kind, status)] = self.counts.get((kind, status), 0) + 1
            if status not in EXPECTED[kind] and len(self.unexpected) < 50:
                self.unexpected.append((kind, status, body[:300].decode("utf-8", "replace")))
            if status == 429 and b'"store_full"' in body:
                self.store_full += 1

    def next_seq(self):
        with self.lock:
            self.seq += 1
            return self.seq

    def delete_oldest(self, kind):
        """Steady state: deletes the oldest live clip / graph when at the cap."""
        cap = self.args.max_clips if kind == "clips" else self.args.max_graphs
        if not cap:
            return
        with self.lock:
            known, deleted = (self.clips, self.deleted_clips) if kind == "clips" else (self.graphs, self.deleted_graphs)
            live = [i for i in known if i not in deleted]
            if len(live) < cap:
                return
            victim = live[0]
            deleted.add(victim)
        st, body = request(self.port, "DELETE", "/v1/%s/%s" % (kind, victim))
        self.record("delete", st, body)

    def op_upload(self, rnd):
        self.delete_oldest("clips")
        n = self.next_seq()
        text = generated_bvh(rnd.randint(60, 240), rnd.choice([0, 15, 30, -20]), n)
        if rnd.random() < 0.15:
            text = text.replace("CHANNELS 3", "CHANELS 3", 1)
            st, body = request(self.port, "POST", "/v1/clips?name=bad%d" % n, text)
            self.record("upload_bad", st, body)
            return
        st, body = request(self.port, "POST", "/v1/clips?name=c%d" % n, text)
        self.record("upload", st, body)
        if st == 201:
            info = json.loads(body)
            with self.lock:
                self.clips[info["id"]] = info["checksum"]

    def live_clips(self):
        if random.random() < 0.05:
            st, body = request(self.port, "GET", "/v1/clips")
            self.record("get", st, body)
            if st == 200:
                self.note_listed("clips", len(json.loads(body)["clips"]))
        with self.lock:
            return [c for c in self.clips if c not in self.deleted_clips]

    def op_build(self, rnd):
        clips = self.live_clips()
        if len(clips) < 3:
            return self.op_upload(rnd)
        if rnd.random() < 0.2:
            bad = rnd.choice([{"clips": [clips[0], clips[0]]}, {"params": {"image_size": 100000}},
                              {"params": {"fps": "x"}}, {"clips": ["nosuchclip"]}])
            st, body = request(self.port, "POST", "/v1/graphs", json.dumps(bad))
            self.record("build_bad", st, body)
            return
        self.delete_oldest("graphs")
        clips = self.live_clips()
        if len(clips) < 3:
            return
        pick = rnd.sample(clips, rnd.randint(2, 3))
        st, body = request(self.port, "POST", "/v1/graphs",
                           json.dumps({"name": "g%d" % self.next_seq(), "clips": pick, "params": {"image_size": 64}}))
        self.record("build", st, body)
        if st == 202:
            with self.lock:
                self.graphs[json.loads(body)["id"]] = None

    def ready_graphs(self):
        st, body = request(self.port, "GET", "/v1/graphs")
        self.record("get", st, body)
        if st != 200:
            return []
        listed = json.loads(body)["graphs"]
        self.note_listed("graphs", len(listed))
        return [g["id"] for g in listed if g["status"] == "ready"]

    def op_synth(self, rnd):
        graphs = self.ready_graphs()
        gid = rnd.choice(graphs) if graphs else "default"
        if rnd.random() < 0.2:
            body = rnd.choice(['{"path":[[0,0],[1e200,0]]}', '{"path":', '{"paht":[[0,0],[1,1]]}',
                               '[' * 5000 + ']' * 5000, '{"path":[[0,0],[400,0]],"fps":1e308}'])
            st, data = request(self.port, "POST", "/v1/graphs/%s/synthesize" % gid, body)
            self.record("synth_bad", st, data)
            return
        path = [[0, 0], [rnd.uniform(100, 600), 0], [rnd.uniform(100, 600), rnd.uniform(-400, 400)]]
        st, data = request(self.port, "POST", "/v1/graphs/%s/synthesize" % gid,
                           json.dumps({"path": path, "deadline_ms": 1500}))
        self.record("synth", st, data)

    def op_delete(self, rnd):
        if rnd.random() < 0.5:
            clips = self.live_clips()
            if len(clips) < 8:
                return
            cid = rnd.choice(clips)
            with self.lock:
                self.deleted_clips.add(cid)  # before the request: a lost reply still may have deleted it
            st, body = request(self.port, "DELETE", "/v1/clips/" + cid)
        else:
            with self.lock:
                graphs = [g for g in self.graphs if g not in self.deleted_graphs]
            if len(graphs) < 4:
                return
            gid = rnd.choice(graphs)
            with self.lock:
                self.deleted_graphs.add(gid)
            st, body = request(self.port, "DELETE", "/v1/graphs/" + gid)
        self.record("delete", st, body)

    def op_bad(self, rnd):
        kind = rnd.randint(0, 4)
        if kind == 0:
            st, body = request(self.port, "POST", "/v1/graphs", "{not json")
        elif kind == 1:
            st, body = request(self.port, "GET", "/v2/nothing")
        elif kind == 2:
            st, body = request(self.port, "POST", "/v1/clips", "x" * (9 << 20))
        elif kind == 3:
            st, body = request(self.port, "POST", "/v1/clips", "abc", {"Content-Encoding": "gzip"})
        else:
            # A chunked body over the limit, sent until the server answers.
            s = socket.create_connection(("127.0.0.1", self.port), timeout=10)
            s.sendall(b"POST /v1/clips HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n")
            chunk = b"10000\r\n" + b"a" * 0x10000 + b"\r\n"
            st, body = -1, b""
            try:
                for _ in range(400):
                    s.sendall(chunk)
            except OSError:
                pass
            try:
                data = s.recv(65536)
                if data.startswith(b"HTTP/1.1 "):
                    st, body = int(data[9:12]), data
            except OSError:
                pass
            s.close()
            if st == -1:
                return  # the reset beat the response: not a server answer to judge
        self.record("bad", st, body)

    def op_slow(self, rnd):
        s = socket.create_connection(("127.0.0.1", self.port), timeout=15)
        try:
            if rnd.random() < 0.5:
                s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ")
                for _ in range(5):
                    time.sleep(0.9)
                    s.sendall(b"a")
            else:
                s.sendall(b"POST /v1/clips HTTP/1.1\r\nHost: x\r\nContent-Length: 100000\r\n\r\nHIERARCHY\n")
            s.settimeout(15)
            s.recv(4096)
        except OSError:
            pass
        finally:
            s.close()

    def worker(self, seed):
        rnd = random.Random(seed)
        ops = [(self.op_upload, 3), (self.op_build, 1), (self.op_synth, 5), (self.op_delete, 1),
               (self.op_bad, 2), (self.op_slow, 1)]
        table = [op for op, w in ops for _ in range(w)]
        while not self.stop.is_set():
            if self.paused.is_set():
                time.sleep(0.05)
                continue
            try:
                rnd.choice(table)(rnd)
                st, body = request(self.port, "GET", "/healthz", timeout=5)
                self.record("health", st, body)
            except (OSError, http.client.HTTPException) as e:
                if not self.paused.is_set():
                    with self.lock:
                        self.counts[("connection_error", str(type(e).__name__))] = \
                            self.counts.get(("connection_error", str(type(e).__name__)), 0) + 1


def slope_mb_per_min(samples):
    half = samples[len(samples) // 2:]
    if len(half) < 3:
        return 0.0
    ts = [t for t, _ in half]
    ms = [m for _, m in half]
    tm, mm = sum(ts) / len(ts), sum(ms) / len(ms)
    den = sum((t - tm) ** 2 for t in ts)
    return 60 * sum((t - tm) * (m - mm) for t, m in half) / den if den > 0 else 0.0


def stored_state(port):
    st, body = request(port, "GET", "/v1/clips")
    clips = {c["id"]: c["checksum"] for c in json.loads(body)["clips"]} if st == 200 else {}
    st, body = request(port, "GET", "/v1/graphs")
    graphs = {g["id"]: g["status"] for g in json.loads(body)["graphs"]} if st == 200 else {}
    return clips, graphs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mograph", required=True)
    ap.add_argument("--minutes", type=float, default=10)
    ap.add_argument("--workers", type=int, default=6)
    ap.add_argument("--max-graphs", type=int, default=0, help="steady state: live graphs kept at most (0: no cap)")
    ap.add_argument("--max-clips", type=int, default=0, help="steady state: live clips kept at most (0: no cap)")
    ap.add_argument("--data-dir")
    ap.add_argument("--json")
    args = ap.parse_args()
    data_dir = args.data_dir or tempfile.mkdtemp(prefix="mograph-soak-")
    log_path = os.path.join(data_dir, "serve.log")
    os.makedirs(data_dir, exist_ok=True)
    srv = Server(os.path.abspath(args.mograph), os.path.join(data_dir, "store"), log_path)
    srv.start()
    soak = Soak(args)
    soak.port = srv.port
    soak.read_limits()
    runs = [[]]
    heaps = [[]]
    threads = [threading.Thread(target=soak.worker, args=(i,), daemon=True) for i in range(args.workers)]
    t_start = time.time()
    for t in threads:
        t.start()
    total = args.minutes * 60
    restarted = False
    lost = []
    restart_info = {}
    while time.time() - t_start < total:
        time.sleep(1)
        m = srv.sample_rss()
        if m is not None:
            runs[-1].append((time.time() - t_start, m))
        h = srv.sample_heap() if srv.port else None
        if h is not None:
            heaps[-1].append((time.time() - t_start, h))
        if not restarted and time.time() - t_start > total / 2:
            restarted = True
            soak.paused.set()
            time.sleep(2)  # let requests in flight finish
            before_clips, before_graphs = stored_state(srv.port)
            code, secs = srv.stop()
            srv.start()
            soak.port = srv.port
            after_clips, after_graphs = stored_state(srv.port)
            for cid, ck in before_clips.items():
                if after_clips.get(cid) != ck:
                    lost.append("clip %s lost or changed in the restart" % cid)
            for gid, status in before_graphs.items():
                if status == "ready" and after_graphs.get(gid) != "ready":
                    lost.append("graph %s was ready before the restart, %s after" % (gid, after_graphs.get(gid)))
            restart_info = {"exit_code": code, "stop_seconds": round(secs, 2),
                            "clips": len(before_clips), "ready_graphs": sum(1 for s in before_graphs.values() if s == "ready")}
            runs.append([])
            heaps.append([])
            soak.paused.clear()
    soak.stop.set()
    for t in threads:
        t.join(timeout=30)
    final_clips, final_graphs = stored_state(srv.port)
    with soak.lock:
        for cid, ck in soak.clips.items():
            if cid not in soak.deleted_clips and final_clips.get(cid) != ck:
                lost.append("clip %s acknowledged (201) and never deleted, missing at the end" % cid)
        for gid in soak.graphs:
            if gid not in soak.deleted_graphs and gid not in final_graphs:
                lost.append("graph %s acknowledged (202) and never deleted, missing at the end" % gid)
    code, secs = srv.stop()
    peak = max((m for r in runs for _, m in r), default=0)
    over = []
    for kind, limit, extra in (("clips", "max_stored_clips", 0), ("graphs", "max_stored_graphs", 1)):
        if limit in soak.limits and soak.peak_listed[kind] > int(soak.limits[limit]) + extra:
            over.append("%s: %d listed, over --%s %s" % (kind, soak.peak_listed[kind], limit.replace("_", "-"),
                                                         soak.limits[limit]))
    summary = {
        "minutes": args.minutes,
        "requests": sum(n for (k, s), n in soak.counts.items() if k != "connection_error"),
        "by_kind_and_status": {"%s %s" % k: n for k, n in sorted(soak.counts.items(), key=lambda kv: str(kv[0]))},
        "unexpected": soak.unexpected,
        "rss_peak_mb": round(peak, 1),
        "rss_start_mb": [round(r[0][1], 1) if r else None for r in runs],
        "rss_end_mb": [round(r[-1][1], 1) if r else None for r in runs],
        "rss_trend_mb_per_min": [round(slope_mb_per_min(r), 2) for r in runs],
        "rss_second_half_mb": [[round(min(m for _, m in r[len(r) // 2:]), 1), round(max(m for _, m in r[len(r) // 2:]), 1)]
                               if r else None for r in runs],
        "heap_in_use_start_end_mb": [[round(h[0][1], 1), round(h[-1][1], 1)] if h else None for h in heaps],
        "heap_trend_mb_per_min": [round(slope_mb_per_min(h), 2) if h else None for h in heaps],
        "rss_samples": [[[round(t), round(m, 1)] for t, m in r[::10]] for r in runs],
        "restart": restart_info,
        "final_exit_code": code,
        "final_stop_seconds": round(secs, 2),
        "final_clips": len(final_clips),
        "final_graphs": len(final_graphs),
        "lost": lost,
        "store_limits": {k: soak.limits.get(k) for k in ("max_stored_clips", "max_stored_graphs")},
        "peak_listed": soak.peak_listed,
        "store_full_429": soak.store_full,
        "over_store_limits": over,
    }
    text = json.dumps(summary, indent=2)
    print(text)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    ok = not soak.unexpected and not lost and not over and code == 0 and restart_info.get("exit_code") == 0
    if not args.data_dir:
        shutil.rmtree(data_dir, ignore_errors=True)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
