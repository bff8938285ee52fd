#!/usr/bin/env python3
"""Same-state A/B of two Tumble builds on chaotic scenes (docs/performance.md, "stop 45").

A generated pile is chaotic: any change to the solver moves its trajectory, so whole-run totals
of two builds differ by 10-25 % per scene whatever the change. This runs a reference build to
checkpoints every K steps (`tumble run --checkpoint-every`, `tumble resume`), then lets each build
take W steps from every checkpoint (`tumble resume`), so both are measured from the same states.

  same_state_ab.py make REF_TUMBLE SCENE...        checkpoints under --work (default /tmp/same_state)
  same_state_ab.py eval TUMBLE TAG SCENE...        Newton iterations, median per step, steps not
                                                   converged and at contact.max_solves, step seconds
Options (before the verb): --every K (10), --last N (50), --window W (5), --work DIR.
Scene paths are taken relative to the working directory, as `tumble resume` needs.
"""
import argparse
import concurrent.futures
import csv
import json
import os
import shutil
import statistics
import subprocess
import sys

ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")


def key(scene):
    return os.path.splitext(scene.replace("/", "_"))[0]


def run(args):
    result = subprocess.run(args + ["--threads", "1"], env=ENV, capture_output=True, text=True)
    if result.returncode not in (0, 3):  # 3: a step did not converge under on_failure "stop"
        sys.exit(f"{' '.join(args)}: exit {result.returncode}: {result.stderr.strip()}")


def make(opts, scene):
    base = os.path.join(opts.work, key(scene))
    shutil.rmtree(base + "_run", ignore_errors=True)
    run([opts.tumble, "run", scene, "-o", base + "_run", "--steps", str(opts.every),
         "--checkpoint-every", str(opts.every)])
    for k in range(opts.every, opts.last + 1, opts.every):
        if k > opts.every:
            run([opts.tumble, "resume", base + "_run", "--steps", str(k)])
        shutil.rmtree(f"{base}_{k}", ignore_errors=True)
        shutil.copytree(base + "_run", f"{base}_{k}")


def evaluate(opts, scene, k):
    source = os.path.join(opts.work, f"{key(scene)}_{k}")
    target = os.path.join(opts.work, f"eval_{opts.tag}_{key(scene)}_{k}")
    shutil.rmtree(target, ignore_errors=True)
    shutil.copytree(source, target)
    run([opts.tumble, "resume", target, "--steps", str(k + opts.window)])
    rows = list(csv.DictReader(open(os.path.join(target, "energy.csv"))))[-opts.window:]
    after = json.load(open(os.path.join(target, "run.json")))["totals"]
    before = json.load(open(os.path.join(source, "run.json")))["totals"]
    shutil.rmtree(target, ignore_errors=True)
    return {
        "iterations": [int(float(r["newton_iterations"])) for r in rows],
        "seconds": sum(float(r["step_seconds"]) for r in rows),
        "not_converged": after["nonconverged_steps"] - before["nonconverged_steps"],
        "lag_capped": after["friction_lag_capped_steps"] - before["friction_lag_capped_steps"],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=int, default=10)
    parser.add_argument("--last", type=int, default=50)
    parser.add_argument("--window", type=int, default=5)
    parser.add_argument("--work", default="/tmp/same_state")
    parser.add_argument("verb", choices=["make", "eval"])
    parser.add_argument("tumble")
    parser.add_argument("rest", nargs="+")
    opts = parser.parse_args()
    os.makedirs(opts.work, exist_ok=True)
    pool = concurrent.futures.ThreadPoolExecutor(2)
    if opts.verb == "make":
        list(pool.map(lambda s: make(opts, s), opts.rest))
        return
    opts.tag, scenes = opts.rest[0], opts.rest[1:]
    jobs = [(s, k) for s in scenes for k in range(opts.every, opts.last + 1, opts.every)]
    results = list(pool.map(lambda job: evaluate(opts, *job), jobs))
    iterations = [i for r in results for i in r["iterations"]]
    print(f"{opts.tag}: {len(iterations)} steps from {len(jobs)} states, "
          f"{sum(iterations)} Newton iterations, median {statistics.median(iterations)} per step, "
          f"{sum(r['not_converged'] for r in results)} not converged, "
          f"{sum(r['lag_capped'] for r in results)} at contact.max_solves, "
          f"{sum(r['seconds'] for r in results):.1f} s in steps")


if __name__ == "__main__":
    main()
