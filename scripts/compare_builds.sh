#!/usr/bin/env bash
# Runs one fixed set of dnnctl commands with two builds and compares what they write, byte for
# byte, but for the wall-clock rows (the controller-step timing table and fields) and the
# manifest's command line (it names the binary):
#   bash scripts/compare_builds.sh OLD_BINARY NEW_BINARY WORKDIR
# e.g. a worktree of the old commit built with `cargo build --release`, against this one.
# Exit status 0 when the outputs are the same. Takes about a minute per build (after the builds).
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: $0 OLD_BINARY NEW_BINARY WORKDIR" >&2; exit 2; }
run_set() {
  local B O N=0
  B=$(readlink -f "$1"); O=$2
  mkdir -p "$O"; cd "$O"
  run() { N=$((N + 1)); "$B" --quiet "$@" > "out.$N.txt" 2> "err.$N.txt" || echo "exit $? : $*" >> failures.txt; }
  run fly --trajectory circle --plane xy --radius 1 --speed 1 --duration 40 --seed 1 -o logs/circle_xy.mcap
  run fly --trajectory eight --plane xz --size 1 --speed 1 --duration 30 -o eight_xz.csv
  run fly --training-set -o logs/
  run ingest logs/ -o dataset.parquet --samples-per-axis 30000 --json
  run ingest eight_xz.csv -o eight.parquet --samples-per-axis 2000 --json
  run pretrain --dataset dataset.parquet -o dnn0.json --max-iters 60 --json
  run pretrain --dataset dataset.parquet -o dnn0-lbfgs.json --optimizer lbfgs --max-iters 40 --seed 1
  run pretrain --dataset dataset.parquet -o dnn0-s2.json --max-iters 40 --seed 2
  run identify logs/train_eight_xy.mcap logs/train_circle_xz.mcap -o mine.toml --validate --json
  run evaluate --model dnn0.json --reports reports --name ev --trajectory circle --speed 1 --duration 20 --repetitions 1 --json
  run evaluate --model dnn0.json --reports reports --name ff --learner ff --trajectory square --duration 20 --repetitions 1
  run evaluate --model dnn0.json --reports reports --name shadow --log logs/circle_xy.mcap --open-loop --json
  run evaluate --model dnn0.json --reports reports --name mine --vehicle mine.toml --pid-from mine.toml --duration 15 --repetitions 1
  run seeds --models dnn0.json dnn0-s2.json --reports reports --name seeds --duration 15 --repetitions 1
  # The wall-clock rows: the step-time fields of report.json and the step-time table of report.md.
  find . \( -name '*.json' -o -name '*.txt' \) -exec sed -i -E '/"(mean|p99|max)_us"|"command_line"|"compute|"seconds"/d' {} +
  find . \( -name '*.json' -o -name '*.txt' \) -exec sed -i -E '/target\/release\/dnnctl|\/dnnctl",?$/d' {} +
  # The step-time table: the rows under its header `| Controller | steps | mean | p99 | max |`.
  for f in $(find . -name '*.md'); do
    awk '/^\| Controller \| steps \| mean \| p99 \| max \|$/ { t = 1; print; next }
         t && /^\|/ { next } { t = 0 } !/compute/' "$f" > "$f.tmp" && mv "$f.tmp" "$f"
  done
}
W=$(readlink -f "$3"); rm -rf "$W/old" "$W/new"
(run_set "$1" "$W/old")
(run_set "$2" "$W/new")
if diff -r "$W/old" "$W/new" > "$W/diff.txt"; then
  echo "the same: $(find "$W/new" -type f | wc -l) files ($W/old, $W/new)"
else
  echo "different: see $W/diff.txt"; exit 1
fi
