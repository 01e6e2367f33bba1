#!/usr/bin/env python3
"""Runs the examples of README.md and docs/api.md against a live `mograph serve`.

Every fenced code block of a Markdown file that mentions `curl` or `mograph` is an
example. Its command lines run in order, in one scratch directory, against one server
started for the file (`mograph serve --port 0` on a fresh data dir: the generated
`default` graph), with `localhost:8080` / `127.0.0.1:8080` replaced by the server's
ephemeral port, `mograph` on PATH being the built binary and `curl` a wrapper that adds
`--fail-with-body` (an HTTP status >= 400 fails the example, as it would fail a user who
checks). Commands run under `bash -o pipefail`, so `curl ... | grep X` fails when X is
absent. The server's own "serve: try: ..." line is run too.

In a block, a line is a command unless it starts with `{`, `[`, `"`, `#` or whitespace
(those are sample output, comments or the continuation of a command ending in `\\`).
Sample output that names JSON keys (`"key":`) must name keys the real answer has.
Before each command the runner waits (up to 300 s) until no graph is building, as a
reader would before the next step.

Markers: HTML comments on the lines just before a block's opening fence (invisible in
the rendered page):
  <!-- doc-test: skip REASON -->              the block is not run (say why)
  <!-- doc-test: skip-line "TEXT" REASON -->  the command containing TEXT is not run
  <!-- doc-test: xfail "TEXT" REASON -->      the command containing TEXT is expected to
      fail today (a known bug); when it passes the test fails, saying to remove the marker
  <!-- doc-test: synopsis -->                 a usage line: every --flag in it must be a
      flag of that `mograph` command (checked against its --help), nothing is run
Tables: in a row starting with "| `mograph CMD" every --flag must be in `mograph CMD
--help`; in a row starting with "| `--flag" (docs/api.md's limits) the flag must be in
`mograph serve --help`.

Usage: doc_examples.py --mograph EXE --doc FILE [--fixtures DIR] [--keep DIR]
       doc_examples.py --mograph EXE --self-test
Exit 0 when every example passed (xfails failing as expected), 1 otherwise.
"""

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

MARKER = re.compile(r'^\s*<!--\s*doc-test:\s*(skip-line|skip|xfail|synopsis)\b\s*(.*?)\s*-->\s*$')
FENCE = re.compile(r'^(\s*)```(\S*)\s*$')
QUOTED = re.compile(r'^"([^"]+)"\s*(.*)$')


class Block:
    def __init__(self, doc, line, lang, lines, markers):
        self.doc, self.line, self.lang, self.lines, self.markers = doc, line, lang, lines, markers

    def marker(self, kind):
        return [m for m in self.markers if m[0] == kind]


def parse_blocks(path):
    """Fenced blocks with the doc-test markers just above them."""
    text = open(path, encoding='utf-8').read().split('\n')
    blocks, i = [], 0
    while i < len(text):
        m = FENCE.match(text[i])
        if not m:
            i += 1
            continue
        indent, lang = m.group(1), m.group(2)
        markers, k = [], i - 1
        while k >= 0 and MARKER.match(text[k]):
            mk = MARKER.match(text[k])
            markers.insert(0, (mk.group(1), mk.group(2), k + 1))
            k -= 1
        start, body, i = i + 1, [], i + 1
        while i < len(text) and not re.match(r'^\s*```\s*$', text[i]):
            body.append(text[i][len(indent):] if text[i].startswith(indent) else text[i].lstrip())
            i += 1
        if i >= len(text):
            raise SystemExit(f'{path}:{start}: unclosed code block')
        blocks.append(Block(path, start, lang, body, markers))
        i += 1
    return blocks


def is_example(block):
    if block.lang and block.lang not in ('sh', 'bash', 'shell', 'console'):
        return False
    return any(re.search(r'\b(curl|mograph)\b', l) for l in block.lines)


def commands(block):
    """[(line number, command, sample output lines)] of a block."""
    out, i = [], 0
    lines = block.lines
    while i < len(lines):
        l = lines[i]
        if not l.strip() or l[0] in '{["# \t':
            if out and l.strip() and not l.startswith('#'):
                out[-1][2].append(l)
            i += 1
            continue
        num, cmd = block.line + i + 1, l
        while cmd.endswith('\\') and i + 1 < len(lines):
            i += 1
            cmd = cmd + '\n' + lines[i]
        out.append((num, cmd, []))
        i += 1
    return out


