//! `mcaa simulate --dump` on every preset and built-in team, replayed rule by rule: each state is
//! recomputed from the previous one and the actions that led to it (moves, clamping, radius,
//! height, settling, energy, running dry), the preset's contents and the initial state are
//! compared with the numbers of the domain's rules, and detection, capture, team fitness, credit
//! and the dense reward are recomputed from positions alone. Nothing here calls env_sim.
//!
//! What is taken from the dump as given: the random placement (checked only to lie in its
//! region) and which rover detected a low-power POI (a draw of the simulator's RNG; checked to be
//! possible on each state, and checked in aggregate against the o / 100 chance).

use crate::common;

use common::{mcaa, temp_dir};
use serde_json::Value;

const STEPS: usize = 60;
/// Tolerance for f32 arithmetic redone in f64.
const EPS: f64 = 1e-4;

/// A group of POIs as the rules list them.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Group {
    count: usize,
    value: f64,
    timed: bool,
    low_power: bool,
}

const fn group(count: usize, value: f64, timed: bool, low_power: bool) -> Group {
    Group {
        count,
        value,
        timed,
        low_power,
    }
}

/// The loose mix: 8 vanilla (V = 10), 8 timed (V = 30), 8 low-power vanilla (V = 10).
const MIX: &[Group] = &[
    group(8, 10.0, false, false),
    group(8, 30.0, true, false),
    group(8, 10.0, false, true),
];

/// What the rules fix for a preset (and stage), written out from the rules rather than read from
/// the code under test.
struct Rules {
    name: &'static str,
    stage: usize,
    /// Default team: rovers, drones, comms.
    team: [usize; 3],
    pois: &'static [Group],
    coupling: u64,
    rover_energy: Option<f64>,
    drone_energy: Option<f64>,
    fixed_radius: Option<f64>,
    require_comms: bool,
}

const fn preset(name: &'static str, team: [usize; 3], coupling: u64) -> Rules {
    Rules {
        name,
        stage: 1,
        team,
        pois: MIX,
        coupling,
        rover_energy: Some(150.0),
        drone_energy: Some(100.0),
        fixed_radius: None,
        require_comms: true,
    }
}

const PRESETS: [Rules; 8] = [
    preset("loose", [10, 6, 4], 1),
    preset("tight-3", [12, 4, 4], 3),
    preset("tight-5", [12, 4, 4], 5),
    preset("tight-7", [12, 4, 4], 7),
    Rules {
        pois: &[group(24, 10.0, false, false)],
        ..preset("adapt", [7, 7, 6], 1)
    },
    Rules {
        stage: 2,
        pois: &[group(24, 10.0, false, true)],
        ..preset("adapt", [7, 7, 6], 3)
    },
    Rules {
        stage: 3,
        ..preset("adapt", [7, 7, 6], 1)
    },
    Rules {
        name: "classic",
        stage: 1,
        team: [20, 0, 0],
        pois: &[group(20, 10.0, false, false)],
        coupling: 1,
        rover_energy: None,
        drone_energy: None,
        fixed_radius: Some(5.0),
        require_comms: false,
    },
];

const WIDTH: f64 = 50.0;
const HEIGHT: f64 = 50.0;
const START_SQUARE: f64 = 10.0;

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("field {k} missing in {v}"))
}
fn b(v: &Value, k: &str) -> bool {
    v[k].as_bool()
        .unwrap_or_else(|| panic!("field {k} missing in {v}"))
}
fn sp(a: &Value) -> &str {
    a["species"].as_str().unwrap()
}
fn arr(v: &Value, k: &str) -> Vec<Value> {
    v[k].as_array()
        .unwrap_or_else(|| panic!("{k} missing"))
        .clone()
}
fn dist(a: &Value, p: &Value) -> f64 {
    ((f(a, "x") - f(p, "x")).powi(2) + (f(a, "y") - f(p, "y")).powi(2)).sqrt()
}
/// The distance as the world computes it, in f32: who is closest among rovers a few ulps apart
/// (a pack on one spot) is decided at that precision.
fn dist32(a: &Value, p: &Value) -> f32 {
    let (dx, dy) = (
        f(a, "x") as f32 - f(p, "x") as f32,
        f(a, "y") as f32 - f(p, "y") as f32,
    );
    (dx * dx + dy * dy).sqrt()
}
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= EPS * b.abs().max(1.0)
}

