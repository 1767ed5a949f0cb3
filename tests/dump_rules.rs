//! `mcaa simulate --dump` on every preset and built-in team, with every rule of ENVIRONMENT.md
//! recomputed from the dumped states alone: nothing here calls env_sim's scoring.

use serde_json::Value;
use std::process::Command;

/// What the spec fixes for each preset, written out from ENVIRONMENT.md rather than read from the
/// code under test.
struct Rules {
    name: &'static str,
    width: f64,
    height: f64,
    rover_energy: Option<f64>,
    drone_energy: Option<f64>,
    fixed_radius: Option<f64>,
    require_comms: bool,
}

const PRESETS: [Rules; 6] = [
    Rules {
        name: "loose",
        width: 50.0,
        height: 50.0,
        rover_energy: Some(150.0),
        drone_energy: Some(100.0),
        fixed_radius: None,
        require_comms: true,
    },
    Rules {
        name: "tight-3",
        width: 50.0,
        height: 50.0,
        rover_energy: Some(150.0),
        drone_energy: Some(100.0),
        fixed_radius: None,
        require_comms: true,
    },
    Rules {
        name: "tight-5",
        width: 50.0,
        height: 50.0,
        rover_energy: Some(150.0),
        drone_energy: Some(100.0),
        fixed_radius: None,
        require_comms: true,
    },
    Rules {
        name: "tight-7",
        width: 50.0,
        height: 50.0,
        rover_energy: Some(150.0),
        drone_energy: Some(100.0),
        fixed_radius: None,
        require_comms: true,
    },
    Rules {
        name: "adapt",
        width: 50.0,
        height: 50.0,
        rover_energy: Some(150.0),
        drone_energy: Some(100.0),
        fixed_radius: None,
        require_comms: true,
    },
    Rules {
        name: "classic",
        width: 50.0,
        height: 50.0,
        rover_energy: None,
        drone_energy: None,
        fixed_radius: Some(5.0),
        require_comms: false,
    },
];

const STEPS: u64 = 60;
const EPS: f64 = 1e-3;

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("field {k} missing in {v}"))
}
fn b(v: &Value, k: &str) -> bool {
    v[k].as_bool()
        .unwrap_or_else(|| panic!("field {k} missing in {v}"))
}
fn dist(a: &Value, b: &Value) -> f64 {
    ((f(a, "x") - f(b, "x")).powi(2) + (f(a, "y") - f(b, "y")).powi(2)).sqrt()
}

/// s_k(t) of eq. 8 on one state, with the radius test widened by `slack` (+-) so that boundary
/// cases rounded differently in f32 are judged both ways.
fn score(state: &Value, poi: &Value, require_comms: bool, slack: f64) -> f64 {
    let v = f(poi, "value");
    if v <= 0.0 || (b(poi, "low_power") && !b(poi, "detected")) {
        return 0.0;
    }
    let agents = state["agents"].as_array().unwrap();
    let mut near: Vec<f64> = agents
        .iter()
        .filter(|a| a["species"] == "rover" && b(a, "active"))
        .map(|a| dist(a, poi))
        .zip(
            agents
                .iter()
                .filter(|a| a["species"] == "rover" && b(a, "active")),
        )
        .filter(|(d, a)| *d <= f(a, "radius") + slack)
        .map(|(d, _)| d)
        .collect();
    let c = poi["coupling"].as_u64().unwrap() as usize;
    if near.len() < c {
        return 0.0;
    }
    if require_comms
        && !agents
            .iter()
            .any(|a| a["species"] == "comms" && dist(a, poi) <= f(a, "radius") + slack)
    {
        return 0.0;
    }
    near.sort_by(f64::total_cmp);
    v * c as f64 / near[..c].iter().map(|d| d.max(1.0)).sum::<f64>()
}

