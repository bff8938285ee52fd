#!/usr/bin/env bash
# The Slurm executor for real (CTest: sweep_slurm): starts a single-node cluster of its own
# (slurm_cluster.sh), runs a 12-task sweep through `tumble sweep --executor slurm`, and checks
# that summary.csv is the local executor's (but for wall_seconds); then the same with --no-wait
# and --collect. Stops the daemons it started and removes its files.
# Usage: slurm_sweep_test.sh TUMBLE SCENES WORK
set -euo pipefail
tumble=$1
scenes=$2
work=$3
here=$(cd "$(dirname "$0")" && pwd)
if [ "$(id -u)" -ne 0 ]; then
  echo "sweep_slurm: needs root (slurmd and munged are started by the test); skipped" >&2
  exit 77
fi
cleanup() {
  "$here/slurm_cluster.sh" stop "$work/cluster" || true
  [ "${keep:-0}" = 1 ] || rm -rf "$work"
}
trap cleanup EXIT
rm -rf "$work"
mkdir -p "$work"
start=$(date +%s.%N)
eval "$("$here/slurm_cluster.sh" start "$work/cluster")"
export SLURM_CONF
cat > "$work/spec.json" <<SPEC
{"scene": "$scenes/incline_block.json",
 "grid": {"materials.block.friction": [0.2, 0.3, 0.4, 0.49, 0.51, 0.6],
          "time_step": [0.01, 0.005]},
 "run": {"duration": 0.5}}
SPEC
# Summary without its wall_seconds column, which differs from run to run.
strip_wall() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "wall_seconds") w = i }
           { out = ""; for (i = 1; i <= NF; i++) if (i != w) out = out (out == "" ? "" : ",") $i; print out }' "$1"
}
fail() { keep=1; echo "sweep_slurm: $*" >&2; exit 1; }

"$tumble" sweep "$work/spec.json" -o "$work/local" --jobs 2
t0=$(date +%s.%N)
"$tumble" sweep "$work/spec.json" -o "$work/slurm" --executor slurm --jobs 4
t1=$(date +%s.%N)
[ "$(wc -l < "$work/slurm/summary.csv")" -eq 13 ] || fail "expected 12 tasks in summary.csv"
grep -q ",completed," "$work/slurm/summary.csv" || fail "no completed task"
if grep -v "^task" "$work/slurm/summary.csv" | grep -vq ",completed,"; then
  fail "a task did not complete: $(cat "$work/slurm/summary.csv")"
fi
diff <(strip_wall "$work/local/summary.csv") <(strip_wall "$work/slurm/summary.csv") ||
  fail "the Slurm executor's summary differs from the local one's"
ls "$work/slurm/slurm/"*_0.out > /dev/null || fail "no Slurm log for task 0"

# --no-wait, then --collect once the array has left the queue.
job=$("$tumble" sweep "$work/spec.json" -o "$work/nowait" --executor slurm --no-wait)
[[ "$job" =~ ^[0-9]+$ ]] || fail "--no-wait printed '$job', not a job id"
# Wait for the job to leave the queue (seconds on an idle machine; a loaded one, or another sweep
# on the same cluster, can take minutes: waiting 60 s once collected a job still running).
deadline=$((SECONDS + 200))
while [ -n "$(squeue -h -j "$job" 2>/dev/null)" ]; do
  [ "$SECONDS" -lt "$deadline" ] || fail "job $job was still queued or running after 200 s"
  sleep 0.2
done
"$tumble" sweep --collect "$work/nowait"
diff <(strip_wall "$work/local/summary.csv") <(strip_wall "$work/nowait/summary.csv") ||
  fail "--collect's summary differs from the local one's"
# A task that fails (one Newton iteration cannot converge; on_failure "stop") is listed with its
# Slurm log, and the sweep exits 3.
cat > "$work/failing.json" <<SPEC
{"scene": "$scenes/incline_block.json", "grid": {"solver.max_iterations": [50, 1]},
 "run": {"steps": 5}}
SPEC
set +e
"$tumble" sweep "$work/failing.json" -o "$work/failing" --executor slurm 2> "$work/failing.err"
code=$?
set -e
[ "$code" -eq 3 ] || fail "a failed task gave exit code $code, not 3: $(cat "$work/failing.err")"
job=$(cat "$work/failing/slurm/job_id")
grep -q "task 1 .*: failed (log: $work/failing/slurm/${job}_1.out)" "$work/failing.err" ||
  fail "the failed task is not listed with its log: $(cat "$work/failing.err")"
[ -s "$work/failing/slurm/${job}_1.out" ] || fail "no Slurm log for the failed task"
grep -q "did not converge" "$work/failing/slurm/${job}_1.out" || fail "the log lacks the failure"
end=$(date +%s.%N)
printf 'sweep_slurm: 12 tasks through Slurm in %.1f s (submission to summary.csv); whole test %.1f s\n' \
  "$(echo "$t1 - $t0" | bc)" "$(echo "$end - $start" | bc)"
