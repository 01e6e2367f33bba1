#!/usr/bin/env bash
# End-to-end check of deploy/slurm/ on a one-node Slurm cluster started here:
#   1. one machine: `mograph build` of the clips and `mograph batch` of a jobs file;
#   2. Slurm: deploy/slurm/submit-build.sh (an array of shard builds + a dependent
#      merge) and deploy/slurm/batch.sbatch (an array over the same jobs file);
#   3. the merged graph equals the one-machine graph (every section byte for byte
#      except the build report's timings) and every batch output equals the
#      one-machine output (BVH bytes; reports except the search's seconds).
#
#   sudo bash scripts/slurm-check.sh [--bvh DIR] [--shards N] [--build-dir DIR]
#
# Defaults: --bvh $MOGRAPH_DATA/cmu (../shared/data/bvh/cmu), --shards 2, the binary
# from build/tools/mograph. Needs root (slurmctld and slurmd run as root, munged as
# user munge) and installs slurm-wlm and munge with apt-get when missing. Everything
# else lives in a temp dir that is removed at the end; only the daemons this script
# started are stopped (by pid). Not part of CI (docs/graph.md records its run time).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bvh="${MOGRAPH_DATA:-$here/../shared/data/bvh}/cmu"
shards=2
build_dir="$here/build"
while [ "$#" -gt 0 ]; do
  case "$1" in
    --bvh) bvh="$2"; shift 2;;
    --shards) shards="$2"; shift 2;;
    --build-dir) build_dir="$2"; shift 2;;
    *) echo "slurm-check: unknown argument '$1'" >&2; exit 2;;
  esac
done
mograph="$build_dir/tools/mograph"
[ -x "$mograph" ] || { echo "slurm-check: $mograph not built (ninja -C $build_dir mograph)" >&2; exit 1; }
[ -d "$bvh" ] || { echo "slurm-check: no clips at $bvh (set MOGRAPH_DATA or --bvh)" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || { echo "slurm-check: must run as root (slurmctld, slurmd)" >&2; exit 1; }
start_s=$(date +%s.%N)

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge
fi

tmp="$(mktemp -d /tmp/slurm-check.XXXXXX)"
chmod 755 "$tmp"
started_pids=()
cleanup() {
  for pid in "${started_pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${started_pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  done
  rm -rf "$tmp"
}
trap cleanup EXIT
log() { echo "slurm-check: $*" >&2; }

# --- munge: reuse a running munged, else start one on a 1024-byte key -----------
if munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
  log "munged already running; using it"
else
  key=/etc/munge/munge.key
  if [ ! -s "$key" ] || [ "$(stat -c %s "$key")" -lt 1024 ]; then
    install -d -o munge -g munge -m 700 /etc/munge
    dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
  fi
  chown munge:munge "$key"
  chmod 400 "$key"
  install -d -o munge -g munge -m 755 /run/munge
  install -d -o munge -g munge -m 700 /var/lib/munge /var/log/munge
  install -d -o munge -g munge -m 755 "$tmp/munge"
  runuser -u munge -- munged --pid-file="$tmp/munge/munged.pid" --force
  for _ in $(seq 50); do [ -s "$tmp/munge/munged.pid" ] && break; sleep 0.1; done
  [ -s "$tmp/munge/munged.pid" ] || { log "munged did not start (see /var/log/munge/munged.log)"; exit 1; }
  started_pids+=("$(cat "$tmp/munge/munged.pid")")
  munge -n </dev/null | unmunge >/dev/null || { log "munged does not answer"; exit 1; }
fi

# --- slurm: one node, this host, 2 CPUs; state and spool in the temp dir ----------
host="$(hostname -s)"
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/work"
chmod 777 "$tmp/work"
export SLURM_CONF="$tmp/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=mographcheck
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
SlurmdTimeout=60
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=check Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" >"$tmp/slurmctld.out" 2>&1 &
started_pids+=("$!")
slurmd -D -f "$SLURM_CONF" >"$tmp/slurmd.out" 2>&1 &
started_pids+=("$!")
for _ in $(seq 100); do
  sinfo -h -o %t 2>/dev/null | grep -Eq '^(idle|mix|alloc)' && break
  sleep 0.2
done
if ! sinfo -h -o %t 2>/dev/null | grep -Eq '^(idle|mix|alloc)'; then
  log "the node did not come up; slurmctld / slurmd logs:"
  tail -n 20 "$tmp/slurmctld.log" "$tmp/slurmd.log" "$tmp/slurmctld.out" "$tmp/slurmd.out" >&2 || true
  exit 1
fi
log "cluster up: $(sinfo -h -o '%P %D %t %c')"
cluster_s=$(date +%s.%N)

# --- the jobs file: paths in the clips' own units, scaled by the graph's body length -
export MOGRAPH="$mograph"
work="$tmp/work"
t0=$(date +%s.%N)
"$mograph" build --bvh "$bvh" --out "$work/ref.graph" --json >"$work/ref-build.json" 2>"$work/ref-build.log"
t_build=$(python3 -c "import time; print(f'{time.time() - $t0:.1f}')")
python3 - "$work/ref-build.json" "$work/jobs.jsonl" <<'EOF'
import json, math, sys
bl = json.load(open(sys.argv[1]))["body_length"]
with open(sys.argv[2], "w") as f:
    for i in range(8):
        a = 0.8 * i
        x, z = 4 * bl * math.cos(a), 4 * bl * math.sin(a)
        f.write(json.dumps({"id": f"walk{i}", "path": [[0, 0], [x, z], [x + 2 * bl, z + 2 * bl]],
                            "seed": i, "deadline_ms": 600000}) + "\n")
EOF
t0=$(date +%s.%N)
"$mograph" batch --graph "$work/ref.graph" --jobs "$work/jobs.jsonl" --out "$work/ref-batch" >/dev/null 2>"$work/ref-batch.log"
t_batch=$(python3 -c "import time; print(f'{time.time() - $t0:.1f}')")
log "one machine: build ${t_build} s, batch ${t_batch} s"

# --- on Slurm: sharded build (array + afterok merge) and the batch array ------------
cd "$work"
t0=$(date +%s.%N)
read -r array merge < <("$here/deploy/slurm/submit-build.sh" "$shards" "$work/parts" "$work/slurm.graph" "$bvh")
batch=$(sbatch --parsable --array="0-$((shards - 1))" --dependency="afterok:$merge" \
          "$here/deploy/slurm/batch.sbatch" "$work/slurm.graph" "$work/jobs.jsonl" "$work/slurm-batch")
batch="${batch%%;*}"
log "submitted: build array $array, merge $merge, batch array $batch"
for _ in $(seq 3000); do
  [ -z "$(squeue -h -j "$array,$merge,$batch" 2>/dev/null)" ] && break
  sleep 0.5
done
t_slurm=$(python3 -c "import time; print(f'{time.time() - $t0:.1f}')")
states=""
for j in "$array" "$merge" "$batch"; do
  states+="$(scontrol -o show job "$j" 2>/dev/null | tr ' ' '\n' | grep -E '^(JobId|ArrayTaskId|JobName|JobState|ExitCode)=' |
             paste -sd' ' | sed 's/ JobId=/\nJobId=/g' || true)"$'\n'