/// Covered by an active drone's footprint (|dx|, |dy| <= h), judged `slack` wider.
fn under_drone(a: &Value, p: &Value, slack: f64) -> bool {
    sp(a) == "drone"
        && b(a, "active")
        && (f(a, "x") - f(p, "x")).abs() <= f(a, "radius") + slack
        && (f(a, "y") - f(p, "y")).abs() <= f(a, "radius") + slack
}

/// Indices (into `agents`) of the active rovers with the POI within their radius, closest first
/// (ties: lower index), with their distances.
fn rovers_in_range(agents: &[Value], poi: &Value, slack: f64) -> Vec<(f64, usize)> {
    let mut near: Vec<(f64, usize)> = agents
        .iter()
        .enumerate()
        .filter(|(_, a)| sp(a) == "rover" && b(a, "active"))
        .map(|(i, a)| (dist(a, poi), i))
        .filter(|&(d, i)| d <= f(&agents[i], "radius") + slack)
        .collect();
    near.sort_by(|a, b| {
        let d = |i: usize| dist32(&agents[i], poi);
        d(a.1).total_cmp(&d(b.1)).then(a.1.cmp(&b.1))
    });
    near
}

/// The closest comms station covering the POI (ties: lower index).
fn covering_comms(agents: &[Value], poi: &Value, slack: f64) -> Option<usize> {
    agents
        .iter()
        .enumerate()
        .filter(|(_, a)| sp(a) == "comms" && dist(a, poi) <= f(a, "radius") + slack)
        .min_by(|x, y| {
            dist(x.1, poi)
                .total_cmp(&dist(y.1, poi))
                .then(x.0.cmp(&y.0))
        })
        .map(|(i, _)| i)
}

/// s_k(t) of eq. 8 on one state, with radius tests widened by `slack` (+-) so that boundary
/// cases rounded differently in f32 are judged both ways.
fn score(state: &Value, poi: &Value, require_comms: bool, slack: f64) -> f64 {
    let v = f(poi, "value");
    if v <= 0.0 || (b(poi, "low_power") && !b(poi, "detected")) {
        return 0.0;
    }
    let agents = arr(state, "agents");
    let near = rovers_in_range(&agents, poi, slack);
    let c = poi["coupling"].as_u64().unwrap() as usize;
    if near.len() < c || (require_comms && covering_comms(&agents, poi, slack).is_none()) {
        return 0.0;
    }
    v * c as f64 / near[..c].iter().map(|(d, _)| d.max(1.0)).sum::<f64>()
}

/// Eq. 10 for agent `i` on a state.
fn dense_reward(state: &Value, i: usize) -> f64 {
    let a = &state["agents"][i];
    if !b(a, "active") {
        return 0.0;
    }
    arr(state, "pois")
        .iter()
        .filter(|p| f(p, "value") > 0.0)
        .filter(|p| sp(a) == "drone" || !b(p, "low_power") || b(p, "detected"))
        .map(|p| f(p, "value") / dist(a, p).max(1.0))
        .fold(0.0, f64::max)
}

/// The rules' action ranges: (low, high) of each component.
fn action_range(species: &str) -> [(f64, f64); 3] {
    match species {
        "rover" => [(-2.0, 2.0), (-2.0, 2.0), (3.0, 10.0)],
        "drone" => [(-2.0, 2.0), (-2.0, 2.0), (1.0, 3.0)],
        _ => [(-2.0, 2.0), (-2.0, 2.0), (0.0, 1.0)],
    }
}

/// Rover-only detection chances seen across episodes, to compare with the draws that happened.
#[derive(Default)]
struct Detections {
    expected: f64,
    variance: f64,
    observed: f64,
}

