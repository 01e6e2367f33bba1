#!/usr/bin/env python3
"""Checks the wiring of deploy/k8s/*.yaml (no cluster needed): ctest `k8s_manifests`.

  check_k8s.py DEPLOY_K8S_DIR MOGRAPH_EXE [DOCKERFILE]
  check_k8s.py --self-test DEPLOY_K8S_DIR MOGRAPH_EXE [DOCKERFILE]   (ctest `k8s_manifests_catch_mistakes`:
      each of MISTAKES applied to a copy of the manifests must be reported)

What must hold, each failure printed as "FILE: KIND/NAME: what":
  - every document parses, has apiVersion / kind / metadata.name; names are unique per kind;
  - every container runs the one image of the set, and its args start with a `mograph`
    subcommand whose --flags all exist in `MOGRAPH_EXE <subcommand> --help`;
  - every volumeMount names a volume of its pod, every persistentVolumeClaim volume a
    PVC defined here, and every absolute path in the args lies under a mount;
    paths a container writes (--out) are not under a readOnly mount;
  - Indexed Jobs: completionMode Indexed, JOB_COMPLETION_INDEX taken from the
    job-completion-index annotation, --shard-count equal to `completions`, and a
    `build --shard` Job's --out depends on the index (one part per pod);
  - the chain: the merge Job reads the folder the shard Job writes its parts into, and
    the batch Job's --graph is the graph the merge Job writes;
  - serve: readiness and liveness probes GET /healthz on the container's port, which is
    the one `--port` gives; the Service selects the Deployment's pod labels and targets
    that port; --token comes from a secretKeyRef to a Secret (and key) defined here;
  - the Dockerfile's runtime user id equals the pods' runAsUser (files on the volumes).
"""
import glob
import os
import re
import subprocess
import sys

import yaml

errors = []


def err(where, message):
    errors.append(f"{where}: {message}")


