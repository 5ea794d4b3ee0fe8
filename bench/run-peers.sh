#!/usr/bin/env bash
# Runs each benchmark pair of docs/benchmarks.md side by side: dnnctl's side and the Python
# peer's side (bench/peers/) alternately, N times (default 3), then prints a table of the
# times and the ratios. The commands are exactly those of docs/benchmarks.md.
#
#   bash bench/run-peers.sh                      # every pair, 3 alternations
#   bash bench/run-peers.sh -n 4 pretrain online # some pairs, 4 alternations
#
# Pairs: pretrain (300 BFGS iterations, dnnctl's default 100 random-search iterations
# against the peer's 10 candidates), pretrain-matched (dnnctl at 10 random-search
# iterations), pretrain-1core (one thread each), online (one online control step),
# decode (decoding a 600,000-message ROS 2 MCAP, in process), ingest-cli (the same file
# through `dnnctl ingest`, end to end, against the peer's decoding alone).
#
# Environment: DNNCTL (default target/release/dnnctl; built with `cargo build --release`
# if missing), PYTHON (default .venv/bin/python, set up by scripts/test.sh; needs numpy,
# scipy, polars, mcap, mcap-ros2-support), DATASET (default data/dataset.parquet; made with
# `dnnctl fly --training-set` and `dnnctl ingest` when missing), WORK (scratch directory,
# default a new temporary one). The online and decode pairs run `cargo bench`, which
# compiles the benches the first time.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

N=3
if [ "${1:-}" = "-n" ]; then N=$2; shift 2; fi
PAIRS=("$@")
[ ${#PAIRS[@]} -gt 0 ] || PAIRS=(pretrain pretrain-matched pretrain-1core online decode ingest-cli)

B=${DNNCTL:-target/release/dnnctl}
PY=${PYTHON:-.venv/bin/python}
WORK=${WORK:-$(mktemp -d)}
mkdir -p "$WORK"
DATASET=${DATASET:-data/dataset.parquet}
MCAP=$WORK/peer.mcap
RESULTS=$WORK/results.tsv
: > "$RESULTS"
echo "== scratch: $WORK"

if [ ! -x "$B" ]; then echo "== cargo build --release"; cargo build --release; fi
if [ ! -x "$PY" ]; then echo "no Python at $PY (run scripts/test.sh once, or set PYTHON)" >&2; exit 1; fi

need_dataset() {
  if [ ! -f "$DATASET" ]; then
    DATASET=$WORK/dataset.parquet
    echo "== dataset: $B fly --training-set -o $WORK/logs/ && $B ingest $WORK/logs/ -o $DATASET"
    "$B" --quiet fly --training-set -o "$WORK/logs/"
    "$B" --quiet ingest "$WORK/logs/" -o "$DATASET"
  fi
}
need_mcap() {
  if [ ! -f "$MCAP" ]; then
    echo "== $PY bench/peers/write_ros2.py $MCAP 200000"
    "$PY" bench/peers/write_ros2.py "$MCAP" 200000
  fi
}

# record PAIR RUN SIDE WHAT SECONDS [NOTE]
record() { printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$@" >> "$RESULTS"; }

# Seconds from criterion's "time: [lo est hi]" line for BENCH in a cargo bench log.
criterion_seconds() {
  "$PY" - "$1" "$2" <<'PYEOF'
import re, sys
text, name = open(sys.argv[1]).read(), sys.argv[2]
i = text.find(name)
m = re.search(r"time:\s+\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", text[i:]) if i >= 0 else None
if not m:
    sys.exit(f"no criterion estimate for {name} in {sys.argv[1]}")
scale = {"ps": 1e-12, "ns": 1e-9, "us": 1e-6, "µs": 1e-6, "ms": 1e-3, "s": 1.0}[m.group(2)]
print(float(m.group(1)) * scale)
PYEOF
}

# dnnctl pretrain --json -> per-axis "axis seconds nse" lines
dnnctl_axes() {
  "$PY" -c 'import json,sys; d=json.load(open(sys.argv[1]))
for a in d["axes"]: print(a["axis"], a["seconds"], a["train_nse"])' "$1"
}
peer_axes() {
  "$PY" -c 'import json,sys; d=json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
for k,v in d["axes"].items(): print(k, v["seconds"], v["nse"])' "$1"
}

pretrain_pair() { # PAIR RUN "dnnctl extra args" "peer env"
  local pair=$1 run=$2 extra=$3 penv=$4 out=$WORK/$1-$2
  local cmd="$B --quiet pretrain --dataset $DATASET -o $out-model.json --max-iters 300 --jobs 1 --scaling mean-std --validation-fraction 0 $extra --json"
  echo "[$pair $run/$N] dnnctl: $cmd"
  $cmd > "$out-dnnctl.json"
  while read -r axis s nse; do record "$pair" "$run" dnnctl "$axis" "$s" "NSE $nse"; done < <(dnnctl_axes "$out-dnnctl.json")
  local pcmd="$PY bench/peers/pretrain_scipy.py $DATASET --maxiter 300"
  echo "[$pair $run/$N] peer:   $penv $pcmd"
  env $penv $pcmd > "$out-peer.txt"
  while read -r axis s nse; do record "$pair" "$run" peer "$axis" "$s" "NSE $nse"; done < <(peer_axes "$out-peer.txt")
}

for pair in "${PAIRS[@]}"; do
  for run in $(seq 1 "$N"); do
    case $pair in
      pretrain) need_dataset; pretrain_pair "$pair" "$run" "" "" ;;
      pretrain-matched) need_dataset; pretrain_pair "$pair" "$run" "--random-search-iters 10" "" ;;
      pretrain-1core) need_dataset; pretrain_pair "$pair" "$run" "--threads 1" "OPENBLAS_NUM_THREADS=1" ;;
      online)
        echo "[$pair $run/$N] dnnctl: cargo bench -p dnnctl-online --bench online_step -- gradient_1"
        cargo bench -p dnnctl-online --bench online_step -- gradient_1 > "$WORK/online-$run.log" 2>&1
        record "$pair" "$run" dnnctl step "$(criterion_seconds "$WORK/online-$run.log" online_step_3_axes/gradient_1)" "criterion estimate"
        echo "[$pair $run/$N] peer:   $PY bench/peers/online_step_numpy.py"
        "$PY" bench/peers/online_step_numpy.py > "$WORK/online-peer-$run.txt"
        record "$pair" "$run" peer step "$("$PY" -c 'import json,sys; print(json.loads(open(sys.argv[1]).read().splitlines()[-1])["median_us"]*1e-6)' "$WORK/online-peer-$run.txt")" "median"
        ;;
      decode)
        need_mcap
        echo "[$pair $run/$N] dnnctl: DNNCTL_BENCH_MCAP=$MCAP cargo bench -p dnnctl-ingest --bench ingest -- decode_mcap/given_file"
        DNNCTL_BENCH_MCAP=$MCAP cargo bench -p dnnctl-ingest --bench ingest -- decode_mcap/given_file > "$WORK/decode-$run.log" 2>&1
        record "$pair" "$run" dnnctl file "$(criterion_seconds "$WORK/decode-$run.log" decode_mcap/given_file)" "criterion estimate, 600000 messages"
        echo "[$pair $run/$N] peer:   $PY bench/peers/decode_mcap.py $MCAP"
        "$PY" bench/peers/decode_mcap.py "$MCAP" > "$WORK/decode-peer-$run.txt"
        record "$pair" "$run" peer file "$("$PY" -c 'import json,sys; print(json.loads(open(sys.argv[1]).read().splitlines()[-1])["seconds"])' "$WORK/decode-peer-$run.txt")" "decoding only"
        ;;
      ingest-cli)
        need_mcap
        echo "[$pair $run/$N] dnnctl: $B --quiet ingest $MCAP -o $WORK/peer-ds.parquet"
        t0=$(date +%s.%N); "$B" --quiet ingest "$MCAP" -o "$WORK/peer-ds.parquet"; t1=$(date +%s.%N)
        record "$pair" "$run" dnnctl file "$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')" "wall, decode + resample + write the dataset"
        echo "[$pair $run/$N] peer:   $PY bench/peers/decode_mcap.py $MCAP"
        "$PY" bench/peers/decode_mcap.py "$MCAP" > "$WORK/ingest-peer-$run.txt"
        record "$pair" "$run" peer file "$("$PY" -c 'import json,sys; print(json.loads(open(sys.argv[1]).read().splitlines()[-1])["seconds"])' "$WORK/ingest-peer-$run.txt")" "decoding only"
        ;;
      *) echo "unknown pair $pair (pretrain, pretrain-matched, pretrain-1core, online, decode, ingest-cli)" >&2; exit 2 ;;
    esac
  done
