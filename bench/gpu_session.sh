#!/usr/bin/env bash
# The GPU measurements of BENCHMARKS.md as named jobs; each result lands in OUT as it finishes.
#   bench/gpu_session.sh OUT JOB...
# Jobs (BACKEND=jax|warp picks the physics, default jax; SET='sim.KEY=VALUE ...' adds overrides):
#   throughput   bench/env_throughput.py at 4,096 environments (BATCH to change), against C
#   breakdown    bench/env_breakdown.py: the step's parts timed apart
#   landscape    bench/action_landscape.py: the book / printer / 0 deg grid against C float64
#   spread       the same at five z offsets 0.1 um apart
#   compile      bench/compile_time.py, the default motion
#   train        bench/train_speed.py --preset gpu: cold start to 90% and the final evaluation
#   sweep        bench/sweep_speed.py: 32 members against one
#   table        eval.py, the whole table, for the runs in RUN and NO_PROP_RUN
#   seeds        train.py --preset gpu (12 iterations) for SEEDS (default 0 1 2), with and
#                without F/T, then one eval.py call over all of them (a table per seed, their
#                mean, summary.json); everything it writes is also packed into OUT/seeds.tgz
#                (one file to copy back; checkpoints left out). The six trainings and the table
#                take about 13 minutes on one H200, more than one call: with RUNS set to a
#                folder that outlives the call (RUNS=/tmp/runs), the same job run again skips
#                the trainings that finished
#   kernels      bench/kernel_account.py: one whole step (BATCH, default 16,384) traced kernel by
#                kernel with jax.profiler, a sample of its launches (NCU_LAUNCHES, default 400)
#                profiled by Nsight Compute, the account of both in OUT/kernels_BACKEND.json
#   variants     with the seeds job's policies (the same RUNS): the tables with the nuisance off,
#                with the old baseline (--flexflip surface), and at 0.5x and 2x the nuisance;
#                packed into OUT/variants.tgz
# Warp jobs need warp-lang (bench/warp_pieces.sh) and run without JAX's preallocation, since
# Warp allocates its own GPU memory beside JAX's pool.
out=${1:?output folder}; shift
export PYTHONUNBUFFERED=1
log=$out/log.txt
end=$(( $(date +%s) + ${SESSION_S:-580} ))   # the whole batch ends by then
backend=${BACKEND:-jax}
sets=(); for s in ${SET:-}; do sets+=(--set "$s"); done
[[ $backend == warp ]] && export XLA_PYTHON_CLIENT_PREALLOCATE=false
run() {   # name, time limit (s), command...
  local name=$1 limit=$2; shift 2
  local left=$(( end - $(date +%s) ))
  (( left < limit )) && limit=$left
  (( limit < 30 )) && { echo "== $name skipped: no time left" >> "$log"; return; }
  echo "== $name $(date -u +%T)" >> "$log"
  timeout "$limit" python3 "$@" > "$out/$name.json" 2>> "$log"
  echo "== $name rc=$? $(date -u +%T)" >> "$log"
}
for job in "$@"; do
  case $job in
  throughput) run "throughput_$backend" 300 bench/env_throughput.py --json --backend "$backend" \
                --batch "${BATCH:-4096}" "${sets[@]}" ;;
  breakdown)  run "breakdown_$backend" 300 bench/env_breakdown.py --json --backend "$backend" \
                --batch "${BATCH:-4096}" "${sets[@]}" ;;
  landscape)  run "landscape_$backend" 300 bench/action_landscape.py --json --closed-only \
                --repeats 2 --backend "$backend" "${sets[@]}" ;;
  spread)     run "spread_$backend" 400 bench/action_landscape.py --json --closed-only \
                --repeats 2 --backend "$backend" "${sets[@]}" --z-offsets-um=-0.2,-0.1,0,0.1,0.2 ;;
  compile)    run "compile_$backend" 300 bench/compile_time.py --json --motion default \
                --backend "$backend" "${sets[@]}" ;;
  train)      run "train_$backend" 400 bench/train_speed.py --json --preset gpu \
                --set "sim.backend=$backend" ;;
  sweep)      run "sweep_$backend" 400 bench/sweep_speed.py --json --preset gpu --members 32 \
                --set num_envs=32 --set iterations=4 --set "sim.backend=$backend" ;;
  table)      run "table_$backend" 500 eval.py --json --backend "$backend" --batch 2 --segments 6 \
                --checkpoint "${RUN:-runs/gpu}" --no-prop-checkpoint "${NO_PROP_RUN:-runs/gpu_no_prop}" \
                --out "$out/table" ;;
  seeds)      ckpts=(); runs=${RUNS:-$out/runs}   # a RUNS kept between calls resumes
              for seed in ${SEEDS:-0 1 2}; do
                for prop in "" _no_prop; do
                  name=s$seed$prop
                  [[ -f $runs/$name/summary.json ]] && continue   # trained by an earlier call
                  run "train_$name" 400 train.py --preset gpu --set iterations=12 --seed "$seed" \
                    ${prop:+--no-prop} --set "sim.backend=$backend" --out "$runs/$name" --no-progress
                done
                ckpts+=(--checkpoint "$runs/s$seed" --no-prop-checkpoint "$runs/s${seed}_no_prop")
              done
              run "table_seeds_$backend" 400 eval.py --json --backend "$backend" --batch 2 \
                --segments 6 "${ckpts[@]}" --out "$out/table_seeds"
              tar czf "$out/seeds.tgz" --exclude "*/checkpoints" -C "$out" table_seeds log.txt \
                -C "$runs" . ;;
  variants)   ckpts=(); runs=${RUNS:-$out/runs}   # the seeds job's policies, other set-ups
              for seed in ${SEEDS:-0 1 2}; do
                ckpts+=(--checkpoint "$runs/s$seed" --no-prop-checkpoint "$runs/s${seed}_no_prop")
              done
              evaluate=(eval.py --json --backend "$backend" --batch 2 --segments 6)
              run table_no_nuisance 300 "${evaluate[@]}" "${ckpts[@]}" --no-nuisance \
                --out "$out/table_no_nuisance"
              run table_surface 300 "${evaluate[@]}" --flexflip surface --out "$out/table_surface"
              for scale in 0.5 2; do
                run "table_nuisance_x$scale" 300 "${evaluate[@]}" "${ckpts[@]}" \
                  --nuisance-scale "$scale" --out "$out/table_nuisance_x$scale"
              done
              tar czf "$out/variants.tgz" -C "$out" log.txt table_no_nuisance table_surface \
                table_nuisance_x0.5 table_nuisance_x2 ;;
  kernels)    traces=/tmp/kernel_traces; batch=${BATCH:-16384}
              run "kernels_trace_$backend" 300 bench/env_breakdown.py --json --backend "$backend" \
                --batch "$batch" --parts step --trace "$traces" "${sets[@]}"
              ncu=$(command -v ncu || ls /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1)
              metrics=$(cd bench && python3 -c "import kernel_account as k; print(','.join(k.NCU_METRICS))")
              left=$(( end - $(date +%s) - 30 ))
              echo "== kernels_ncu $(date -u +%T) ($ncu, ${left}s)" >> "$log"
              timeout "$left" "$ncu" --clock-control none --profile-from-start off \
                --launch-count "${NCU_LAUNCHES:-400}" --csv --page raw --metrics "$metrics" \
                python3 bench/env_breakdown.py --json --backend "$backend" --batch "$batch" \
                --parts step --profile-range "${sets[@]}" > "$out/ncu_$backend.csv" 2>> "$log"
              echo "== kernels_ncu rc=$? $(date -u +%T)" >> "$log"
              python3 bench/kernel_account.py "$traces/step" --ncu "$out/ncu_$backend.csv" \
                --json > "$out/kernels_$backend.json" 2>> "$log" ;;
  *) echo "== unknown job $job" >> "$log" ;;
  esac
done