/// Checks the initial state against the preset's rules.
fn check_initial(r: &Rules, st: &Value) -> Result<(), String> {
    let agents = arr(st, "agents");
    for (n, want) in ["rover", "drone", "comms"].iter().zip(r.team) {
        let got = agents.iter().filter(|a| sp(a) == *n).count();
        if got != want {
            return Err(format!("{got} {n}s, the default team has {want}"));
        }
    }
    let (cx, cy, half) = (WIDTH / 2.0, HEIGHT / 2.0, START_SQUARE / 2.0);
    for a in &agents {
        let id = a["agent_id"].as_str().unwrap();
        if (f(a, "x") - cx).abs() > half || (f(a, "y") - cy).abs() > half {
            return Err(format!("{id} starts outside the central square"));
        }
        let want = match sp(a) {
            "rover" => (r.fixed_radius.unwrap_or(3.0), 0.0),
            "drone" => (5.0, 1.0),
            _ => (5.0, 0.0),
        };
        if (f(a, "radius"), f(a, "z")) != want
            || f(a, "energy") != 1.0
            || !b(a, "active")
            || b(a, "settled")
        {
            return Err(format!("{id} starts as {a}, want radius/z {want:?}"));
        }
    }
    let pois = arr(st, "pois");
    let mut groups: Vec<Group> = Vec::new();
    for p in &pois {
        if p["coupling"].as_u64() != Some(r.coupling) {
            return Err(format!("poi {} coupling {}", p["id"], p["coupling"]));
        }
        if (f(p, "x") - cx).abs() <= half && (f(p, "y") - cy).abs() <= half {
            return Err(format!("poi {} lies in the start square", p["id"]));
        }
        let g = group(1, f(p, "value"), b(p, "timed"), b(p, "low_power"));
        match groups.iter_mut().find(|x| Group { count: 1, ..**x } == g) {
            Some(x) => x.count += 1,
            None => groups.push(g),
        }
    }
    let mut want = r.pois.to_vec();
    let key = |g: &Group| (g.timed, g.low_power, (g.value * 10.0) as i64);
    want.sort_by_key(key);
    groups.sort_by_key(key);
    if groups != want {
        return Err(format!("POIs are {groups:?}, the preset has {want:?}"));
    }
    Ok(())
}

/// Agent `i` on state t from state t - 1 and its action (docs/RULES.md's order (a)).
fn check_agent(r: &Rules, p: &Value, a: &Value, action: &[f64]) -> Result<(), String> {
    let id = a["agent_id"].as_str().unwrap();
    let species = sp(a);
    let range = action_range(species);
    let u: Vec<f64> = action
        .iter()
        .zip(range)
        .map(|(&v, (lo, hi))| v.clamp(lo, hi))
        .collect();
    let (dx, dy) = (u[0], u[1]);
    let v = (dx * dx + dy * dy).sqrt();
    let moved = (
        (f(p, "x") + dx).clamp(0.0, WIDTH),
        (f(p, "y") + dy).clamp(0.0, HEIGHT),
    );
    let stayed = (f(p, "x"), f(p, "y"));
    let at = |xy: (f64, f64)| close(f(a, "x"), xy.0) && close(f(a, "y"), xy.1);
    let same = |k: &str| close(f(a, k), f(p, k));
    if !b(p, "active") {
        return if !b(a, "active") && at(stayed) && same("radius") && same("energy") {
            Ok(())
        } else {
            Err(format!("{id} was inactive and changed: {p} -> {a}"))
        };
    }
    if species == "comms" {
        let settles = b(p, "settled") || u[2] >= 0.5;
        let (xy, radius) = if settles {
            (stayed, 15.0)
        } else {
            (moved, 5.0)
        };
        return if b(a, "settled") == settles
            && at(xy)
            && f(a, "radius") == radius
            && b(a, "active")
            && f(a, "energy") == 1.0
        {
            Ok(())
        } else {
            Err(format!("{id} with settle {} from {p} -> {a}", u[2]))
        };
    }
    let (setting, cost, e0) = if species == "rover" {
        let o = r.fixed_radius.unwrap_or(u[2]);
        (o, 0.5 * o + 0.3 * v, r.rover_energy)
    } else {
        (u[2], 0.4 * u[2] + 0.3 * v, r.drone_energy)
    };
    let (radius, z) = if species == "rover" {
        (setting, 0.0)
    } else {
        (5.0 * setting, setting)
    };
    let pays = |a: &Value| {
        b(a, "active")
            && at(moved)
            && close(f(a, "radius"), radius)
            && close(f(a, "z"), z)
            && match e0 {
                None => f(a, "energy") == 1.0,
                Some(e0) => close(f(a, "energy") * e0, f(p, "energy") * e0 - cost),
            }
    };
    let runs_dry =
        |a: &Value| !b(a, "active") && at(stayed) && same("radius") && same("z") && same("energy");
    let ok = match e0 {
        None => pays(a),
        Some(e0) => {
            let have = f(p, "energy") * e0;
            if have > cost + EPS {
                pays(a)
            } else if have < cost - EPS {
                runs_dry(a)
            } else {
                pays(a) || runs_dry(a)
            }
        }
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{id} from {p} with action {action:?} (cost {cost}) -> {a}"
        ))
    }
}