def quoted_arg(rest, where):
    m = QUOTED.match(rest)
    if not m:
        raise SystemExit(f'{where}: marker needs "TEXT" then a reason: {rest!r}')
    if not m.group(2):
        raise SystemExit(f'{where}: marker without a reason')
    return m.group(1), m.group(2)


# ---------------------------------------------------------------------------------------
# Flags of the `mograph` commands, from their --help.

_help_cache = {}


def help_flags(mograph, command):
    if command not in _help_cache:
        args = [mograph] + ([command] if command else []) + ['--help']
        r = subprocess.run(args, capture_output=True, text=True, timeout=60)
        if r.returncode != 0:
            _help_cache[command] = None
        else:
            _help_cache[command] = set(re.findall(r'(--[a-z][a-z0-9-]*)', r.stdout + r.stderr))
    return _help_cache[command]


def check_flags(mograph, command, text, where):
    flags = help_flags(mograph, command)
    if flags is None:
        return [f'{where}: `mograph {command} --help` failed: no such command?']
    wanted = sorted(set(re.findall(r'(?<![\w-])(--[a-z][a-z0-9-]*)', text)))
    return [f'{where}: `mograph {command}` has no flag {f} (not in its --help)' for f in wanted if f not in flags]


def check_tables(mograph, path):
    errors, rows = [], 0
    for n, line in enumerate(open(path, encoding='utf-8'), 1):
        m = re.match(r'^\|\s*`mograph (\w+)([^`]*)`', line)
        if m:
            rows += 1
            errors += check_flags(mograph, m.group(1), m.group(2), f'{path}:{n}')
            continue
        m = re.match(r'^\|\s*`(--[a-z][a-z0-9-]*)`', line)
        if m:
            rows += 1
            errors += check_flags(mograph, 'serve', m.group(1), f'{path}:{n}')
    return errors, rows


# ---------------------------------------------------------------------------------------
# The server and the scratch directory.

