#!/usr/bin/env bash
# The batch of GPU measurements recorded in BENCHMARKS.md; each result lands in $1 as it finishes.
out=${1:?output folder}
export PYTHONUNBUFFERED=1
run() { local name=$1 limit=$2; shift 2; echo "== $name"; timeout "$limit" python3 "$@" > "$out/$name.json" 2> "$out/$name.err"; grep '^{' "$out/$name.json" | tail -1 | cut -c1-900; }
run throughput 170 bench/env_throughput.py --json --batch 4096 --iters 2
run train_gpu 240 bench/train_speed.py --json --preset gpu --set iterations=12
run train_utd 150 bench/train_speed.py --json --preset gpu --set num_envs=128 --set iterations=16 --set gradient_steps=128 --set learning_starts=256 --set sac.batch_size=256
run table 170 bench/action_landscape.py --physics both --closed-only --table --json