done
for f in "$work"/mograph-*.out; do
  if grep -q "error" "$f"; then log "$(basename "$f"): $(grep error "$f" | head -3)"; fi
done
if echo "$states" | grep -q 'JobState=' && echo "$states" | grep 'JobState=' | grep -vq 'JobState=COMPLETED'; then
  log "a Slurm job did not complete:"; echo "$states" | grep -v 'JobState=COMPLETED' >&2; exit 1
fi
[ -s "$work/slurm.graph" ] || { log "the merge wrote no graph"; tail -n 30 "$tmp/slurmctld.log" >&2; exit 1; }

# --- compare ------------------------------------------------------------------------
python3 - "$work" "$mograph" <<'EOF'
import json, os, struct, subprocess, sys
work, mograph = sys.argv[1], sys.argv[2]

def sections(path):
    b = open(path, "rb").read()
    assert b[:8] == b"MOGRAPH\0", path
    out, pos = {}, struct.unpack_from("<I", b, 12)[0]
    while pos < len(b):
        tag, size = struct.unpack_from("<4sQ", b, pos)
        out[tag.decode()] = b[pos + 12:pos + 12 + size]
        pos += 12 + size
    return out

def info(path):
    j = json.loads(subprocess.run([mograph, "info", path, "--json"], check=True, capture_output=True).stdout)
    for k in ("file", "stages", "total_seconds"):
        j.pop(k, None)
    return j

bad = []
ref, got = sections(f"{work}/ref.graph"), sections(f"{work}/slurm.graph")
for tag in sorted(set(ref) | set(got)):
    if tag != "STAT" and ref.get(tag) != got.get(tag):
        bad.append(f"graph section {tag} differs")
if info(f"{work}/ref.graph") != info(f"{work}/slurm.graph"):
    bad.append("graph stats differ (info --json without timings)")

names = sorted(n for n in os.listdir(f"{work}/ref-batch") if n.endswith((".bvh", ".json")))
for n in names:
    a, b = f"{work}/ref-batch/{n}", f"{work}/slurm-batch/{n}"
    if not os.path.exists(b):
        bad.append(f"{n}: missing from the Slurm run")
    elif n.endswith(".bvh"):
        if open(a, "rb").read() != open(b, "rb").read():
            bad.append(f"{n}: BVH differs")
    else:
        ja, jb = json.load(open(a)), json.load(open(b))
        for j in (ja, jb):
            j["search"].pop("seconds", None)
            j["job"].pop("graph_fnv1a64", None)  # the graphs' STAT timings differ
        if ja != jb:
            bad.append(f"{n}: report differs")
logs = [l for f in os.listdir(f"{work}/slurm-batch") if f.startswith("log.") for l in open(f"{work}/slurm-batch/{f}")]
summaries = [json.loads(l) for l in logs if '"event":"summary"' in l]
ok = sum(s["ok"] for s in summaries)
print(f"slurm-check: {len(names) // 2} batch jobs, {ok} ok on Slurm in {len(summaries)} array tasks; "
      f"graph sections {', '.join(sorted(ref))} compared")
if bad:
    print("slurm-check: FAILED:\n  " + "\n  ".join(bad))
    sys.exit(1)
EOF
end_s=$(date +%s.%N)
python3 - <<EOF
print(f"slurm-check: OK: merged graph == one-machine graph, Slurm batch == one-machine batch; "
      f"cluster start {$cluster_s - $start_s:.1f} s, one machine {$t_build} s build + {$t_batch} s batch, "
      f"Slurm (build array + merge + batch array) {$t_slurm} s, total {$end_s - $start_s:.1f} s")
EOF
echo -n "$states" | sed 's/^/slurm-check: /' >&2