class Server:
    def __init__(self, mograph, work, extra=()):
        self.log_path = os.path.join(work, 'serve.log')
        self.log = open(self.log_path, 'w')
        self.proc = subprocess.Popen([mograph, 'serve', '--port', '0', '--data-dir', os.path.join(work, 'store')]
                                     + list(extra), cwd=work, stdout=self.log, stderr=subprocess.STDOUT)
        self.port, self.try_line = None, None
        deadline = time.time() + 300
        while time.time() < deadline:
            text = open(self.log_path).read()
            m = re.search(r'listening on http://[^:]+:(\d+)', text)
            # The "serve: try:" line (or "serve: no graph to try") is a second write after
            # "listening on": under load it can be a moment behind, so wait for one of them.
            if m and (re.search(r'serve: try: .*\n', text) or 'serve: no graph to try' in text):
                self.port = int(m.group(1))
                t = re.search(r'serve: try: (.*)', text)
                self.try_line = t.group(1).strip() if t else None
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        self.stop()
        raise SystemExit('mograph serve did not start:\n' + open(self.log_path).read()[-3000:])

    def url(self, route):
        return f'http://127.0.0.1:{self.port}{route}'

    def wait_idle(self, timeout=300):
        """Until no graph is building (a reader waits for the build before the next step)."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            try:
                with urllib.request.urlopen(self.url('/v1/graphs'), timeout=10) as r:
                    graphs = json.load(r).get('graphs', [])
            except Exception:  # noqa: BLE001 - the server's answer is checked by the examples
                return
            if not any(g.get('status') == 'building' for g in graphs):
                return
            time.sleep(0.2)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()
        return self.proc.returncode


CURL_WRAPPER = '''#!/bin/sh
# doc_examples.py: an example whose request gets an HTTP error status (or any curl
# error) fails, also where curl is not the last command of a pipeline.
{curl} --fail-with-body "$@"
rc=$?
if [ "$rc" -ne 0 ]; then echo "curl exited $rc (22: HTTP status >= 400)" >> "$DOC_TEST_CURL_FAILURES"; fi
exit "$rc"
'''


def prepare_work(mograph, work, fixtures, clips=True):
    """Scratch dir: `mograph` and the curl wrapper on PATH, the files the examples name."""
    bindir = os.path.join(work, '.bin')
    os.makedirs(bindir)
    os.symlink(os.path.abspath(mograph), os.path.join(bindir, 'mograph'))
    curl = shutil.which('curl')
    if not curl:
        raise SystemExit('curl not found (scripts/setup.sh installs it)')
    with open(os.path.join(bindir, 'curl'), 'w') as f:
        f.write(CURL_WRAPPER.format(curl=curl))
    os.chmod(os.path.join(bindir, 'curl'), 0o755)
    # The clips the examples upload (07_01.bvh, 07_02.bvh): the CMU files of those names
    # from --fixtures (default $MOGRAPH_DATA/cmu), copied into the scratch directory only.
    # Without them (and without MOGRAPH_REQUIRE_DATA=1) the generated set's walks stand in
    # under those names, and sample outputs' keys are not checked (their hygiene differs).
    names = ['07_01.bvh', '07_02.bvh']
    if not clips:
        return bindir, False
    if all(os.path.isfile(os.path.join(fixtures, n)) for n in names):
        for n in names:
            shutil.copy(os.path.join(fixtures, n), os.path.join(work, n))
        return bindir, True
    if os.environ.get('MOGRAPH_REQUIRE_DATA') == '1':
        raise SystemExit(f'MOGRAPH_REQUIRE_DATA=1 and {names} not found in {fixtures}')
    print(f'NOTE: {names} not in {fixtures}: generated walks stand in, sample keys not checked')
    gen = os.path.join(work, '.generated')
    subprocess.run([mograph, 'generate', '--out', gen], check=True, capture_output=True, timeout=120)
    walks = sorted(n for n in os.listdir(gen) if n.endswith('.bvh'))
    for name, src in zip(names, walks):
        shutil.copy(os.path.join(gen, src), os.path.join(work, name))
    return bindir, False


def sample_keys(sample):
    return sorted(set(re.findall(r'"([A-Za-z_][A-Za-z0-9_]*)"\s*:', '\n'.join(sample))))


def run_command(cmd, server, work, bindir):
    """Runs cmd under bash; returns (command run, result, curl failures)."""
    cmd = re.sub(r'\b(localhost|127\.0\.0\.1):8080\b', f'127.0.0.1:{server.port}', cmd)
    failures = os.path.join(work, '.curl_failures')
    if os.path.exists(failures):
        os.remove(failures)
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get('PATH', ''), PAGER='cat',
               DOC_TEST_CURL_FAILURES=failures)
    r = subprocess.run(['bash', '-c', cmd], cwd=work, env=env, capture_output=True, text=True,
                       timeout=300, stdin=subprocess.DEVNULL)
    curl = open(failures).read().strip() if os.path.exists(failures) else ''
    return cmd, r, curl


def run_try_line_with_token(mograph):
    """The server's "serve: try:" line, run as printed, against a server with a token
    ($MOGRAPH_TOKEN set for the server and the command): it must work there too."""
    work = tempfile.mkdtemp(prefix='mograph_doc_token_')
    token = 'doc-test-token-5f1c'
    os.environ['MOGRAPH_TOKEN'] = token
    try:
        bindir, _ = prepare_work(mograph, work, None, clips=False)
        server = Server(mograph, work)
        failures = []
        try:
            if not server.try_line:
                return ['the server printed no "serve: try:" line']
            ran, r, curl = run_command(server.try_line, server, work, bindir)
            if curl or r.returncode != 0:
                failures.append(f'with a token, the "serve: try:" line fails: {curl or r.returncode}\n'
                                f'      command: {ran}\n      stdout: {r.stdout[-800:]!r}')
            print(f'{"FAIL" if failures else "PASS"}  "serve: try:" line with a token: {ran}')
        finally:
            server.stop()
        return failures
    finally:
        del os.environ['MOGRAPH_TOKEN']
        shutil.rmtree(work, ignore_errors=True)


def run_doc(mograph, doc, fixtures, keep=None):
    """Runs one Markdown file's examples; returns (failures, summary lines)."""
    failures, report = [], []
    errors, rows = check_tables(mograph, doc)
    failures += errors
    report.append(f'{doc}: {rows} table rows with flags checked against --help')
    blocks = [b for b in parse_blocks(doc) if is_example(b)]
    work = keep or tempfile.mkdtemp(prefix='mograph_doc_examples_')
    os.makedirs(work, exist_ok=True)
    bindir, check_samples = prepare_work(mograph, work, fixtures)
    server = Server(mograph, work)
    counts = {'pass': 0, 'xfail': 0, 'skip': 0}
    try:
        todo = []
        for b in blocks:
            where = f'{doc}:{b.line}'
            if b.marker('skip'):
                reason = b.marker('skip')[0][1]
                if not reason:
                    failures.append(f'{where}: skip marker without a reason')
                report.append(f'SKIP  {where}: block ({reason})')
                counts['skip'] += len(commands(b)) or 1
                continue
            if b.marker('synopsis'):
                m = re.match(r'\s*mograph\s+(\w+)', b.lines[0] if b.lines else '')
                if not m:
                    failures.append(f'{where}: a synopsis block starts with `mograph CMD`')
                    continue
                errors = check_flags(mograph, m.group(1), '\n'.join(b.lines), where)
                failures += errors
                report.append(f'{"FAIL" if errors else "PASS"}  {where}: synopsis of mograph {m.group(1)}')
                continue
            skips = [quoted_arg(m[1], f'{doc}:{m[2]}') for m in b.marker('skip-line')]
            xfails = [quoted_arg(m[1], f'{doc}:{m[2]}') for m in b.marker('xfail')]
            used = set()
            cmds = commands(b)
            if not cmds:
                failures.append(f'{where}: example block without a command line')
            for num, cmd, sample in cmds:
                skip = [s for s in skips if s[0] in cmd]
                xfail = [x for x in xfails if x[0] in cmd]
                for s in skip + xfail:
                    used.add(s[0])
                todo.append((f'{doc}:{num}', cmd, sample, skip, xfail))
            for text, _ in skips + xfails:
                if text not in used:
                    failures.append(f'{where}: marker "{text}" matches no command of the block')
        if server.try_line:
            todo.append(('server log "serve: try:" line', server.try_line, [], [], []))
        else:
            failures.append('the server printed no "serve: try:" line')
        for where, cmd, sample, skip, xfail in todo:
            first = cmd.split('\n')[0]
            if skip:
                report.append(f'SKIP  {where}: {first} ({skip[0][1]})')
                counts['skip'] += 1
                continue
            server.wait_idle()
            ran, r, curl = run_command(cmd, server, work, bindir)
            problem = None
            if curl:
                problem = curl
            elif r.returncode != 0:
                problem = f'exit status {r.returncode}'
            elif check_samples:
                missing = [k for k in sample_keys(sample) if f'"{k}"' not in r.stdout]
                if missing:
                    problem = 'the sample output names keys the answer lacks: ' + ', '.join(missing)
            detail = (f'\n      command: {ran}\n      stdout: {r.stdout[-1500:]!r}\n      stderr: {r.stderr[-1500:]!r}')
            if xfail:
                if problem:
                    report.append(f'XFAIL {where}: {first} ({xfail[0][1]}; {problem})')
                    counts['xfail'] += 1
                else:
                    failures.append(f'{where}: XPASS: marked expected-to-fail ({xfail[0][1]}) but passes now: '
                                    f'remove its <!-- doc-test: xfail --> marker{detail}')
                    report.append(f'XPASS {where}: {first}')
            elif problem:
                failures.append(f'{where}: {problem}{detail}')
                report.append(f'FAIL  {where}: {first} ({problem})')
            else:
                report.append(f'PASS  {where}: {first}')
                counts['pass'] += 1
    finally:
        status = server.stop()
        if status != 0:
            failures.append(f'mograph serve exited {status} on SIGTERM:\n' + open(server.log_path).read()[-2000:])
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
    report.append(f'{doc}: {counts["pass"]} passed, {counts["xfail"]} expected failures, '
                  f'{counts["skip"]} skipped, {len(failures)} failures')
    return failures, report