def main():
    k8s_dir, exe = sys.argv[1], sys.argv[2]
    dockerfile = sys.argv[3] if len(sys.argv) > 3 else None
    docs = []  # (file, doc)
    for path in sorted(glob.glob(os.path.join(k8s_dir, "*.yaml"))):
        try:
            for d in yaml.safe_load_all(open(path)):
                if d is not None:
                    docs.append((os.path.basename(path), d))
        except yaml.YAMLError as e:
            err(os.path.basename(path), f"does not parse: {e}")
    if not docs:
        err(k8s_dir, "no manifests")
        return

    objects = {}
    for f, d in docs:
        for key in ("apiVersion", "kind", "metadata"):
            if key not in d:
                err(f, f"missing {key}")
        kind, name = d.get("kind"), (d.get("metadata") or {}).get("name")
        if not name:
            err(f, f"{kind} without metadata.name")
            continue
        if (kind, name) in objects:
            err(f, f"{kind}/{name} defined twice")
        objects[(kind, name)] = (f, d)

    def of_kind(kind):
        return [(n, f, d) for (k, n), (f, d) in objects.items() if k == kind]

    pvcs = {n for n, _, _ in of_kind("PersistentVolumeClaim")}
    secrets = {n: d for n, _, d in of_kind("Secret")}
    help_cache = {}

    def help_text(sub):
        if sub not in help_cache:
            r = subprocess.run([exe, sub, "--help"], capture_output=True, text=True)
            help_cache[sub] = r.stdout if r.returncode == 0 else None
        return help_cache[sub]

    def flag(args, name):
        return args[args.index(name) + 1] if name in args and args.index(name) + 1 < len(args) else None

    images = set()
    users = set()
    workloads = {}  # component -> (where, args)
    for kind in ("Job", "Deployment"):
        for name, f, d in of_kind(kind):
            where = f"{f}: {kind}/{name}"
            spec = d.get("spec", {})
            pod = spec.get("template", {}).get("spec", {})
            labels = spec.get("template", {}).get("metadata", {}).get("labels", {})
            sc = pod.get("securityContext", {})
            if "runAsUser" in sc:
                users.add(sc["runAsUser"])
            else:
                err(where, "pod securityContext.runAsUser missing")
            volumes = {v["name"]: v for v in pod.get("volumes", [])}
            for v in volumes.values():
                claim = (v.get("persistentVolumeClaim") or {}).get("claimName")
                if "persistentVolumeClaim" in v and claim not in pvcs:
                    err(where, f"volume {v['name']} claims '{claim}', not a PVC defined here")
            containers = pod.get("containers", [])
            if not containers:
                err(where, "no containers")
            for c in containers:
                cw = f"{where}: container {c.get('name')}"
                images.add(c.get("image"))
                args = [str(a) for a in c.get("args", [])]
                if not args:
                    err(cw, "no args (expected a mograph subcommand)")
                    continue
                h = help_text(args[0])
                if h is None:
                    err(cw, f"'{args[0]}' is not a mograph subcommand")
                else:
                    for a in args:
                        if a.startswith("--") and not re.search(re.escape(a) + r"\b", h):
                            err(cw, f"mograph {args[0]} has no flag {a}")
                mounts = c.get("volumeMounts", [])
                for m in mounts:
                    if m["name"] not in volumes:
                        err(cw, f"volumeMount {m['name']} has no volume")

                def mount_of(path):
                    best = None
                    for m in mounts:
                        mp = m["mountPath"].rstrip("/")
                        if (path == mp or path.startswith(mp + "/")) and (best is None or len(mp) > len(best["mountPath"])):
                            best = m
                    return best

                for a in args:
                    if a.startswith("/") and mount_of(a) is None:
                        err(cw, f"path {a} is on no mounted volume")
                out = flag(args, "--out")
                if out and mount_of(out) and mount_of(out).get("readOnly"):
                    err(cw, f"--out {out} is on a read-only mount")
                env = {e["name"]: e for e in c.get("env", [])}
                for ref in re.findall(r"\$\((\w+)\)", " ".join(args)):
                    if ref not in env:
                        err(cw, f"args use $({ref}) but the container does not declare it in env")
                component = labels.get("app.kubernetes.io/component", name)
                workloads[component] = (cw, args, d, c, labels)

                if kind == "Job" and ("--shard" in args or "--shard-count" in args):
                    if spec.get("completionMode") != "Indexed":
                        err(cw, "sharded Job without completionMode: Indexed")
                    count = flag(args, "--shard-count")
                    if count is None or str(spec.get("completions")) != count:
                        err(cw, f"--shard-count {count} != completions {spec.get('completions')}")
                    if spec.get("parallelism", 1) > spec.get("completions", 1):
                        err(cw, "parallelism above completions")
                    idx = (env.get("JOB_COMPLETION_INDEX", {}).get("valueFrom") or {}).get("fieldRef", {})
                    if idx.get("fieldPath") != "metadata.annotations['batch.kubernetes.io/job-completion-index']":
                        err(cw, "JOB_COMPLETION_INDEX not taken from the job-completion-index annotation")
                    if args[0] == "build" and "$(JOB_COMPLETION_INDEX)" not in (out or ""):
                        err(cw, f"--out {out} is the same file for every index")
                if kind == "Job" and pod.get("restartPolicy") not in ("Never", "OnFailure"):
                    err(cw, "Job pods need restartPolicy Never or OnFailure")

    if len(images) != 1 or None in images:
        err("deploy/k8s", f"expected one image for every container, got {sorted(map(str, images))}")

    # The build -> merge -> batch chain.
    shard = workloads.get("build-shard")
    merge = workloads.get("build-merge")
    batch = workloads.get("batch")
    serve = workloads.get("serve")
    for comp, w in (("build-shard", shard), ("build-merge", merge), ("batch", batch), ("serve", serve)):
        if w is None:
            err("deploy/k8s", f"no workload labelled app.kubernetes.io/component: {comp}")
    if shard and merge:
        parts = os.path.dirname(flag(shard[1], "--out") or "")
        if flag(merge[1], "--merge") != parts:
            err(merge[0], f"--merge {flag(merge[1], '--merge')} is not the folder the shards write ({parts})")
        if "--shard" in merge[1]:
            err(merge[0], "the merge Job must not be sharded")
    if merge and batch and flag(batch[1], "--graph") != flag(merge[1], "--out"):
        err(batch[0], f"--graph {flag(batch[1], '--graph')} is not the merge's --out {flag(merge[1], '--out')}")

    # serve: probes, port, Service, Secret.
    if serve:
        cw, args, d, c, labels = serve
        ports = {p.get("name"): p["containerPort"] for p in c.get("ports", [])}
        port = flag(args, "--port")
        if port is None or int(port) not in ports.values():
            err(cw, f"--port {port} is not a containerPort {sorted(ports.values())}")
        for probe in ("readinessProbe", "livenessProbe"):
            g = (c.get(probe) or {}).get("httpGet")
            if not g:
                err(cw, f"{probe} missing (expected httpGet /healthz)")
                continue
            if g.get("path") != "/healthz":
                err(cw, f"{probe} path {g.get('path')}, expected /healthz")
            p = g.get("port")
            if (ports.get(p) if isinstance(p, str) else p) != (int(port) if port else None):
                err(cw, f"{probe} port {p} is not the serve port {port}")
        selector = d["spec"].get("selector", {}).get("matchLabels", {})
        if any(labels.get(k) != v for k, v in selector.items()):
            err(cw, "the Deployment's selector does not match its pod labels")
        services = of_kind("Service")
        if not services:
            err("deploy/k8s", "no Service for serve")
        for name, f, s in services:
            sel = s["spec"].get("selector", {})
            if not sel or any(labels.get(k) != v for k, v in sel.items()):
                err(f"{f}: Service/{name}", "selector does not match the serve pods")
            for p in s["spec"].get("ports", []):
                t = p.get("targetPort")
                if (ports.get(t) if isinstance(t, str) else t) != (int(port) if port else None):
                    err(f"{f}: Service/{name}", f"targetPort {t} is not the serve port {port}")
        token = flag(args, "--token")
        m = re.fullmatch(r"\$\((\w+)\)", token or "")
        ref = None
        if m:
            env = {e["name"]: e for e in c.get("env", [])}
            ref = ((env.get(m.group(1)) or {}).get("valueFrom") or {}).get("secretKeyRef")
        if not ref:
            err(cw, "--token does not come from a secretKeyRef")
        elif ref.get("name") not in secrets:
            err(cw, f"token Secret '{ref.get('name')}' not defined here")
        else:
            s = secrets[ref["name"]]
            if ref.get("key") not in {**s.get("data", {}), **s.get("stringData", {})}:
                err(cw, f"Secret {ref['name']} has no key {ref.get('key')}")

    if dockerfile:
        m = re.search(r"useradd[^\n]*--uid[ =](\d+)", open(dockerfile).read())
        if not m:
            err(dockerfile, "useradd without --uid: the pods' runAsUser cannot match the image's user")
        elif users != {int(m.group(1))}:
            err(dockerfile, f"image user id {m.group(1)}, pods run as {sorted(users)}")