/// Checks one episode's states (in order); returns the first rule broken.
fn check_episode(r: &Rules, states: &[Value]) -> Result<(), String> {
    if states.len() as u64 != STEPS + 1 {
        return Err(format!("{} states, want {}", states.len(), STEPS + 1));
    }
    for (t, st) in states.iter().enumerate() {
        let at = |what: String| Err(format!("state {t}: {what}"));
        if st["step"].as_u64() != Some(t as u64) {
            return at(format!("step field is {}", st["step"]));
        }
        let agents = st["agents"].as_array().unwrap();
        let pois = st["pois"].as_array().unwrap();
        let prev = if t > 0 { Some(&states[t - 1]) } else { None };
        for (i, a) in agents.iter().enumerate() {
            let id = a["agent_id"].as_str().unwrap();
            let (x, y, z, radius, energy) = (
                f(a, "x"),
                f(a, "y"),
                f(a, "z"),
                f(a, "radius"),
                f(a, "energy"),
            );
            if !(0.0..=r.width).contains(&x) || !(0.0..=r.height).contains(&y) {
                return at(format!("{id} at ({x}, {y}) is outside the world"));
            }
            if !(0.0..=1.0 + 1e-6).contains(&energy) {
                return at(format!("{id} energy fraction {energy}"));
            }
            let species = a["species"].as_str().unwrap();
            match species {
                "rover" => {
                    let ok = match r.fixed_radius {
                        Some(fr) => (radius - fr).abs() < 1e-6,
                        None => (3.0 - 1e-6..=10.0 + 1e-6).contains(&radius),
                    };
                    if !ok || z != 0.0 {
                        return at(format!("{id} radius {radius}, z {z}"));
                    }
                }
                "drone" => {
                    if !(1.0 - 1e-6..=3.0 + 1e-6).contains(&z) || (radius - 5.0 * z).abs() > 1e-4 {
                        return at(format!("{id} height {z} with footprint {radius}"));
                    }
                }
                "comms" => {
                    let want = if b(a, "settled") { 15.0 } else { 5.0 };
                    if radius != want || energy != 1.0 {
                        return at(format!(
                            "{id} radius {radius} (settled {}), energy {energy}",
                            a["settled"]
                        ));
                    }
                }
                other => return at(format!("unknown species {other}")),
            }
            let Some(prev) = prev else { continue };
            let p = &prev["agents"][i];
            if p["agent_id"] != a["agent_id"] {
                return at("agent order changed".into());
            }
            let (dx, dy) = (x - f(p, "x"), y - f(p, "y"));
            let moved = (dx * dx + dy * dy).sqrt();
            if dx.abs() > 2.0 + 1e-4 || dy.abs() > 2.0 + 1e-4 {
                return at(format!("{id} moved ({dx}, {dy}), more than 2 per axis"));
            }
            if energy > f(p, "energy") + 1e-6 {
                return at(format!("{id} energy rose"));
            }
            if !b(p, "active") && (b(a, "active") || moved > 0.0) {
                return at(format!("{id} was inactive and came back or moved"));
            }
            if b(p, "settled") && (!b(a, "settled") || moved > 0.0) {
                return at(format!("{id} was settled and unsettled or moved"));
            }
            if species == "comms" && b(a, "settled") && !b(p, "settled") && moved > 0.0 {
                return at(format!("{id} moved on the step it settled"));
            }
            let e0 = match species {
                "rover" => r.rover_energy,
                "drone" => r.drone_energy,
                _ => None,
            };
            match e0 {
                None if energy != 1.0 => {
                    return at(format!("{id} has unlimited energy but reads {energy}"));
                }
                Some(e0) if b(a, "active") => {
                    // Paid: eq. 6 (0.5 o + 0.3 v) or eq. 7 (0.4 dz + 0.3 v), v >= the distance
                    // moved (a move clamped at a wall still pays for the whole action).
                    let paid = (f(p, "energy") - energy) * e0;
                    let base = if species == "rover" {
                        0.5 * radius
                    } else {
                        0.4 * z
                    };
                    if paid < base + 0.3 * moved - EPS || paid > base + 0.3 * 8f64.sqrt() + EPS {
                        return at(format!(
                            "{id} paid {paid} for radius/height {radius}/{z} moving {moved}"
                        ));
                    }
                }
                _ => {}
            }
        }
        let mut sum = 0.0;
        for (k, poi) in pois.iter().enumerate() {
            let best = f(poi, "best_score");
            sum += best;
            let Some(prev) = prev else {
                let s = score(st, poi, r.require_comms, 1e-4);
                if (best - s).abs() > EPS
                    && (best - score(st, poi, r.require_comms, -1e-4)).abs() > EPS
                {
                    return at(format!("poi {k} best {best} on state 0, recomputed {s}"));
                }
                continue;
            };
            let p = &prev["pois"][k];
            if f(p, "x") != f(poi, "x") || f(p, "y") != f(poi, "y") {
                return at(format!("poi {k} moved"));
            }
            let v0 = f(&states[0]["pois"][k], "value");
            let want_value = if b(poi, "timed") {
                (v0 - t as f64).max(0.0)
            } else {
                v0
            };
            if (f(poi, "value") - want_value).abs() > 1e-4 {
                return at(format!("poi {k} value {} want {want_value}", poi["value"]));
            }
            if b(p, "detected") && !b(poi, "detected") {
                return at(format!("poi {k} was detected and is no longer"));
            }
            if b(poi, "low_power") && !b(poi, "detected") {
                let seen = agents.iter().any(|a| {
                    a["species"] == "drone"
                        && b(a, "active")
                        && (f(a, "x") - f(poi, "x")).abs() <= f(a, "radius") - 1e-4
                        && (f(a, "y") - f(poi, "y")).abs() <= f(a, "radius") - 1e-4
                });
                if seen {
                    return at(format!(
                        "poi {k} lies under a drone's footprint but is not detected"
                    ));
                }
            }
            let before = f(p, "best_score");
            let ok = [1e-4, -1e-4].iter().any(|&slack| {
                let want = before.max(score(st, poi, r.require_comms, slack));
                (best - want).abs() <= EPS * want.max(1.0)
            });
            if !ok {
                return at(format!(
                    "poi {k} best {best}, previous {before}, recomputed score {}",
                    score(st, poi, r.require_comms, 0.0)
                ));
            }
        }
        if (sum - f(st, "team_fitness")).abs() > EPS * sum.max(1.0) {
            return at(format!(
                "team fitness {} but the best scores sum to {sum}",
                st["team_fitness"]
            ));
        }
    }
    Ok(())
}