# ---------------------------------------------------------------------------------------
# Self-test: the runner catches what it promises to catch.

SELF_TEST_DOC = '''# self-test

<!-- doc-test: xfail "no-such-route" a 404 must count as a failure -->
```
curl -s localhost:8080/v1/no-such-route
```

<!-- doc-test: xfail "nothing" a grep that finds nothing fails the pipeline -->
```
curl -s localhost:8080/healthz | grep nothing
```

<!-- doc-test: xfail "healthz" the sample names a key the answer lacks -->
```
curl -s localhost:8080/healthz
{"status":"ok","no_such_key":1}
```

<!-- doc-test: xfail "/metrics" an xfail that passes is reported -->
```
curl -s localhost:8080/metrics
```

```
curl -s localhost:8080/healthz
{"status":"ok"}
mograph info 07_01.bvh --json
```

| `mograph build --no-such-flag` | a table flag that does not exist |

<!-- doc-test: synopsis -->
```
mograph serve [--port 8080] [--not-a-serve-flag]
```
'''


def self_test(mograph):
    work = tempfile.mkdtemp(prefix='mograph_doc_selftest_')
    try:
        doc = os.path.join(work, 'self_test.md')
        with open(doc, 'w') as f:
            f.write(SELF_TEST_DOC)
        fixtures = os.path.join(work, 'fixtures')
        subprocess.run([mograph, 'generate', '--out', fixtures], check=True, capture_output=True, timeout=120)
        walks = sorted(n for n in os.listdir(fixtures) if n.endswith('.bvh'))
        for name, src in zip(['07_01.bvh', '07_02.bvh'], walks):
            shutil.copy(os.path.join(fixtures, src), os.path.join(fixtures, name))
        failures, report = run_doc(mograph, doc, fixtures)
        print('\n'.join(report))
        expected = ['XPASS', '--no-such-flag', '--not-a-serve-flag']
        problems = [e for e in expected if not any(e in f for f in failures)]
        if len(failures) != len(expected):
            problems.append(f'{len(failures)} failures instead of {len(expected)}: {failures}')
        passes = sum(1 for l in report if l.startswith('PASS '))
        xfails = sum(1 for l in report if l.startswith('XFAIL '))
        if xfails != 3:
            problems.append(f'{xfails} expected failures seen instead of 3')
        if passes < 3:  # the healthz + mograph info block and the server's try line
            problems.append(f'{passes} passing examples instead of 3')
        for p in problems:
            print('self-test FAILED:', p)
        return 1 if problems else 0
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--mograph', required=True)
    ap.add_argument('--doc', action='append', default=[])
    ap.add_argument('--fixtures', help='directory holding 07_01.bvh and 07_02.bvh (default $MOGRAPH_DATA/cmu)')
    ap.add_argument('--keep', help='scratch directory to use and keep')
    ap.add_argument('--self-test', action='store_true')
    ap.add_argument('--try-line-with-token', action='store_true',
                    help='only run the server\'s "serve: try:" line against a server with a token')
    ap.add_argument('--expect-failure', metavar='REASON',
                    help='with --try-line-with-token: expected to fail today (REASON); passing fails')
    a = ap.parse_args()
    a.mograph = os.path.abspath(a.mograph)
    if a.self_test:
        return self_test(a.mograph)
    if a.try_line_with_token:
        failures = run_try_line_with_token(a.mograph)
        if a.expect_failure:
            if failures:
                print(f'XFAIL (expected: {a.expect_failure}):', *failures)
                return 0
            print('XPASS: the "serve: try:" line works with a token now: remove --expect-failure in '
                  'tests/docs/CMakeLists.txt')
            return 1
        for f in failures:
            print('FAILED:', f)
        return 1 if failures else 0
    if not a.fixtures:
        data = os.environ.get('MOGRAPH_DATA') or os.path.join(os.path.dirname(__file__), '..', '..', '..', 'shared',
                                                               'data', 'bvh')
        a.fixtures = os.path.join(data, 'cmu')
    status = 0
    for doc in a.doc:
        failures, report = run_doc(a.mograph, doc, a.fixtures, a.keep)
        print('\n'.join(report))
        for f in failures:
            print('FAILED:', f)
        status |= 1 if failures else 0
    return status


if __name__ == '__main__':
    sys.exit(main())