# Mistakes the check must catch: (file, text, replacement, expected message fragment).
MISTAKES = [
    ("batch-job.yaml", "completions: 4", "completions: 3", "--shard-count 4 != completions 3"),
    ("build-shards-job.yaml", "completionMode: Indexed", "completionMode: NonIndexed", "completionMode: Indexed"),
    ("build-shards-job.yaml", "/data/parts/part-$(JOB_COMPLETION_INDEX).mgpart", "/data/parts/part.mgpart",
     "same file for every index"),
    ("build-merge-job.yaml", "--merge, /data/parts,", "--merge, /data/part,", "is not the folder the shards write"),
    ("batch-job.yaml", "/data/graphs/clips.graph", "/data/graphs/other.graph", "is not the merge's --out"),
    ("batch-job.yaml", "--out, /data/batch", "--output, /data/batch", "has no flag --output"),
    ("build-shards-job.yaml", "image: mograph:latest", "image: mograph:old", "one image"),
    ("serve.yaml", "claimName: mograph-store", "claimName: mograph-stor", "not a PVC defined here"),
    ("serve.yaml", "httpGet: {path: /healthz, port: http}\n            periodSeconds: 5",
     "httpGet: {path: /health, port: http}\n            periodSeconds: 5", "readinessProbe path /health"),
    ("serve.yaml", "--port, \"8080\"", "--port, \"9090\"", "--port 9090 is not a containerPort"),
    ("serve.yaml", "targetPort: http", "targetPort: 8081", "targetPort 8081"),
    ("serve.yaml", "secretKeyRef: {name: mograph-token, key: token}", "secretKeyRef: {name: mograph-token, key: tok}",
     "has no key tok"),
    ("serve.yaml", "- {name: store, mountPath: /store}", "- {name: stor, mountPath: /store}", "has no volume"),
    ("batch-job.yaml", "mountPath: /data}", "mountPath: /mnt}", "is on no mounted volume"),
]


def self_test(k8s_dir, exe, dockerfile):
    """Each mistake, applied to a copy of the manifests, must be reported."""
    import shutil
    import tempfile
    global errors
    failures = []
    for f, old, new, fragment in MISTAKES:
        with tempfile.TemporaryDirectory() as tmp:
            for p in glob.glob(os.path.join(k8s_dir, "*.yaml")):
                shutil.copy(p, tmp)
            text = open(os.path.join(tmp, f)).read()
            if old not in text:
                failures.append(f"{f}: '{old}' not found (update MISTAKES)")
                continue
            open(os.path.join(tmp, f), "w").write(text.replace(old, new, 1))
            errors = []
            sys.argv = [sys.argv[0], tmp, exe] + ([dockerfile] if dockerfile else [])
            main()
            if not any(fragment in e for e in errors):
                failures.append(f"{f}: '{old}' -> '{new}' not caught (expected '{fragment}', got {errors})")
    errors = failures
    print(f"check_k8s --self-test: {len(MISTAKES)} mistakes tried")


if __name__ == "__main__":
    if "--self-test" in sys.argv:
        sys.argv.remove("--self-test")
        self_test(*sys.argv[1:3], sys.argv[3] if len(sys.argv) > 3 else None)
    else:
        main()
    for e in errors:
        print(e)
    print(f"check_k8s: {'FAILED, ' + str(len(errors)) + ' problems' if errors else 'OK'}")
    sys.exit(1 if errors else 0)
