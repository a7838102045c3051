#!/usr/bin/env bash
# The GPU measurements recorded in BENCHMARKS.md; each result lands in $1 as it finishes.
#   bench/gpu_session.sh OUT table sweep     # any of: train train_sequential table table_single table_box sweep throughput throughput_16k scaling landscape
#                                            # landscape_coated landscape_plastic landscape_thin landscape_coulomb
#                                            # landscape_single landscape_single_coated
#                                            # landscape_60 landscape_capsules throughput_capsules
#                                            # jax_scaling jax_scaling_thin jax_scaling_coulomb jax_scaling_capsules compile
#                                            # landscape_spread warp_landscape_spread (bench/agreement_spread.py)
#                                            # warp_landscape_spread_order warp_landscape_spread_none
#                                            # warp_scaling warp_scaling_large warp_throughput warp_throughput_16k warp_landscape
#                                            # warp_scaling_order warp_scaling_none warp_landscape_order warp_landscape_none
#                                            # warp_throughput_<N>k_<none|order|all> (N thousand environments:
#                                            # 16k_none 32k_order 65k_none ...) warp_breakdown_32k_none
#                                            # warp_graphs_8k warp_graphs_throughput_8k (Warp's CUDA graphs:
#                                            # captures per call, graphs kept, staged capture)
#                                            # warp_swipe_output_8k warp_swipe_output_32k warp_attempt_hlo_8k
#                                            # warp_swipe_hlo_8k warp_swipe_split_8k warp_swipe_split_32k
#                                            # warp_swipe_parts_8k warp_swipe_ft_8k
#                                            # (why the swipe's steps are slow, why the attempt's steps met
#                                            # new buffer addresses)
#                                            # (Warp with fewer determinism guarantees)
#                                            # (MuJoCo Warp: needs warp-lang; its jobs run without JAX's preallocation,
#                                            # since Warp allocates its own GPU memory beside JAX's pool)
# GEOMETRY (JSON overrides of the StackGeometry, e.g. '{"n_links": 8}') reaches the throughput,
# landscape and spread jobs: throughput warp_throughput* landscape warp_landscape*
# landscape_spread warp_landscape_spread*.
# The table evaluates the runs in $RUN and $NO_PROP_RUN (default runs/cpu, runs/cpu_no_prop;
# their newest checkpoint folder is all it reads), each book or box as $SEGMENTS page ranges
# side by side (default 6).
out=${1:?output folder}; shift
export PYTHONUNBUFFERED=1
log=$out/log.txt
end=$(( $(date +%s) + ${SESSION_S:-580} ))   # the whole batch ends by then
run() {   # name, time limit (s), command...
  local name=$1 limit=$2; shift 2
  local left=$(( end - $(date +%s) ))
  (( left < limit )) && limit=$left
  (( limit < 30 )) && { echo "== $name skipped: no time left" >> "$log"; return; }
  echo "== $name $(date -u +%T)" >> "$log"
  timeout "$limit" python3 "$@" > "$out/$name.json" 2>> "$log"
  echo "== $name rc=$? $(date -u +%T)" >> "$log"
}
geometry=(); [[ -n ${GEOMETRY:-} ]] && geometry=(--geometry "$GEOMETRY")
have_warp=   # asked once, at the first Warp job (warp-lang: bench/warp_pieces.sh)
prealloc=${XLA_PYTHON_CLIENT_PREALLOCATE:-true}
for job in "$@"; do
  export XLA_PYTHON_CLIENT_PREALLOCATE=$prealloc
  if [[ $job == warp_* ]]; then
    [[ -n $have_warp ]] || { python3 -c "import warp" 2>/dev/null && have_warp=yes || have_warp=no; }
    [[ $have_warp == yes ]] || { echo "== $job skipped: warp-lang is not installed on this machine" >> "$log"; continue; }
    export XLA_PYTHON_CLIENT_PREALLOCATE=false
  fi
  case $job in
  train) run train_gpu 280 bench/train_speed.py --json --preset gpu --set iterations=10 --no-eval \
           --out /tmp/train_gpu   # cold start to 90%, the iteration compiled beside the reset
         cp /tmp/train_gpu/metrics.csv /tmp/train_gpu/summary.json "$out/" 2>/dev/null ;;
  train_sequential) run train_sequential 220 bench/train_speed.py --json --preset gpu \
           --set iterations=2 --no-eval --no-compile-ahead ;;   # the same, compiled one by one
  table|table_single|table_box)   # the whole table, or one scenario's rows
         scenario=${job#table}; scenario=${scenario#_}
         run $job $([ -n "$scenario" ] && echo 300 || echo 560) eval.py --checkpoint "${RUN:-runs/cpu}" \
           --no-prop-checkpoint "${NO_PROP_RUN:-runs/cpu_no_prop}" --physics mjx ${scenario:+--scenario $scenario} \
           --batch 2 --segments "${SEGMENTS:-6}" --seed 0 --out "$out/$job" --json
         [ -s "$out/$job/table.csv" ] && rm -f "$out/$job.json" ;;
  sweep) run sweep 420 bench/sweep_speed.py --json --preset gpu --members 32 --set num_envs=32 \
           --set gradient_steps=64 --set iterations=6 --set learning_starts=64 --set buffer_size=16384 ;;   # 32 buffers must fit
  throughput) run throughput 220 bench/env_throughput.py --json --batch 4096 --iters 2 "${geometry[@]}" ;;
  throughput_capsules) run throughput_capsules 220 bench/env_throughput.py --json --batch 4096 --iters 2 \
           --physics-variant capsule_contacts ;;
  throughput_16k) run throughput_16k 200 bench/env_throughput.py --json --batch 16384 --iters 1 ;;
  scaling) run scaling 240 bench/physics_scaling.py --json --batches 4096,16384,32768 --repeats 1 ;;
  compile) run compile 200 bench/compile_time.py --json --batch 1024 --motion default ;;
  landscape) run landscape 160 bench/action_landscape.py --physics both --closed-only --repeats 2 --json \
           ${CAMERA:+--camera "$CAMERA"} "${geometry[@]}" ;;   # CAMERA: JSON overrides of the depth camera
  landscape_coated) run landscape_coated 160 bench/action_landscape.py --paper coated --physics both --closed-only --repeats 2 --json ;;
  landscape_plastic) run landscape_plastic 160 bench/action_landscape.py --paper plastic --physics both --closed-only --repeats 2 --json ;;
  landscape_thin) run landscape_thin 160 bench/action_landscape.py --physics both --closed-only --repeats 2 \
           --physics-variant thin_capsules --json ;;   # the thin-capsule stack, side by side
  landscape_coulomb) run landscape_coulomb 160 bench/action_landscape.py --physics both --closed-only --repeats 2 \
           --physics-variant coulomb --json ;;   # near-Coulomb friction (README), side by side
  landscape_single) run landscape_single 200 bench/action_landscape.py --physics both --closed-only --repeats 2 \
           --scenario single --tilt 30 --json ;;   # the lone sheet against its stop, on its table
  landscape_single_coated) run landscape_single_coated 200 bench/action_landscape.py --physics both \
           --closed-only --repeats 2 --scenario single --paper coated --json ;;
  landscape_60) run landscape_60 160 bench/action_landscape.py --physics both --closed-only --repeats 2 \
           --tilt 60 --json ;;
  landscape_capsules) run landscape_capsules 160 bench/action_landscape.py --physics both --closed-only \
           --repeats 2 --physics-variant capsule_contacts --json ;;   # the model before the contact points
  warp_scaling) run warp_scaling 300 bench/physics_scaling.py --json --batches 4096,16384 --repeats 2 --impl warp ;;
  warp_throughput) run warp_throughput 220 bench/env_throughput.py --json --batch 4096 --iters 2 --impl warp \
           "${geometry[@]}" ;;
  warp_throughput_16k) run warp_throughput_16k 240 bench/env_throughput.py --json --batch 16384 --iters 2 --impl warp \
           "${geometry[@]}" ;;
  warp_scaling_large) run warp_scaling_large 240 bench/physics_scaling.py --json --batches 32768,65536 --repeats 2 --impl warp ;;
  warp_landscape) run warp_landscape 200 bench/action_landscape.py --physics both --closed-only --repeats 2 --impl warp --json \
           ${CAMERA:+--camera "$CAMERA"} "${geometry[@]}" ;;
  landscape_spread|warp_landscape_spread|warp_landscape_spread_order|warp_landscape_spread_none)
         # the agreement over five calibration offsets 0.1 um apart (Warp: deterministic, or order / none)
         mode=; [[ $job == *_order || $job == *_none ]] && mode="--warp-determinism ${job##*_}"
         run $job 400 bench/agreement_spread.py --json --repeats 2 --z-offsets-um=-0.2,-0.1,0,0.1,0.2 \
           $([[ $job == warp_* ]] && echo --impl warp) $mode "${geometry[@]}" ;;
  warp_scaling_order|warp_scaling_none) run $job 200 bench/physics_scaling.py --json --batches 4096,16384 \
           --repeats 1 --impl warp --warp-determinism ${job#warp_scaling_} ;;
  warp_landscape_order|warp_landscape_none) run $job 200 bench/action_landscape.py --physics both \
           --closed-only --repeats 2 --impl warp --warp-determinism ${job#warp_landscape_} --json \
           ${CAMERA:+--camera "$CAMERA"} "${geometry[@]}" ;;
  warp_throughput_[0-9]*k_none|warp_throughput_[0-9]*k_order|warp_throughput_[0-9]*k_all)
         # warp_throughput_<thousands>k_<determinism>: the power of two nearest so many thousand
         # environments (8k 8,192, 65k 65,536); C MuJoCo beside it up to 16k, one timed call from 65k
         k=${job#warp_throughput_}; k=${k%%k_*}
         batch=1024; while (( batch * 2 <= k * 1024 + 1024 )); do batch=$(( batch * 2 )); done
         run $job 400 bench/env_throughput.py --json --batch $batch --iters $(( k >= 64 ? 1 : 2 )) \
           --impl warp --warp-determinism ${job##*_} $( (( k > 16 )) && echo --skip-c ) "${geometry[@]}" ;;
  warp_breakdown_32k_none) run $job 400 bench/env_breakdown.py --json --batch 32768 --impl warp \
           --warp-determinism none --parts depth,attempt,swipe,physics,step ;;   # where a step's time goes
  warp_graphs_8k)   # the swipe and the attempt apart: Warp's default, staged capture, 4,096 graphs kept
         for v in "default" "warp_staged_ex" "warp_staged" "default --warp-graph-cache 4096"; do
           set -- $v; run ${job}_$1${2:+_cache} 170 bench/env_breakdown.py --json --batch 8192 --impl warp \
             --warp-determinism none --parts swipe,attempt --warp-graph-mode $v; done ;;
  warp_graphs_throughput_8k)   # the whole environment, the same three ways, side by side
         for v in "default" "warp_staged" "default --warp-graph-cache 4096"; do
           set -- $v; run ${job}_$1${2:+_cache} 170 bench/env_throughput.py --json --batch 8192 --iters 2 \
             --impl warp --warp-determinism none --skip-c --warp-graph-mode $v; done ;;
  warp_swipe_output_8k|warp_swipe_output_32k)   # the swipe returning all its data or the state only
         [[ $job == *_32k ]] && batch=32768 || batch=8192
         run $job 300 bench/env_breakdown.py --json --batch $batch --impl warp \
           --warp-determinism none --parts swipe_state,swipe,attempt,physics ;;
  warp_swipe_split_8k|warp_swipe_split_32k)   # the swipe's two layouts (one scan, two rollouts)
         [[ $job == *_32k ]] && batch=32768 || batch=8192
         for layout in one_scan two_rollouts; do
           run ${job}_$layout 200 bench/env_breakdown.py --json --batch $batch --impl warp \
             --warp-determinism none --parts swipe,attempt --swipe-program $layout; done ;;
  warp_swipe_parts_8k)   # the swipe's settle and touch apart, each returning a number or the data
         run $job 400 bench/env_breakdown.py --json --batch 8192 --impl warp --warp-determinism none \
           --parts settle,settle_data,touch,touch_data,swipe,attempt,physics ;;
  warp_swipe_ft_8k)   # the settle recording every step's F/T, or summing its window in the carry
         run $job 300 bench/env_breakdown.py --json --batch 8192 --impl warp --warp-determinism none \
           --parts settle,settle_ft_mean,swipe,attempt ;;
  warp_attempt_hlo_8k|warp_swipe_hlo_8k)   # the program as XLA compiled it for the GPU, packed
         part=${job#warp_}; part=${part%_hlo_8k}; [[ $part == swipe ]] && part=swipe_state
         XLA_FLAGS="--xla_dump_to=/tmp/hlo_$part --xla_dump_hlo_as_text --xla_dump_hlo_module_re=.*$part.*" \
           run $job 150 bench/env_breakdown.py --json --batch 8192 --impl warp --warp-determinism none --parts $part
         (cd /tmp && tar -czf "$out/hlo_$part.tgz" hlo_$part/*after_optimizations.txt hlo_$part/*thunk_sequence*.txt) 2>> "$log" ;;
  jax_scaling) run jax_scaling 200 bench/physics_scaling.py --json --batches 4096 --repeats 1 ;;
  jax_scaling_thin) run jax_scaling_thin 200 bench/physics_scaling.py --json --batches 4096 --repeats 1 \
           --physics-variant thin_capsules ;;   # the stack before the beds, side by side
  jax_scaling_coulomb) run jax_scaling_coulomb 200 bench/physics_scaling.py --json --batches 4096 --repeats 1 \
           --physics-variant coulomb ;;
  jax_scaling_capsules) run jax_scaling_capsules 200 bench/physics_scaling.py --json --batches 4096 \
           --repeats 1 --physics-variant capsule_contacts ;;
  *) echo "unknown job $job" >> "$log" ;;
esac; done
