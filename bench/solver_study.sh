#!/usr/bin/env bash
# MJX (this device) against C MuJoCo float64 100/50 on book/printer/0 for several solver settings.
# Usage: bench/solver_study.sh OUTDIR "ITERS LS [--x64]" ...
out=$1; shift
for setting in "$@"; do
  set -- $setting
  tag=$(echo "$setting" | tr ' -' '__')
  timeout 200 python3 bench/action_landscape.py --physics both --closed-only --repeats 2 --json \
    --iterations "$1" --ls-iterations "$2" ${3:-} > "$out/land_$tag.json" 2> "$out/land_$tag.err"
  python3 -c "
import json,sys
a=json.loads([l for l in open('$out/land_$tag.json') if l.startswith('{')][-1])
print('$setting', 'mjx', a['mjx']['counts'], 'c', a['c']['counts'], 'agreement', round(a['agreement'],3), 'identical', a['mjx']['identical_in_batch'], 'diverged', a['mjx']['diverged'], 'mjx_wall', a['mjx']['wall_s'])
" || tail -3 "$out/land_$tag.err"
done
