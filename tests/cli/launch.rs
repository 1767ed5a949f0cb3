//! `mcaa launch` and `mcaa agent` from the outside: a team over DDS, as separate processes per
//! agent and as the team host, plays exactly what `simulate --bundle` plays; agents refuse a
//! slot their bundle lacks and give up on a simulator that never comes.

use crate::common::{self, mcaa};
use env_sim::Scenario;
use policies::TeamBundle;
use serde_json::Value;
use std::process::Command;

/// An untrained bundle of 4 rovers, 2 drones and 2 comms, saved in `dir`. Its policies read
/// every memory feature (`ppo.memory`, `land` among them), so each agent process keeps its own
/// memory across steps and starts it again each episode, as `simulate` does in one batch; its stations and rovers
/// read their slot's cell as the move toward it (`ppo.slot_encoding = "offset"`).
pub fn bundle_file(dir: &std::path::Path) -> std::path::PathBuf {
    let scenario = Scenario::load("loose").unwrap();
    let plain = TeamBundle::untrained(&scenario, env_sim::TeamSpec::new(4, 2, 2), 21);
    let memory = policies::Memory::new(&policies::MemoryFeature::ALL, &scenario);
    let mut noise = policies::Noise::new(21);
    let remembering = plain
        .policies
        .iter()
        .map(|p| {
            // Stations and rovers read their slot's cell as the move toward it (the default
            // encoding): an input from the slot and the own position, the same in every path.
            let reads_slot = p.spec.species != env_sim::Species::Drone;
            let spec = p
                .spec
                .clone()
                .with_slot_input(reads_slot)
                .with_slot_cell(reads_slot.then_some([scenario.world.width, scenario.world.height]))
                .with_slot_offset(reads_slot)
                .with_memory(memory.clone());
            let mut p = policies::Policy::new(spec, &mut noise);
            let rover = p.spec.species == env_sim::Species::Rover;
            let head = p.actor.layers.last_mut().unwrap();
            // Scaled up so that what an agent remembers moves what it does. The rovers instead
            // head east at 1.8 a step, a little aside as their inputs vary, so that their paths
            // pass POIs and `land` turns some of their moves into the move onto one.
            for w in head.w.iter_mut() {
                *w *= if rover { 0.5 } else { 30.0 };
            }
            if rover {
                head.b[0] = 0.9f32.atanh();
            }
            p
        })
        .collect();
    let b = TeamBundle::new("loose", "remembering", remembering, plain.slot_policies()).unwrap();
    let path = dir.join("team.safetensors");
    b.save(&path).unwrap();
    path
}

/// The states of a dump by episode and step, without the actions: `simulate` dumps what the
/// policies wrote, `launch` what the simulator applied (the same, clamped into range).
fn states(path: &std::path::Path) -> Vec<Value> {
    let mut v: Vec<Value> = std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("actions");
            v
        })
        .collect();
    v.sort_by_key(|s| (s["episode"].as_u64(), s["step"].as_u64()));
    v
}

/// The actions of a dump, by (episode, step) (state 0 has none): per agent, its species, the
/// action, and whether it is active on the state, in the order of `agents`.
type Acts = Vec<(String, String, Vec<f32>, bool)>;
fn actions(path: &std::path::Path) -> Vec<((u64, u64), Acts)> {
    let mut v: Vec<_> = std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let s: Value = serde_json::from_str(l).unwrap();
            let key = (s["episode"].as_u64().unwrap(), s["step"].as_u64().unwrap());
            let agents = s["agents"].as_array().unwrap();
            let acts = match s["actions"].as_array() {
                Some(a) => a
                    .iter()
                    .zip(agents)
                    .map(|(a, ag)| {
                        let data = a.as_array().map_or(Vec::new(), |a| {
                            a.iter().map(|x| x.as_f64().unwrap() as f32).collect()
                        });
                        let id = ag["agent_id"].as_str().unwrap().to_string();
                        let active = ag["active"].as_bool().unwrap();
                        (
                            id,
                            ag["species"].as_str().unwrap().to_string(),
                            data,
                            active,
                        )
                    })
                    .collect(),
                None => agents
                    .iter()
                    .map(|ag| {
                        let id = ag["agent_id"].as_str().unwrap().to_string();
                        let s = ag["species"].as_str().unwrap().to_string();
                        (id, s, Vec::new(), ag["active"].as_bool().unwrap())
                    })
                    .collect(),
            };
            (key, acts)
        })
        .collect();
    v.sort_by_key(|(k, _)| *k);
    v
}

/// The in-process action clamped into its species' range: what the agent node sends.
pub fn clamped(species: &str, a: &[f32]) -> Vec<f32> {
    let s = match species {
        "rover" => env_sim::Species::Rover,
        "drone" => env_sim::Species::Drone,
        "comms" => env_sim::Species::Comms,
        other => panic!("species {other:?}"),
    };
    let (lo, hi) = (s.action_low(), s.action_high());
    a.iter()
        .enumerate()
        .map(|(c, &v)| v.clamp(lo[c], hi[c]))
        .collect()
}

fn launch(domain: &str, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .arg("launch")
        .args(args)
        .env("ROS_DOMAIN_ID", domain)
        .env("RUST_LOG", "info")
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .output()
        .unwrap()
}

