#!/usr/bin/env python3
"""Where a team's points go, read from `mcaa simulate --dump FILE` (coupling-1 scenarios).

    mcaa simulate --scenario loose --episodes 30 --seed 5000000 --bundle B --dump d.jsonl
    python3 scripts/captures.py d.jsonl [more.jsonl ...]

Per POI kind, the value lost on the POIs a team visits (their value on the state of their best
score less that score), split by why: `never within 1` (no active rover ever came within 1 of
it, so its best score is a graze from farther), `within 1 uncovered` (a rover came within 1,
never on a state a station covered it), `later` (a rover came within 1 under cover, after the
graze had taken more of a timed POI's falling value); beside it the value of the POIs never
visited (a timed POI's at state 0). Then how the rovers pass the POIs of the first kind: their
closest approach, their speed on it, whether the POI was the strongest the rover sensed. Then
the rovers' radius, share active and speed every 5 states. Only the standard library.
"""

import collections
import json
import math
import sys

KINDS = ("vanilla", "timed", "low_power")


def kind(p):
    return "timed" if p["timed"] else ("low_power" if p["low_power"] else "vanilla")


def episodes(path):
    eps = collections.defaultdict(list)
    with open(path) as f:
        for line in f:
            s = json.loads(line)
            eps[s["episode"]].append(s)
    for states in eps.values():
        states.sort(key=lambda s: s["step"])
    return eps


def rovers(s):
    return [(i, a) for i, a in enumerate(s["agents"]) if a["species"] == "rover" and a["active"]]


def dist(a, p):
    return math.hypot(a["x"] - p["x"], a["y"] - p["y"])


def covered(s, p):
    return any(
        a["species"] == "comms" and a["active"] and dist(a, p) <= a["radius"] for a in s["agents"]
    )


def analyse(path):
    eps = episodes(path)
    n = len(eps)
    lost = collections.Counter()
    count = collections.Counter()
    passes = []
    profile = collections.defaultdict(lambda: [0.0, 0, 0, 0.0, 0])  # radius sum, active, all, speed sum, moves
    for states in eps.values():
        final = states[-1]
        for k, p in enumerate(final["pois"]):
            kd = kind(p)
            best = p["best_score"]
            # The value a capture from within 1 takes on the state its best score was reached.
            if best <= 0:
                lost[kd, "unvisited"] += p["value"] if not p["timed"] else states[0]["pois"][k]["value"]
                count[kd, "unvisited"] += 1
                continue
            t_best = next(s["step"] for s in states if abs(s["pois"][k]["best_score"] - best) < 1e-6)
            full = states[t_best]["pois"][k]["value"]
            closest = (math.inf, None, None)
            near_covered = False
            for s in states:
                pk = s["pois"][k]
                for i, a in rovers(s):
                    d = dist(a, pk)
                    if d < closest[0]:
                        closest = (d, s["step"], i)
                    if d <= 1.0 and covered(s, pk):
                        near_covered = True
            if closest[0] > 1.0:
                why = "never within 1"
            elif near_covered:
                why = "within 1 covered"  # a timed POI's value fell before the rover got there
            else:
                why = "within 1 uncovered"
            lost[kd, why] += max(full - best, 0.0)
            count[kd, why] += 1
            if why == "never within 1":
                d, t, i = closest
                s = states[t]
                a = s["agents"][i]
                pk = s["pois"][k]
                mine = pk["value"] / max(d, 1.0)
                others = [
                    q["value"] / max(dist(a, q), 1.0)
                    for j, q in enumerate(s["pois"])
                    if j != k
                    and q["value"] > 0
                    and not (q["low_power"] and not q["detected"])
                    and dist(a, q) <= a["radius"]
                ]
                speed = math.nan
                if t > 0:
                    b = states[t - 1]["agents"][i]
                    speed = math.hypot(a["x"] - b["x"], a["y"] - b["y"])
                passes.append((d, speed, not others or max(others) <= mine))
        prev = {}
        for s in states:
            t = s["step"]
            for i, a in enumerate(s["agents"]):
                if a["species"] != "rover":
                    continue
                row = profile[t]
                row[2] += 1
                if a["active"]:
                    row[0] += a["radius"]
                    row[1] += 1
                    if i in prev:
                        row[3] += math.hypot(a["x"] - prev[i][0], a["y"] - prev[i][1])
                        row[4] += 1
                prev[i] = (a["x"], a["y"])

    print(f"{path}: {n} episodes")
    print(f"  {'kind':<10} {'visited':>8} {'lost: never within 1':>21} {'within 1 uncovered':>19} {'later':>6} {'unvisited':>10}   (value an episode)")
    for kd in KINDS:
        visited = sum(count[kd, w] for w in ("within 1 covered", "never within 1", "within 1 uncovered"))
        total = visited + count[kd, "unvisited"]
        print(
            f"  {kd:<10} {visited / max(total, 1):>8.2f} {lost[kd, 'never within 1'] / n:>21.1f}"
            f" {lost[kd, 'within 1 uncovered'] / n:>19.1f} {lost[kd, 'within 1 covered'] / n:>6.1f}"
            f" {lost[kd, 'unvisited'] / n:>10.1f}"
        )
    if passes:
        m = len(passes)
        speeds = [v for _, v, _ in passes if not math.isnan(v)]
        print(
            f"  POIs never within 1 of a rover: {m / n:.1f} an episode; the closest rover passes at"
            f" {sum(d for d, _, _ in passes) / m:.2f}, {sum(speeds) / max(len(speeds), 1):.2f} a step,"
            f" the POI the strongest it senses on {sum(s for _, _, s in passes) / m:.0%}"
        )
    ts = range(0, max(profile) + 1, 5)
    print("  state   " + " ".join(f"{t:>5}" for t in ts))
    print("  radius  " + " ".join(f"{profile[t][0] / max(profile[t][1], 1):>5.2f}" for t in ts))
    print("  active  " + " ".join(f"{profile[t][1] / max(profile[t][2], 1):>5.2f}" for t in ts))
    print("  speed   " + " ".join(f"{profile[t][3] / max(profile[t][4], 1):>5.2f}" for t in ts))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for path in sys.argv[1:]:
        analyse(path)
