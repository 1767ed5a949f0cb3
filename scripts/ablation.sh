#!/usr/bin/env bash
# The ablation table of docs/RESULTS.md: on `loose`, the default config, each option beyond the paper
# turned off alone, and the paper's configuration; every run trains for MINUTES on one thread
# (two runs side by side on a 2-core machine), its exported team is then scored on 100 seeds
# that training never saw.
#
#   scripts/ablation.sh [OUT_DIR] [MINUTES] [SEEDS...]     (default: runs/ablation 3 0 1)
set -euo pipefail
out=${1:-runs/ablation}
minutes=${2:-3}
shift 2 || true
seeds=("${@:-0 1}")
[ ${#seeds[@]} -eq 1 ] && read -r -a seeds <<< "${seeds[0]}"
cargo build --release --quiet
bin=target/release/mcaa
mkdir -p "$out/configs"
declare -A variants=(
  [default]=""
  [reward-dense]=$'[ppo]\nreward = "dense"'
  [features-log1p]=$'[ppo]\nfeatures = "log1p"'
  [no-reward-scaling]=$'[ppo]\nscale_rewards = false'
  [single-comms]=$'[islands]\ncomms_qd = false'
  [settle-at-threshold]=$'[islands]\nsettle_bias = 0.0'
  [mid-range-start]=$'[islands]\nsustainable_start = false'
  [no-kept-elites]=$'[mainland]\nkeep_elites = false'
  [neuron-crossover]=$'[mainland]\ncrossover = "neuron"'
  [credit-balance]=$'[balance]\nspecies_fitness = "credit"'
)
names=(default reward-dense features-log1p no-reward-scaling single-comms settle-at-threshold mid-range-start no-kept-elites neuron-crossover credit-balance paper)
for n in "${names[@]}"; do
  if [ "$n" = paper ]; then cp configs/paper.toml "$out/configs/$n.toml"; else printf '%s\n' "${variants[$n]}" > "$out/configs/$n.toml"; fi
done
jobs_run=()
for s in "${seeds[@]}"; do
  for n in "${names[@]}"; do
    dir="$out/$n-seed$s"
    # A finished run's log ends with its summary; a bundle alone may be from a run cut short.
    grep -q "ecological steps, " "$dir.log" 2>/dev/null && continue
    rm -rf "$dir"
    "$bin" train --scenario loose --config "$out/configs/$n.toml" --out "$dir" --minutes "$minutes" --seed "$s" --threads 1 > "$dir.log" 2>&1 &
    jobs_run+=($!)
    if [ ${#jobs_run[@]} -ge 2 ]; then wait "${jobs_run[@]}"; jobs_run=(); fi
  done
done
wait
printf '| configuration | held-out team fitness (per seed) | mean | POIs visited |\n|---|---|---|---|\n'
for n in "${names[@]}"; do
  fs=(); vs=()
  for s in "${seeds[@]}"; do
    j=$("$bin" simulate --scenario loose --episodes 100 --seed 5000000 --bundle "$out/$n-seed$s/team.safetensors" --json)
    fs+=($(python3 -c 'import json,sys; print(round(json.load(sys.stdin)["team_fitness"]["mean"],1))' <<< "$j"))
    vs+=($(python3 -c 'import json,sys; print(round(json.load(sys.stdin)["fraction_visited"]["mean"],2))' <<< "$j" 2>/dev/null || echo "?"))
  done
  mean=$(python3 -c "import sys; x=[float(v) for v in sys.argv[1:]]; print(round(sum(x)/len(x),1))" "${fs[@]}")
  printf '| %s | %s | %s | %s |\n' "$n" "${fs[*]}" "$mean" "${vs[*]}"
done