/// Checks one episode's states (in order); returns the first rule broken.
fn check_episode(r: &Rules, states: &[Value], det: &mut Detections) -> Result<(), String> {
    if states.len() != STEPS + 1 {
        return Err(format!("{} states, want {}", states.len(), STEPS + 1));
    }
    check_initial(r, &states[0]).map_err(|e| format!("state 0: {e}"))?;
    let n_pois = arr(&states[0], "pois").len();
    // Per POI: the drone (agent index) that detected it, and the agents credited on t*.
    let mut detector: Vec<Option<usize>> = vec![None; n_pois];
    let mut credited: Vec<Vec<usize>> = vec![Vec::new(); n_pois];
    for (t, st) in states.iter().enumerate() {
        let at = |what: String| Err(format!("state {t}: {what}"));
        if st["step"].as_u64() != Some(t as u64) {
            return at(format!("step field is {}", st["step"]));
        }
        let agents = arr(st, "agents");
        let pois = arr(st, "pois");
        let prev = (t > 0).then(|| &states[t - 1]);
        match (prev, st.get("actions")) {
            (None, None) => {}
            (Some(prev), Some(actions)) => {
                let actions = actions.as_array().unwrap();
                if actions.len() != agents.len() {
                    return at(format!(
                        "{} actions for {} agents",
                        actions.len(),
                        agents.len()
                    ));
                }
                for (i, a) in agents.iter().enumerate() {
                    let p = &prev["agents"][i];
                    if p["agent_id"] != a["agent_id"] {
                        return at("agent order changed".into());
                    }
                    let act: Vec<f64> = actions[i]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_f64().unwrap())
                        .collect();
                    check_agent(r, p, a, &act).or_else(at)?;
                }
            }
            _ => return at("actions present on state 0 or missing after it".into()),
        }
        let mut sum = 0.0;
        for (k, poi) in pois.iter().enumerate() {
            let p = prev.map(|prev| &prev["pois"][k]);
            // Value and position.
            let v0 = f(&states[0]["pois"][k], "value");
            let want_value = if b(poi, "timed") {
                (v0 - t as f64).max(0.0)
            } else {
                v0
            };
            if (f(poi, "value") - want_value).abs() > EPS {
                return at(format!("poi {k} value {} want {want_value}", poi["value"]));
            }
            if let Some(p) = p
                && (f(p, "x") != f(poi, "x") || f(p, "y") != f(poi, "y"))
            {
                return at(format!("poi {k} moved"));
            }
            // Detection, (b): drones first, then each rover's o / 100 draw within its radius.
            let was = p.is_some_and(|p| b(p, "detected"));
            let is = b(poi, "detected");
            if !b(poi, "low_power") && is {
                return at(format!("poi {k} is not low-power but marked detected"));
            }
            if was && !is {
                return at(format!("poi {k} was detected and is no longer"));
            }
            if b(poi, "low_power") && !was {
                let drones: Vec<usize> = (0..agents.len())
                    .filter(|&i| under_drone(&agents[i], poi, EPS))
                    .collect();
                let sure: Vec<usize> = (0..agents.len())
                    .filter(|&i| under_drone(&agents[i], poi, -EPS))
                    .collect();
                let rovers = rovers_in_range(&agents, poi, EPS);
                if !sure.is_empty() && !is {
                    return at(format!("poi {k} lies under a drone but is not detected"));
                }
                if is && drones.is_empty() && rovers.is_empty() {
                    return at(format!("poi {k} detected with no drone or rover near it"));
                }
                if is && !drones.is_empty() {
                    detector[k] = drones.iter().copied().min_by(|&x, &y| {
                        dist(&agents[x], poi)
                            .total_cmp(&dist(&agents[y], poi))
                            .then(x.cmp(&y))
                    });
                }
                if drones.is_empty() {
                    let miss: f64 = rovers
                        .iter()
                        .map(|&(_, i)| 1.0 - f(&agents[i], "radius") / 100.0)
                        .product();
                    det.expected += 1.0 - miss;
                    det.variance += (1.0 - miss) * miss;
                    det.observed += is as u8 as f64;
                }
            }
            // Capture and the running best (eq. 8), credit on t* (eq. 9).
            let best = f(poi, "best_score");
            sum += best;
            let before = p.map_or(0.0, |p| f(p, "best_score"));
            let ok = [EPS, -EPS].iter().any(|&slack| {
                let want = before.max(score(st, poi, r.require_comms, slack));
                (best - want).abs() <= EPS * want.max(1.0)
            });
            if !ok {
                return at(format!(
                    "poi {k} best {best}, previous {before}, recomputed score {}",
                    score(st, poi, r.require_comms, 0.0)
                ));
            }
            if best != before {
                let c = poi["coupling"].as_u64().unwrap() as usize;
                let mut who: Vec<usize> = rovers_in_range(&agents, poi, EPS)[..c]
                    .iter()
                    .map(|&(_, i)| i)
                    .collect();
                who.extend(covering_comms(&agents, poi, EPS));
                who.extend(detector[k].filter(|_| b(poi, "low_power")));
                credited[k] = who;
            }
        }
        if (sum - f(st, "team_fitness")).abs() > EPS * sum.max(1.0) {
            return at(format!(
                "team fitness {} but the best scores sum to {sum}",
                st["team_fitness"]
            ));
        }
        let credit = arr(st, "credit");
        let reward = arr(st, "reward");
        for i in 0..agents.len() {
            let want: f64 = (0..n_pois)
                .filter(|&k| credited[k].contains(&i))
                .map(|k| f(&pois[k], "best_score"))
                .sum();
            let got = credit[i].as_f64().unwrap();
            if (got - want).abs() > EPS * want.max(1.0) {
                return at(format!(
                    "{} credit {got}, recomputed {want}",
                    agents[i]["agent_id"]
                ));
            }
            let want = dense_reward(st, i);
            let got = reward[i].as_f64().unwrap();
            if (got - want).abs() > EPS * want.max(1.0) {
                return at(format!(
                    "{} reward {got}, recomputed {want}",
                    agents[i]["agent_id"]
                ));
            }
        }
    }
    Ok(())
}

