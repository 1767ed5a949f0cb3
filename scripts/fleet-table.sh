#!/usr/bin/env bash
# The fleet's tracking and robustness table: a bundle (or --policy greedy) drives the wall-time
# fleet of `mcaa fleet-sim` on SEEDS episode seeds per setting, each run recorded and scored by
# `mcaa bag eval`, beside `mcaa simulate` on the same seeds. Runs PARALLEL fleets at once, each
# pair on its own DDS domain (localhost only). Prints one markdown row per setting.
#
#   scripts/fleet-table.sh TEAM [FLEET_FILE] [SEEDS] [PARALLEL]
#   TEAM: a bundle path, or `greedy`
set -euo pipefail
team=$1
file=${2:-examples/fleet/loose-field.yaml}
seeds=${3:-10}
parallel=${4:-3}
mcaa=${MCAA:-./target/release/mcaa}
out=${OUT:-runs/fleet-table}
mkdir -p "$out"
if [[ -f $team ]]; then
  who=(--bundle "$team")
  # The fleet file's robots become the bundle's slots (its team is learned): one robot a slot,
  # named after it (rover_3 -> rover3), unicycle bases, holonomic drones.
  python3 - "$team" "$file" "$out/fleet.yaml" <<'PY'
import json, struct, sys, re
b = open(sys.argv[1], "rb").read()
n = struct.unpack("<Q", b[:8])[0]
meta = json.loads(json.loads(b[8:8 + n])["__metadata__"]["mcaa.bundle"])
robots = "".join(
    f"  - {{ name: {s['agent_id'].replace('_', '')}, slot: {s['agent_id']}, base: {'holonomic' if s['species'] == 'drone' else 'unicycle'} }}\n"
    for s in meta["slots"])
text = open(sys.argv[2]).read()
text = re.sub(r"robots:\n(  - .*\n)+", "robots:\n" + robots, text)
open(sys.argv[3], "w").write(text)
PY
  file=$out/fleet.yaml
else
  who=(--policy "$team")
fi
first=7000000
# name | fleet-sim knobs | what the fleet file says of the robots (a lab measures it once): its
# command latency (fleet-sim applies a command at its next 5 ms tick) and how far a pose may be
# off (three standard deviations of the noise, in metres: 0.1 unit at 0.5 m a unit is 5 cm)
settings=(
  "ideal||command_latency: 0.005"
  "noise 0.1|--pose-noise 0.1|command_latency: 0.005, pose_uncertainty: 0.15"
  "noise 0.5|--pose-noise 0.5|command_latency: 0.005, pose_uncertainty: 0.75"
  "latency 50 ms|--latency 0.05|command_latency: 0.055"
  "latency 200 ms|--latency 0.2|command_latency: 0.205"
  "drop 10 %|--drop 0.1|command_latency: 0.005"
  "drop 30 %|--drop 0.3|command_latency: 0.005"
  "1 killed|--kill rover3@20|command_latency: 0.005"
  "3 killed|--kill rover3@20 --kill rover5@20 --kill comms2@20|command_latency: 0.005"
)
run_one() { # setting-index seed domain
  local i=$1 seed=$2 domain=$3 rest=${settings[$1]#*|}
  local knobs=${rest%|*} safety=${rest##*|}
  local tag="$out/s$i-$seed"
  sed "s/pose_timeout: \([0-9.]*\) }/pose_timeout: \1, $safety }/" "$file" >"$tag.yaml"
  # shellcheck disable=SC2086
  ROS_DOMAIN_ID=$domain $mcaa fleet-sim --fleet "$tag.yaml" --seed "$seed" --duration 150 --noise-seed "$seed" --truth "$tag.truth.json" $knobs >/dev/null 2>&1 &
  local sim=$!
  ROS_DOMAIN_ID=$domain $mcaa fleet --fleet "$tag.yaml" "${who[@]}" --seed "$seed" --json --record "$tag.bag" >"$tag.json" 2>"$tag.log" || true
  kill -TERM $sim 2>/dev/null || true
  wait $sim 2>/dev/null || true
  $mcaa bag eval "$tag.bag" --json >"$tag.eval.json" 2>/dev/null || true
}
simulated=$($mcaa simulate --scenario "$(grep '^scenario:' "$file" | awk '{print $2}')" "${who[@]}" --seed $first --episodes "$seeds" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["team_fitness"]["mean"])')
printf '| setting | team fitness (bag eval, mean of %s) | against simulate (%.1f) | closest robots, true (m) | separation violations, true | as the fleet saw them |\n' "$seeds" "$simulated"
echo "|---|---|---|---|---|---|"
# DOMAIN: the first of PARALLEL DDS domains (another table at once takes others); ONLY: the
# settings to run (their indices, e.g. "0" for ideal alone).
domain=${DOMAIN:-140}
for i in ${ONLY:-${!settings[@]}}; do
  for ((k = 0; k < seeds; k++)); do
    run_one "$i" $((first + k)) $((domain + k % parallel)) &
    if (( (k + 1) % parallel == 0 )); then wait; fi
  done
  wait
  python3 - "$out" "$i" "$seeds" "$first" "$simulated" "${settings[$i]%%|*}" <<'PY'
import json, sys, os
out, i, seeds, first, sim, name = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]), sys.argv[6]
fit, mind, viol, seen, missing = [], [], 0, 0, 0
for k in range(seeds):
    tag = f"{out}/s{i}-{first + k}"
    try:
        ev = json.load(open(tag + ".eval.json"))
        s = json.load(open(tag + ".json"))
        t = json.load(open(tag + ".truth.json"))
    except Exception:
        missing += 1
        continue
    fit.append(ev["episodes"][0]["recomputed"])
    mind.append(t["min_distance"]); viol += t["separation_violations"]; seen += s["separation_violations"]
m = sum(fit) / len(fit) if fit else float("nan")
extra = f" ({missing} runs failed)" if missing else ""
print(f"| {name} | {m:.1f}{extra} | {100 * m / sim:.0f} % | {min(mind) if mind else float('nan'):.3f} | {viol} | {seen} |")
PY
done