#[test]
fn launch_over_dds_equals_simulate_bit_for_bit() {
    let dir = common::temp_dir("launch");
    let bundle = bundle_file(&dir);
    let b = bundle.to_str().unwrap();
    let want = dir.join("simulate.jsonl");
    let sim = mcaa(&[
        "simulate",
        "--scenario",
        "loose",
        "--bundle",
        b,
        "--episodes",
        "2",
        "--seed",
        "40",
        "--json",
        "--dump",
        want.to_str().unwrap(),
    ]);
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let sim: Value = serde_json::from_slice(&sim.stdout).unwrap();
    for mode in ["host", "process", "in-process"] {
        let domain = crate::domain::lease();
        let got = dir.join(format!("{mode}.jsonl"));
        let out = launch(
            &domain.env(),
            &[
                "--scenario",
                "loose",
                "--bundle",
                b,
                "--episodes",
                "2",
                "--seed",
                "40",
                "--json",
                "--agents",
                mode,
                "--dump",
                got.to_str().unwrap(),
                // A minute per step: a loaded machine answers late, not never. A lost answer
                // (a zero action) still shows: it is logged, and it changes the states.
                "--step-timeout",
                "60",
            ],
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{mode}: {err}");
        assert!(!err.contains("zero action"), "{mode}: {err}");
        let r: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(r["team_fitness"], sim["team_fitness"], "{mode}");
        assert_eq!(r["fraction_visited"], sim["fraction_visited"], "{mode}");
        let (a, w) = (states(&got), states(&want));
        assert_eq!(a.len(), 122);
        let first = a.iter().zip(&w).position(|(x, y)| x != y);
        assert_eq!(first, None, "{mode}: states differ from line {first:?} on");
        // Every active agent's action on every step, as the simulator received it over DDS, is
        // the in-process one clamped into range (so an action on another agent's topic shows).
        // An agent inactive on the state it answers acts not at all: in process its action is
        // zeroed, over DDS its node still answers.
        let (ga, wa) = (actions(&got), actions(&want));
        assert_eq!(ga.len(), 122);
        let mut compared = 0;
        for (i, ((key, g), (wkey, w))) in ga.iter().zip(&wa).enumerate() {
            assert_eq!(key, wkey);
            assert_eq!(g.len(), w.len(), "{mode}: state {key:?}");
            if key.1 == 0 {
                continue;
            }
            for (k, ((gid, _, gd, _), (wid, species, wd, _))) in g.iter().zip(w).enumerate() {
                assert_eq!(gid, wid);
                if !wa[i - 1].1[k].3 {
                    continue; // inactive on the state answered
                }
                assert_eq!(
                    gd,
                    &clamped(species, wd),
                    "{mode}: state {key:?}: {gid}'s action over DDS is not its own"
                );
                compared += 1;
            }
        }
        assert!(
            compared > 2 * 60 * 8 / 2,
            "{mode}: {compared} actions compared"
        );
        // Every process it started is gone.
        let left = Command::new("pgrep")
            .args(["-f", &format!("agent --bundle {b}")])
            .output()
            .unwrap();
        assert!(left.stdout.is_empty(), "{mode}: agents left running");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_agent_refuses_a_slot_its_bundle_lacks_and_gives_up_without_a_simulator() {
    let dir = common::temp_dir("agent-refusals");
    let bundle = bundle_file(&dir);
    let b = bundle.to_str().unwrap();
    let domain = crate::domain::lease();
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args(["agent", "--bundle", b, "--slot", "rover_7"])
        .env("ROS_DOMAIN_ID", domain.env())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no slot \"rover_7\"") && err.contains("rover_3"),
        "{err}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "agent",
            "--bundle",
            b,
            "--slot",
            "rover_1",
            "--start-timeout",
            "0.5",
        ])
        .env("ROS_DOMAIN_ID", domain.env())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no observation arrived"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `--clock continue`: a second run numbers its episodes (and so its `/clock`) on from where the
/// first left them, through the file under `ROS_HOME`; `--clock zero` (the default) starts at 0
/// and leaves the file alone.
#[test]
fn the_clock_continues_across_runs_when_asked() {
    let dir = common::temp_dir("clock-continue");
    let bundle = bundle_file(&dir);
    let domain = crate::domain::lease();
    let ros_home = dir.join("ros_home");
    let run = |clock: &str, dump: &std::path::Path| {
        let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
            .args(["launch", "--scenario", "loose", "--bundle"])
            .arg(&bundle)
            .args([
                "--episodes",
                "2",
                "--agents",
                "host",
                "--clock",
                clock,
                "--dump",
            ])
            .arg(dump)
            .env("ROS_DOMAIN_ID", domain.env())
            .env("ROS_HOME", &ros_home)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(dump).unwrap();
        let mut episodes: Vec<u64> = text
            .lines()
            .map(|l| {
                serde_json::from_str::<Value>(l).unwrap()["episode"]
                    .as_u64()
                    .unwrap()
            })
            .collect();
        episodes.dedup();
        episodes
    };
    assert_eq!(run("continue", &dir.join("a.jsonl")), [0, 1]);
    let file = ros_home.join("mcaa/next_episode");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "2\n");
    assert_eq!(run("continue", &dir.join("b.jsonl")), [2, 3]);
    assert_eq!(run("zero", &dir.join("c.jsonl")), [0, 1]);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "4\n");
    std::fs::write(&file, "soon\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args(["launch", "--scenario", "loose", "--bundle"])
        .arg(&bundle)
        .args(["--agents", "host", "--clock", "continue"])
        .env("ROS_DOMAIN_ID", domain.env())
        .env("ROS_HOME", &ros_home)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected an episode number"));
}