fn dump(preset: &str, policy: &str, episodes: u32, dir: &std::path::Path) -> Vec<Vec<Value>> {
    let path = dir.join(format!("{preset}-{policy}.jsonl"));
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "simulate",
            "--scenario",
            preset,
            "--policy",
            policy,
            "--json",
            "--seed",
            "7",
        ])
        .args([
            "--episodes",
            &episodes.to_string(),
            "--batch",
            "2",
            "--dump",
        ])
        .arg(&path)
        .output()
        .unwrap();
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
    assert!((mean - report["team_fitness"]["mean"].as_f64().unwrap()).abs() < 1e-6 * mean.max(1.0));
    by_episode
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mcaa-dump-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_preset_and_team_obeys_the_rules() {
    let dir = temp_dir("all");
    for r in &PRESETS {
        let mut scored = 0.0;
        for policy in ["random", "greedy", "oracle"] {
            for (e, states) in dump(r.name, policy, 3, &dir).iter().enumerate() {
                if let Err(msg) = check_episode(r, states) {
                    panic!("{} / {policy} / episode {e}: {msg}", r.name);
                }
                scored += f(states.last().unwrap(), "team_fitness");
            }
        }
        // Scored episodes exercise the capture rules, not just their absence.
        assert!(scored > 0.0, "{}: nothing was ever captured", r.name);
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The checker is not blind: a dump with one rule broken is caught.
#[test]
fn the_checker_catches_broken_dumps() {
    let dir = temp_dir("broken");
    let r = &PRESETS[0];
    let episode = dump(r.name, "oracle", 1, &dir).remove(0);
    check_episode(r, &episode).unwrap();
    type Breaker = (&'static str, fn(&mut Vec<Value>));
    let breakers: [Breaker; 6] = [
        ("best score inflated", |s| {
            let v = s[30]["pois"][0]["best_score"].as_f64().unwrap();
            s[30]["pois"][0]["best_score"] = (v + 1.0).into();
        }),
        ("team fitness off", |s| {
            let v = s[10]["team_fitness"].as_f64().unwrap();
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
            let i = s[0]["agents"]
                .as_array()
                .unwrap()
                .iter()
                .position(|a| a["species"] == "comms")
                .unwrap();
            s[3]["agents"][i]["radius"] = 7.0.into();
        }),
    ];
    for (what, breaker) in breakers {
        let mut broken = episode.clone();
        breaker(&mut broken);
        assert!(check_episode(r, &broken).is_err(), "{what} went unnoticed");
    }
    std::fs::remove_dir_all(&dir).ok();
}