done

"$PY" - "$RESULTS" <<'PYEOF'
import sys, statistics
from collections import defaultdict
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
cell = {}
order = []
for pair, run, side, what, sec, note in rows:
    cell[(pair, run, what, side)] = (float(sec), note)
    if (pair, what) not in order:
        order.append((pair, what))
def fmt(s):
    return f"{s * 1e6:.2f} us" if s < 1e-3 else (f"{s * 1e3:.1f} ms" if s < 1 else f"{s:.2f} s")
print()
print("| pair | what | run | dnnctl | peer | peer / dnnctl | dnnctl note | peer note |")
print("|---|---|---|---|---|---|---|---|")
ratios = defaultdict(list)
runs = sorted({r[1] for r in rows}, key=int)
for pair, what in order:
    for run in runs:
        d, p = cell.get((pair, run, what, "dnnctl")), cell.get((pair, run, what, "peer"))
        if not d or not p:
            continue
        ratio = p[0] / d[0]
        ratios[(pair, what)].append(ratio)
        print(f"| {pair} | {what} | {run} | {fmt(d[0])} | {fmt(p[0])} | {ratio:.1f}x | {d[1]} | {p[1]} |")
print()
print("| pair | what | ratios (peer / dnnctl) | median |")
print("|---|---|---|---|")
for (pair, what), rs in ratios.items():
    print(f"| {pair} | {what} | {min(rs):.1f}-{max(rs):.1f}x | {statistics.median(rs):.1f}x |")
PYEOF
