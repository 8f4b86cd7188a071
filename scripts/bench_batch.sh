#!/usr/bin/env bash
# The batch figures of BENCHMARKS.md ("Batch runs"): the 12 Table I objects with their Table I
# tasks (75 jobs) run twice in a temporary folder, as 2 local shards side by side (1 QD thread
# each) and as a 2-task Slurm job array with its merge job (--cpus 1, on the cluster that
# SLURM_CONF names, e.g. scripts/slurm_local.sh's); prints both wall times, the job times from the
# status records, and whether the two indexes are byte-identical.
#
#   bash scripts/bench_batch.sh [EVALS] [PROFILE]   (defaults: 3000, debug; PROFILE release
#                                                    needs cargo build --release -p tagrasp)
set -euo pipefail
cd "$(dirname "$0")/.."
evals=${1:-3000}
profile=${2:-debug}
bin=$(realpath "${CARGO_TARGET_DIR:-target}/$profile/tagrasp")
[ -x "$bin" ] || { echo "bench_batch: no $bin: build it first (cargo build -p tagrasp)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export RUST_LOG=warn

python3 - "$work/objects.json" <<'EOF'
import json, sys
names = [o["name"] for o in json.load(open("assets/objects.json"))["objects"]]
json.dump({"objects": [{"name": n} for n in names]}, open(sys.argv[1], "w"))
EOF

stats() {
    python3 - "$1" <<'EOF'
import glob, json, sys
records = [json.load(open(p)) for p in glob.glob(sys.argv[1] + "/status/*/*.json")]
qd = [r["elapsed_s"] for r in records if r["job"].endswith("/qd")]
tasks = [r["elapsed_s"] for r in records if not r["job"].endswith("/qd")]
total = sum(qd) + sum(tasks)
print(f"  QD jobs {len(qd)}: mean {sum(qd)/len(qd):.1f} s ({min(qd):.1f}-{max(qd):.1f})")
print(f"  task jobs {len(tasks)}: mean {sum(tasks)/len(tasks):.2f} s ({min(tasks):.2f}-{max(tasks):.2f})")
print(f"  job time {total:.1f} s: {len(records)/total*3600:.0f} jobs, {len(qd)/total*3600:.0f} objects with their tasks per core-hour")
EOF
}

now() { date +%s.%N; }

"$bin" batch plan --objects "$work/objects.json" --evals "$evals" --out "$work/local" >/dev/null
t0=$(now)
"$bin" batch run "$work/local" --shard 0/2 --threads 1 2>"$work/shard0.log" &
"$bin" batch run "$work/local" --shard 1/2 --threads 1 2>"$work/shard1.log"
wait
"$bin" batch merge "$work/local" >/dev/null
t1=$(now)
echo "local, 2 shards side by side: $(echo "$t1 - $t0" | bc) s"
stats "$work/local"

if ! command -v sbatch >/dev/null; then
    echo "bench_batch: no sbatch: the Slurm path is not measured" >&2
    exit 0
fi
"$bin" batch plan --objects "$work/objects.json" --evals "$evals" --out "$work/slurm" >/dev/null
"$bin" batch slurm "$work/slurm" --shards 2 --cpus 1 >/dev/null 2>&1
t0=$(now)
ids=$(bash "$work/slurm/slurm/submit.sh")
shards=${ids#shards }
shards=${shards%%,*}
merge=${ids##* }
while [ -n "$(squeue --noheader -j "$shards,$merge" 2>/dev/null)" ]; do sleep 0.2; done
t1=$(now)
echo "Slurm, 2-task array and its merge job: $(echo "$t1 - $t0" | bc) s"
stats "$work/slurm"
if cmp -s "$work/local/index.jsonl" "$work/slurm/index.jsonl"; then
    echo "the two indexes are byte-identical"
else
    echo "the two indexes differ" >&2
    exit 1
fi