fn dump(r: &Rules, policy: &str, episodes: u32, dir: &std::path::Path) -> Vec<Vec<Value>> {
    dump_of(r.name, r, policy, episodes, dir)
}

/// `dump` of a scenario named by `scenario` (a preset or a file) under the rules `r`.
fn dump_of(
    scenario: &str,
    r: &Rules,
    policy: &str,
    episodes: u32,
    dir: &std::path::Path,
) -> Vec<Vec<Value>> {
    let path = dir.join(format!("{}-{}-{policy}.jsonl", r.name, r.stage));
    let out = mcaa(&[
        "simulate",
        "--scenario",
        scenario,
        "--stage",
        &r.stage.to_string(),
        "--policy",
        policy,
        "--json",
        "--seed",
        "7",
        "--episodes",
        &episodes.to_string(),
        "--batch",
        "2",
        "--dump",
        path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut by_episode: Vec<Vec<Value>> = vec![Vec::new(); episodes as usize];
    for line in text.lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        by_episode[v["episode"].as_u64().unwrap() as usize].push(v);
    }
    // The report's mean is the mean of the dumped final team fitness.
    let mean: f64 = by_episode
        .iter()
        .map(|s| f(s.last().unwrap(), "team_fitness"))
        .sum::<f64>()
        / episodes as f64;
    let reported = report["team_fitness"]["mean"].as_f64().unwrap();
    assert!(
        (mean - reported).abs() < 1e-6 * mean.max(1.0),
        "{mean} {reported}"
    );
    by_episode
}

#[test]
fn every_preset_and_team_obeys_the_rules() {
    let dir = temp_dir("dump-all");
    let mut det = Detections::default();
    for r in &PRESETS {
        let mut scored = 0.0;
        let mut credit = 0.0;
        for policy in ["random", "greedy-basic", "greedy", "oracle"] {
            for (e, states) in dump(r, policy, 4, &dir).iter().enumerate() {
                if let Err(msg) = check_episode(r, states, &mut det) {
                    panic!(
                        "{} stage {} / {policy} / episode {e}: {msg}",
                        r.name, r.stage
                    );
                }
                let last = states.last().unwrap();
                scored += f(last, "team_fitness");
                credit += arr(last, "credit")
                    .iter()
                    .map(|c| c.as_f64().unwrap())
                    .sum::<f64>();
            }
        }
        // Scored and credited episodes exercise the capture rules, not just their absence.
        assert!(
            scored > 0.0 && credit > 0.0,
            "{}: nothing was ever captured",
            r.name
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A ring of 24 low-power POIs just outside the start square, 10 rovers and no drone: every
/// detection is a rover's draw.
const RING: &str = r#"
name = "ring"
steps = 60
[team]
rovers = 10
drones = 0
comms = 2
[[pois]]
count = 24
value = 10.0
low_power = true
positions = POSITIONS
"#;

#[test]
fn rovers_detect_low_power_pois_at_o_over_100() {
    let dir = temp_dir("dump-ring");
    let positions: Vec<String> = (0..24)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 24.0;
            format!("[{:.3}, {:.3}]", 25.0 + 8.0 * a.cos(), 25.0 + 8.0 * a.sin())
        })
        .collect();
    let path = dir.join("ring.toml");
    std::fs::write(
        &path,
        RING.replace("POSITIONS", &format!("[{}]", positions.join(", "))),
    )
    .unwrap();
    const LOW_POWER: &[Group] = &[group(24, 10.0, false, true)];
    let r = Rules {
        pois: LOW_POWER,
        ..preset("ring", [10, 0, 2], 1)
    };
    let mut det = Detections::default();
    for policy in ["random", "greedy"] {
        for (e, states) in dump_of(path.to_str().unwrap(), &r, policy, 12, &dir)
            .iter()
            .enumerate()
        {
            if let Err(msg) = check_episode(&r, states, &mut det) {
                panic!("ring / {policy} / episode {e}: {msg}");
            }
        }
    }
    // The count of detections against the sum of the chances, in standard deviations: a
    // constant chance, one ignoring the radius or one drawing for inactive rovers moves the count
    // by far more than 5 sd over these opportunities.
    let sd = det.variance.sqrt();
    assert!(
        det.expected > 100.0,
        "too few rover detection chances: {}",
        det.expected
    );
    assert!(
        (det.observed - det.expected).abs() <= 5.0 * sd,
        "rovers detected {} low-power POIs, o / 100 expects {:.1} (sd {sd:.1})",
        det.observed,
        det.expected
    );
    eprintln!(
        "rover detections: {} observed, {:.1} expected, sd {sd:.1}",
        det.observed, det.expected
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Index of the first agent of a species in a dumped state.
fn first(s: &[Value], species: &str) -> usize {
    s[0]["agents"]
        .as_array()
        .unwrap()
        .iter()
        .position(|a| sp(a) == species)
        .unwrap()
}

/// The checker is not blind: a dump with one rule broken is caught.
#[test]
fn the_checker_catches_broken_dumps() {
    let dir = temp_dir("dump-broken");
    let r = &PRESETS[0];
    let episode = dump(r, "oracle", 1, &dir).remove(0);
    check_episode(r, &episode, &mut Detections::default()).unwrap();
    type Breaker = (&'static str, fn(&mut Vec<Value>));
    let breakers: &[Breaker] = &[
        ("best score inflated", |s| {
            let v = f(&s[30]["pois"][0], "best_score");
            s[30]["pois"][0]["best_score"] = (v + 1.0).into();
        }),
        ("team fitness off", |s| {
            let v = f(&s[10], "team_fitness");
            s[10]["team_fitness"] = (v + 0.5).into();
        }),
        ("rover teleported", |s| {
            s[20]["agents"][0]["x"] = 49.9.into()
        }),
        ("energy for free", |s| {
            for t in 5..s.len() {
                s[t]["agents"][0]["energy"] = s[4]["agents"][0]["energy"].clone();
            }
        }),
        ("energy off by an L1 speed", |s| {
            // 0.3 (|dx| + |dy| - v) for a unit move on a diagonal: 0.3 (2 - sqrt 2) / 150.
            for t in 5..s.len() {
                let e = f(&s[t]["agents"][0], "energy") - 0.3 * (2.0 - 2f64.sqrt()) / 150.0;
                s[t]["agents"][0]["energy"] = e.into();
            }
        }),
        ("radius differs from the action", |s| {
            s[12]["actions"][0][2] = 9.5.into();
        }),
        ("timed POI frozen", |s| {
            let k = s[0]["pois"]
                .as_array()
                .unwrap()
                .iter()
                .position(|p| p["timed"] == true)
                .unwrap();
            s[5]["pois"][k]["value"] = s[0]["pois"][k]["value"].clone();
        }),
        ("comms radius wrong", |s| {
            let i = first(s, "comms");
            s[3]["agents"][i]["radius"] = 7.0.into();
        }),
        ("settled below the threshold", |s| {
            // The step on which comms_0 settles now carries a settle of 0.49.
            let i = first(s, "comms");
            let t = (1..s.len())
                .find(|&t| s[t]["agents"][i]["settled"] == true)
                .unwrap();
            s[t]["actions"][i][2] = 0.49.into();
        }),
        ("a rover starts at radius 4", |s| {
            s[0]["agents"][0]["radius"] = 4.0.into()
        }),
        ("a drone starts at height 2", |s| {
            let i = first(s, "drone");
            s[0]["agents"][i]["z"] = 2.0.into();
            s[0]["agents"][i]["radius"] = 10.0.into();
        }),
        ("a vanilla POI worth 20", |s| {
            let k = s[0]["pois"]
                .as_array()
                .unwrap()
                .iter()
                .position(|p| p["timed"] == false && p["low_power"] == false)
                .unwrap();
            for t in 0..s.len() {
                s[t]["pois"][k]["value"] = 20.0.into();
            }
        }),
        ("a rover quits with energy left", |s| {
            for t in 10..s.len() {
                s[t]["agents"][0]["active"] = false.into();
                s[t]["agents"][0]["x"] = s[9]["agents"][0]["x"].clone();
                s[t]["agents"][0]["y"] = s[9]["agents"][0]["y"].clone();
                s[t]["agents"][0]["radius"] = s[9]["agents"][0]["radius"].clone();
                s[t]["agents"][0]["energy"] = s[9]["agents"][0]["energy"].clone();
            }
        }),
        ("a far low-power POI detected on state 0", |s| {
            let k = s[0]["pois"]
                .as_array()
                .unwrap()
                .iter()
                .position(|p| {
                    p["low_power"] == true
                        && ((f(p, "x") - 25.0).abs() > 12.0 || (f(p, "y") - 25.0).abs() > 12.0)
                })
                .unwrap();
            for st in s.iter_mut() {
                st["pois"][k]["detected"] = true.into();
            }
        }),
        ("a low-power POI under a drone left undetected", |s| {
            // The first state on which some POI turns detected: undo it there.
            let (t, k) = (1..s.len())
                .find_map(|t| {
                    (0..s[t]["pois"].as_array().unwrap().len())
                        .find(|&k| {
                            s[t]["pois"][k]["detected"] == true
                                && s[t - 1]["pois"][k]["detected"] == false
                        })
                        .map(|k| (t, k))
                })
                .unwrap();
            s[t]["pois"][k]["detected"] = false.into();
            s[t]["pois"][k]["best_score"] = s[t - 1]["pois"][k]["best_score"].clone();
        }),
        ("a capture without comms coverage", |s| {
            // Every comms station stays in a corner from the start: nothing can be captured.
            for st in s.iter_mut() {
                for a in st["agents"].as_array_mut().unwrap() {
                    if a["species"] == "comms" {
                        a["x"] = 0.0.into();
                        a["y"] = 0.0.into();
                    }
                }
            }
        }),
        ("credit moved to another rover", |s| {
            let last = s.len() - 1;
            let v0 = s[last]["credit"][0].as_f64().unwrap();
            let v1 = s[last]["credit"][1].as_f64().unwrap();
            s[last]["credit"][0] = (v0 + 1.0).into();
            s[last]["credit"][1] = (v1 - 1.0).into();
        }),
        ("dense reward off", |s| {
            let v = s[7]["reward"][0].as_f64().unwrap();
            s[7]["reward"][0] = (v * 1.1 + 0.01).into();
        }),
    ];
    for (what, breaker) in breakers {
        let mut broken = episode.clone();
        breaker(&mut broken);
        let caught = check_episode(r, &broken, &mut Detections::default());
        assert!(caught.is_err(), "{what} went unnoticed");
    }
    std::fs::remove_dir_all(&dir).ok();
}
