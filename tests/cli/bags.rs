//! Bags from the outside: every bag `simulate --record`, `launch --record` and `mcaa record`
//! write opens in `rosbags` and `mcap` (+ `mcap-ros2-support`) with every message decoded and
//! the counts of `metadata.yaml`; a team over DDS records the same bytes as in-process; replay
//! then record gives the bag back; a killed recording is recovered; bad bags are refused; eval
//! catches a tampered score; render draws what was recorded.

use crate::common::{self, mcaa};
use crate::python_peer::python;
use bags::Bag;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ok(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn json(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `simulate --record` of `episodes` loose episodes from `seed`, greedy, into `bag`.
fn record_loose(bag: &Path, episodes: u64, seed: u64) {
    let (e, s) = (episodes.to_string(), seed.to_string());
    let args = [
        "simulate",
        "--scenario",
        "loose",
        "--episodes",
        &e,
        "--seed",
        &s,
        "--record",
    ];
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args(args)
        .arg(bag)
        .output()
        .unwrap();
    ok(&out, "simulate --record");
}

/// What the Python readers saw (tests/python/read_bag.py).
fn read_in_python(bag: &Path) -> Value {
    let out = Command::new(python())
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/python/read_bag.py"
        ))
        .arg(bag)
        .output()
        .unwrap();
    ok(&out, "read_bag.py");
    json(&out)
}

/// Every message of a bag as (topic, publish time, CDR bytes), topic by topic, in order.
fn by_topic(bag: &Path) -> BTreeMap<String, Vec<(u64, Vec<u8>)>> {
    let bag = Bag::open(bag).unwrap();
    let mut m: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    bag.for_each(|r| {
        m.entry(r.topic.to_string())
            .or_default()
            .push((r.publish_time, r.data.to_vec()));
        Ok(())
    })
    .unwrap();
    m
}

/// The outside readers agree with `metadata.yaml` and with each other on every topic, decode
/// every message, and see what the scenario says a recording of `episodes` holds.
fn check_outside(bag: &Path, episodes: u64, steps: u64, agents: u64) -> Value {
    let seen = read_in_python(bag);
    let meta = &seen["metadata"];
    assert_eq!(seen["rosbags"]["topics"], meta["topics"], "rosbags counts");
    assert_eq!(seen["mcap"]["topics"], meta["topics"], "mcap counts");
    let total = meta["message_count"].as_u64().unwrap();
    let sum: u64 = meta["topics"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(sum, total);
    assert_eq!(seen["mcap"]["decoded"].as_u64(), Some(total));
    assert_eq!(seen["mcap_statistics"].as_u64(), Some(total));
    assert_eq!(seen["mcap_profile"], "ros2");
    assert_eq!(
        seen["mcap_encodings"],
        serde_json::json!([["ros2msg", "cdr"]])
    );
    // By hand: steps + 1 states an episode, an observation of each on every agent's topic, an
    // action of each step on every agent's topic.
    let topics = meta["topics"].as_object().unwrap();
    assert_eq!(topics.len() as u64, 3 + 2 * agents);
    for (t, n) in topics {
        let want = if t.ends_with("/action") {
            episodes * steps
        } else {
            episodes * (steps + 1)
        };
        assert_eq!(n.as_u64(), Some(want), "{t}");
    }
    assert_eq!(meta["types"]["/env/state"], "mcaa_msgs/msg/EnvState");
    assert_eq!(
        meta["types"]["/env/markers"],
        "visualization_msgs/msg/MarkerArray"
    );
    for e in 0..episodes {
        assert_eq!(
            seen["rosbags"]["final_step"][e.to_string()].as_u64(),
            Some(steps)
        );
    }
    // `bag info` tells the same counts.
    let info = mcaa(&["bag", "info", "--json", bag.to_str().unwrap()]);
    ok(&info, "bag info");
    let info = json(&info);
    assert_eq!(info["messages"].as_u64(), Some(total));
    for t in info["topics"].as_array().unwrap() {
        assert_eq!(t["count"], topics[t["name"].as_str().unwrap()]);
    }
    seen
}

/// The mean of the final team fitness the Python readers decoded, per episode.
fn mean_fitness(seen: &Value) -> f64 {
    let f = seen["rosbags"]["final_fitness"].as_object().unwrap();
    f.values().map(|v| v.as_f64().unwrap()).sum::<f64>() / f.len() as f64
}

#[test]
fn simulate_record_bags_open_in_rosbags_and_mcap_and_re_score() {
    let dir = common::temp_dir("bags-simulate");
    let bundle = crate::launch::bundle_file(&dir);
    // (scenario args, episodes, steps, agents)
    let cases: [(Vec<&str>, u64, u64, u64); 3] = [
        (vec!["--scenario", "loose", "--policy", "greedy"], 3, 60, 20),
        (
            vec!["--scenario", "tight-3", "--policy", "oracle"],
            2,
            60,
            20,
        ),
        (
            vec![
                "--scenario",
                "adapt",
                "--stage",
                "3",
                "--bundle",
                bundle.to_str().unwrap(),
            ],
            2,
            60,
            8,
        ),
    ];
    for (k, (args, episodes, steps, agents)) in cases.iter().enumerate() {
        let bag = dir.join(format!("bag{k}"));
        let n = episodes.to_string();
        let mut all = vec!["simulate", "--json", "--seed", "90", "--episodes", &n];
        all.extend(args.iter().copied());
        all.extend(["--record", bag.to_str().unwrap()]);
        let out = mcaa(&all);
        ok(&out, "simulate --record");
        let report = json(&out);
        let seen = check_outside(&bag, *episodes, *steps, *agents);
        // The fitness decoded outside is the one `simulate` reported.
        let mean = report["team_fitness"]["mean"].as_f64().unwrap();
        assert!((mean_fitness(&seen) - mean).abs() < 1e-6, "{k}: {mean}");
        assert_eq!(seen["metadata"]["custom"]["recorder"], "mcaa simulate");
        // eval re-scores every episode and agrees.
        let ev = mcaa(&["bag", "eval", "--json", bag.to_str().unwrap()]);
        ok(&ev, "bag eval");
        let ev = json(&ev);
        assert_eq!(ev["ok"], true);
        assert_eq!(ev["episodes"].as_array().unwrap().len() as u64, *episodes);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn launch_record_over_dds_equals_simulate_record_bit_for_bit() {
    let dir = common::temp_dir("bags-launch");
    let bundle = crate::launch::bundle_file(&dir);
    let b = bundle.to_str().unwrap();
    let (local, wire) = (dir.join("local"), dir.join("wire"));
    let common_args = ["--scenario", "loose", "--episodes", "2", "--seed", "41"];
    let mut sim = vec![
        "simulate",
        "--bundle",
        b,
        "--record",
        local.to_str().unwrap(),
    ];
    sim.extend(common_args);
    ok(&mcaa(&sim), "simulate --record");
    let domain = crate::domain::lease();
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "launch",
            "--bundle",
            b,
            "--agents",
            "host",
            "--step-timeout",
            "60",
        ])
        .args(common_args)
        .args(["--record", wire.to_str().unwrap()])
        .env("ROS_DOMAIN_ID", domain.env())
        .env("RUST_LOG", "info")
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .output()
        .unwrap();
    ok(&out, "launch --record");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("zero action"), "{err}");
    let seen = check_outside(&wire, 2, 60, 8);
    assert_eq!(seen["metadata"]["custom"]["recorder"], "mcaa launch");
    let (a, w) = (by_topic(&local), by_topic(&wire));
    assert_eq!(a.keys().collect::<Vec<_>>(), w.keys().collect::<Vec<_>>());
    // Who is active on each state (episode, step): an inactive agent's action is not compared
    // (in process it is zeroed, over DDS its node still answers; neither moves it).
    let mut active = BTreeMap::new();
    for s in Bag::open(&local)
        .unwrap()
        .read::<msgs::mcaa_msgs::EnvState>(msgs::topics::ENV_STATE)
        .unwrap()
    {
        for ag in &s.agents {
            active.insert((s.episode, s.step, ag.agent_id.clone()), ag.active);
        }
    }
    let mut compared = 0;
    for (topic, msgs) in &a {
        if topic.ends_with("/action") {
            // In-process: what the policy wrote; over DDS: what the agent node sent, clamped
            // into range. Same steps and stamps.
            let stamps = |v: &Vec<(u64, Vec<u8>)>| v.iter().map(|m| m.0).collect::<Vec<_>>();
            assert_eq!(stamps(msgs), stamps(&w[topic]), "{topic}");
            // And the data: the recorded in-process action, clamped, is the one sent over DDS.
            let agent = topic.trim_start_matches('/').trim_end_matches("/action");
            let species = agent.split('_').next().unwrap();
            assert_eq!(msgs.len(), 2 * 60, "{topic}");
            for ((_, l), (_, r)) in msgs.iter().zip(&w[topic]) {
                let l: msgs::mcaa_msgs::AgentAction = msgs::cdr::decode(l).unwrap();
                let r: msgs::mcaa_msgs::AgentAction = msgs::cdr::decode(r).unwrap();
                assert_eq!((&l.agent_id, l.step), (&r.agent_id, r.step), "{topic}");
                let episode = l.header.stamp.sec as u32 / 61;
                if !active[&(episode, l.step, l.agent_id.clone())] {
                    continue;
                }
                compared += 1;
                assert_eq!(
                    crate::launch::clamped(species, &l.data),
                    r.data,
                    "{topic}, step {}: the action over DDS is not this agent's",
                    l.step
                );
            }
        } else {
            assert!(
                msgs == &w[topic],
                "{topic}: the DDS run recorded other bytes"
            );
        }
    }
    assert!(compared > 2 * 60 * 8 / 2, "{compared} actions compared");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn replay_then_record_gives_every_message_back() {
    let dir = common::temp_dir("bags-replay");
    let (orig, again) = (dir.join("orig"), dir.join("again"));
    record_loose(&orig, 1, 5);
    let total = Bag::open(&orig).unwrap().message_count();
    let domain = crate::domain::lease();
    let recorder = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "record",
            "--out",
            again.to_str().unwrap(),
            "--duration",
            "60",
        ])
        .args(["--max-messages", &total.to_string()])
        .env("ROS_DOMAIN_ID", domain.env())
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .spawn()
        .unwrap();
    let replay = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "bag",
            "replay",
            orig.to_str().unwrap(),
            "--rate",
            "40",
            "--delay",
            "2",
        ])
        .env("ROS_DOMAIN_ID", domain.env())
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .output()
        .unwrap();
    ok(&replay, "bag replay");
    let rec = recorder.wait_with_output().unwrap();
    ok(&rec, "record");
    check_outside(&again, 1, 60, 20);
    let (a, b) = (by_topic(&orig), by_topic(&again));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (topic, msgs) in &a {
        assert!(msgs == &b[topic], "{topic}: replayed and recorded differ");
    }
    ok(
        &mcaa(&[
            "bag",
            "eval",
            again.to_str().unwrap(),
            "--scenario",
            "loose",
        ]),
        "eval",
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Messages in the complete chunks of a (cut) `.mcap`, counted by the `mcap` package.
fn complete_chunks(file: &Path) -> (u64, u64) {
    let out = Command::new(python())
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/python/complete_chunks.py"
        ))
        .arg(file)
        .output()
        .unwrap();
    ok(&out, "complete_chunks.py");
    let v = json(&out);
    (
        v["chunks"].as_u64().unwrap(),
        v["messages"].as_u64().unwrap(),
    )
}

fn mcap_of(dir: &Path) -> PathBuf {
    bags::mcap_file(dir).unwrap()
}

#[test]
fn a_killed_recording_is_recovered_with_nothing_lost_before_the_last_chunk() {
    let dir = common::temp_dir("bags-kill");
    let bag = dir.join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "simulate",
            "--scenario",
            "loose",
            "--episodes",
            "5000",
            "--seed",
            "3",
        ])
        .args(["--record", bag.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill it mid-write, once a few batches of episodes are in the file.
    let start = std::time::Instant::now();
    loop {
        let size = std::fs::read_dir(&bag)
            .ok()
            .and_then(|mut d| d.next())
            .and_then(|e| e.ok()?.metadata().ok())
            .map_or(0, |m| m.len());
        if size > 4_000_000 {
            break;
        }
        assert!(start.elapsed().as_secs() < 120, "the recording never grew");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
    child.wait().unwrap();
    assert!(!bag.join("metadata.yaml").exists());
    // Refused as it is, with the way out named.
    let info = mcaa(&["bag", "info", bag.to_str().unwrap()]);
    assert!(!info.status.success());
    let err = String::from_utf8_lossy(&info.stderr);
    assert!(
        err.contains("truncated") && err.contains("mcaa bag recover"),
        "{err}"
    );

    let (chunks, in_chunks) = complete_chunks(&mcap_of(&bag));
    assert!(chunks > 5, "{chunks} chunks");
    let rec = mcaa(&["bag", "recover", bag.to_str().unwrap()]);
    ok(&rec, "bag recover");
    let recovered = Bag::open(&bag).unwrap();
    let n = recovered.message_count();
    assert!(
        n >= in_chunks,
        "recovered {n} of the {in_chunks} in complete chunks"
    );
    assert!(bag.join("metadata.yaml").exists());
    assert!(mcap_of(&bag).with_extension("mcap.damaged").exists());
    // At most one chunk's worth (256 KiB of messages, about 200 of them here) past them.
    assert!(n - in_chunks < 400, "{n} vs {in_chunks}");

    // What it holds is exactly the start of the same recording left to finish.
    let mut last_episode = 0;
    recovered
        .for_each(|r| {
            if let Some(s) = r.decode::<msgs::mcaa_msgs::EnvState>() {
                last_episode = s.unwrap().episode;
            }
            Ok(())
        })
        .unwrap();
    let episodes = last_episode + 1;
    let full = dir.join("full");
    ok(
        &mcaa(&[
            "simulate",
            "--scenario",
            "loose",
            "--seed",
            "3",
            "--episodes",
            &episodes.to_string(),
            "--record",
            full.to_str().unwrap(),
        ]),
        "simulate --record (whole)",
    );
    let order = |b: &Bag| {
        let mut v = Vec::new();
        b.for_each(|r| {
            v.push((r.topic.to_string(), r.publish_time, r.data.to_vec()));
            Ok(())
        })
        .unwrap();
        v
    };
    let (got, want) = (order(&recovered), order(&Bag::open(&full).unwrap()));
    assert!(got.len() < want.len());
    let first = got.iter().zip(&want).position(|(a, b)| a != b);
    assert_eq!(
        first, None,
        "the recovered messages are not the recording's start"
    );
    // The outside readers open the recovered bag; eval flags only the cut last episode.
    let seen = read_in_python(&bag);
    assert_eq!(seen["rosbags"]["topics"], seen["metadata"]["topics"]);
    assert_eq!(seen["mcap"]["topics"], seen["metadata"]["topics"]);
    assert_eq!(seen["mcap"]["decoded"].as_u64(), Some(n));
    assert_eq!(seen["metadata"]["message_count"].as_u64(), Some(n));
    // kill -> recover -> eval: the cut last episode is reported as cut, not as a disagreement,
    // and eval succeeds; the episodes before it all check out.
    let ev = mcaa(&["bag", "eval", "--json", bag.to_str().unwrap()]);
    ok(&ev, "bag eval of the recovered bag");
    let ev = json(&ev);
    assert_eq!(ev["ok"], true, "{ev}");
    let eps = ev["episodes"].as_array().unwrap();
    assert_eq!(eps.len() as u32, episodes);
    for e in &eps[..eps.len() - 1] {
        assert_eq!(e["problems"], serde_json::json!([]), "{e}");
        assert_eq!(e["status"], "ok", "{e}");
        assert_eq!(e["states"], 61, "{e}");
    }
    let last = eps.last().unwrap();
    assert_eq!(last["problems"], serde_json::json!([]), "{last}");
    // The kill lands mid-episode unless it happened to stop right after a last state.
    let states = last["states"].as_u64().unwrap();
    let want = if states == 61 { "ok" } else { "cut" };
    assert_eq!(last["status"], want, "{last}");
    let table = mcaa(&["bag", "eval", bag.to_str().unwrap()]);
    ok(&table, "bag eval (table) of the recovered bag");
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(!text.contains("MISMATCH"), "{text}");
    if states < 61 {
        assert!(text.contains("CUT"), "{text}");
    }
    // A real disagreement in the cut episode still fails.
    let bad = dir.join("recovered-tampered");
    tampered(&bag, &bad, |s| {
        if s.episode == last_episode && s.step == 0 {
            s.team_fitness += 0.5;
        }
    });
    let ev = mcaa(&["bag", "eval", "--json", bad.to_str().unwrap()]);
    assert_eq!(ev.status.code(), Some(2));
    let ev = json(&ev);
    assert_eq!(
        ev["episodes"].as_array().unwrap().last().unwrap()["status"],
        "mismatch",
        "{ev}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_bags_are_refused_with_a_clear_message() {
    let dir = common::temp_dir("bags-bad");
    let good = dir.join("good");
    record_loose(&good, 1, 1);
    let empty_dir = dir.join("empty-dir");
    std::fs::create_dir_all(&empty_dir).unwrap();
    let empty_file = dir.join("empty.mcap");
    std::fs::write(&empty_file, b"").unwrap();
    let not_mcap = dir.join("notes.mcap");
    std::fs::write(&not_mcap, b"rosbag2_bagfile_information: {}\n").unwrap();
    let cut = dir.join("cut.mcap");
    let bytes = std::fs::read(mcap_of(&good)).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let png = dir.join("x.png");
    let cases: [(&Path, &str); 5] = [
        (&dir.join("missing"), "no such bag"),
        (&empty_dir, "empty"),
        (&empty_file, "empty"),
        (&not_mcap, "not an MCAP file"),
        (&cut, "truncated"),
    ];
    for (path, why) in cases {
        let p = path.to_str().unwrap();
        for args in [
            vec!["bag", "info", p],
            vec!["bag", "eval", p],
            vec!["bag", "render", p, "--out", png.to_str().unwrap()],
            vec!["bag", "replay", p, "--delay", "0"],
        ] {
            let out = mcaa(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(why), "{args:?}: {err}");
        }
    }
    assert!(!png.exists());
    // A bag is never written over another; a picture must be PNG or GIF.
    let again = mcaa(&[
        "simulate",
        "--scenario",
        "loose",
        "--episodes",
        "1",
        "--record",
        good.to_str().unwrap(),
    ]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("exists and is not empty"));
    let jpg = mcaa(&["bag", "render", good.to_str().unwrap(), "--out", "x.jpg"]);
    assert!(String::from_utf8_lossy(&jpg.stderr).contains(".png or .gif"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `src` rewritten message by message into `dst`, `edit` applied to every `/env/state`.
fn tampered(src: &Path, dst: &Path, edit: impl Fn(&mut msgs::mcaa_msgs::EnvState)) {
    let bag = Bag::open(src).unwrap();
    let mut w = bags::BagWriter::create(dst, Default::default(), bag.custom().clone()).unwrap();
    bag.for_each(|r| {
        let data = match r.decode::<msgs::mcaa_msgs::EnvState>() {
            Some(s) => {
                let mut s = s.unwrap();
                edit(&mut s);
                msgs::cdr::encode(&s).unwrap()
            }
            None => r.data.to_vec(),
        };
        let schema = String::new; // eval reads by type name: no schema text needed
        w.write_cdr(
            r.topic,
            r.type_name,
            schema,
            None,
            &data,
            Some(r.log_time),
            r.publish_time,
        )
    })
    .unwrap();
    w.finish().unwrap();
}

#[test]
fn eval_catches_a_tampered_score_and_a_moved_rover() {
    let dir = common::temp_dir("bags-eval");
    let good = dir.join("good");
    record_loose(&good, 2, 12);
    ok(
        &mcaa(&["bag", "eval", good.to_str().unwrap()]),
        "eval of an untouched bag",
    );
    // A last state claiming more than was scored.
    let inflated = dir.join("inflated");
    tampered(&good, &inflated, |s| {
        if s.episode == 1 && s.step == 60 {
            s.team_fitness += 0.5;
        }
    });
    // A rover moved away from the POI it captured with (scores and all else left as they were).
    let moved = dir.join("moved");
    tampered(&good, &moved, |s| {
        if s.episode == 0 {
            for a in s.agents.iter_mut().filter(|a| a.species == 0) {
                a.x = (a.x + 40.0) % 50.0;
            }
        }
    });
    for (bag, episode) in [(&inflated, 1), (&moved, 0)] {
        let out = mcaa(&["bag", "eval", "--json", bag.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2));
        let v = json(&out);
        assert_eq!(v["ok"], false);
        for e in v["episodes"].as_array().unwrap() {
            let bad = !e["problems"].as_array().unwrap().is_empty();
            assert_eq!(bad, e["episode"] == episode, "{e}");
        }
        let table = mcaa(&["bag", "eval", bag.to_str().unwrap()]);
        assert!(String::from_utf8_lossy(&table.stdout).contains("MISMATCH"));
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn render_draws_the_recorded_episode_as_png_and_gif() {
    let dir = common::temp_dir("bags-render");
    let bag = dir.join("bag");
    record_loose(&bag, 2, 7);
    let (png, gif) = (dir.join("ep.png"), dir.join("ep.gif"));
    let b = bag.to_str().unwrap();
    ok(
        &mcaa(&[
            "bag",
            "render",
            b,
            "--episode",
            "1",
            "--out",
            png.to_str().unwrap(),
        ]),
        "png",
    );
    ok(
        &mcaa(&[
            "bag",
            "render",
            b,
            "--out",
            gif.to_str().unwrap(),
            "--frame-ms",
            "100",
        ]),
        "gif",
    );
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (980, 720));
    // Every species and the captured ring are drawn in their colours.
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    let rgb = |c: msgs::std_msgs::ColorRGBA| {
        [
            (c.r * 255.0) as u8,
            (c.g * 255.0) as u8,
            (c.b * 255.0) as u8,
        ]
    };
    for (name, c) in [
        ("rover", msgs::markers::ROVER),
        ("drone", msgs::markers::DRONE),
        ("comms", msgs::markers::COMMS),
        ("captured", msgs::markers::CAPTURED),
    ] {
        let n = count(rgb(c));
        assert!(n > 50, "{name}: {n} pixels");
    }
    // The GIF: one frame a state (61), then the last held for 2 s (20 frames of 100 ms).
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts.read_info(std::fs::File::open(&gif).unwrap()).unwrap();
    let mut frames = 0;
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!(f.delay, 10); // hundredths of a second
        frames += 1;
    }
    assert_eq!(frames, 61 + 20);
    assert_eq!((d.width(), d.height()), (980, 720));
    let missing = mcaa(&[
        "bag",
        "render",
        b,
        "--episode",
        "9",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no episode 9"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `/clock` is simulation time: state t of episode e at e (steps + 1) + t seconds, over a
/// whole episode and across episodes, and each `/env/state` is stamped with the clock it goes
/// out with.
#[test]
fn clock_counts_steps_within_and_across_episodes() {
    let dir = common::temp_dir("bags-clock");
    let bag = dir.join("bag");
    record_loose(&bag, 3, 8);
    let b = Bag::open(&bag).unwrap();
    let clocks: Vec<msgs::rosgraph_msgs::Clock> = b.read(msgs::topics::CLOCK).unwrap();
    let states: Vec<msgs::mcaa_msgs::EnvState> = b.read(msgs::topics::ENV_STATE).unwrap();
    let want: Vec<(i32, u32)> = (0..3)
        .flat_map(|e| (0..=60).map(move |t| (e * 61 + t, 0)))
        .collect();
    let got: Vec<(i32, u32)> = clocks
        .iter()
        .map(|c| (c.clock.sec, c.clock.nanosec))
        .collect();
    assert_eq!(got, want);
    assert_eq!(states.len(), want.len());
    for (s, c) in states.iter().zip(&clocks) {
        assert_eq!(
            s.header.stamp, c.clock,
            "episode {} step {}",
            s.episode, s.step
        );
        assert_eq!(
            s.header.stamp.sec as u32,
            s.episode * 61 + s.step,
            "episode {} step {}",
            s.episode,
            s.step
        );
    }
    // Logged on the simulation clock too, so `ros2 bag play` (which paces by log time) plays
    // the episodes as they ran, a second a state, and not in the burst they were written in.
    let mut clock_logs = Vec::new();
    b.for_each(|r| {
        assert_eq!(
            r.log_time, r.publish_time,
            "{} logged off its time",
            r.topic
        );
        if r.topic == msgs::topics::CLOCK {
            clock_logs.push(r.log_time);
        }
        Ok(())
    })
    .unwrap();
    let want_ns: Vec<u64> = want
        .iter()
        .map(|&(s, _)| s as u64 * 1_000_000_000)
        .collect();
    assert_eq!(clock_logs, want_ns);
    std::fs::remove_dir_all(&dir).ok();
}

/// `bag replay` is paced by simulation time: a 60-second episode at rate 12 takes 5 s. Checked
/// as a lower bound only (a loaded machine is slower, never faster): at least 4 s.
#[test]
fn replay_takes_the_recorded_duration_over_the_rate() {
    let dir = common::temp_dir("bags-pace");
    let bag = dir.join("bag");
    record_loose(&bag, 1, 6);
    let domain = crate::domain::lease();
    let start = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "bag",
            "replay",
            bag.to_str().unwrap(),
            "--rate",
            "12",
            "--delay",
            "0",
        ])
        .env("ROS_DOMAIN_ID", domain.env())
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .output()
        .unwrap();
    let took = start.elapsed();
    ok(&out, "bag replay");
    assert!(
        took >= std::time::Duration::from_secs(4),
        "60 s of simulation time at rate 12 replayed in {took:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `bag render` on pixels, on a recorded bag whose states are rewritten so that only rover_0
/// is anywhere to be seen (everything else parked in the bottom-right corner): in episode 0 it
/// drives along the top band, left to right, active; in episode 1 along the lower band, and is
/// inactive on its last state. The PNG shows the episode asked for (the first by default), its
/// last state (not its first), y up (the top band is drawn in the top of the picture), the trail
/// behind the rover, and an inactive rover faded.
#[test]
fn render_shows_the_episode_its_last_state_y_up_trails_and_fading() {
    let dir = common::temp_dir("bags-render-px");
    let (orig, bag) = (dir.join("orig"), dir.join("bag"));
    record_loose(&orig, 2, 7);
    let world = env_sim::Scenario::load("loose").unwrap().world;
    let (w, h) = (world.width, world.height);
    // Rover_0's path in episode e: from A to B, y = 0.8 h (episode 0) or 0.3 h (episode 1).
    let band = |e: u32| if e == 0 { 0.8 * h } else { 0.3 * h };
    let at = |e: u32, t: u32| (0.2 * w + 0.5 * w * t as f32 / 60.0, band(e));
    tampered(&orig, &bag, |s| {
        for a in s.agents.iter_mut() {
            if a.agent_id == "rover_0" {
                (a.x, a.y) = at(s.episode, s.step);
                a.radius = 0.5;
                a.active = !(s.episode == 1 && s.step == 60);
            } else {
                (a.x, a.y, a.radius) = (0.92 * w, 0.06 * h, 0.5);
            }
        }
        for p in s.pois.iter_mut() {
            (p.x, p.y) = (0.92 * w, 0.06 * h);
        }
    });
    let draw = |episode: Option<&str>, name: &str| {
        let png = dir.join(name);
        let mut args = vec![
            "bag",
            "render",
            bag.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ];
        if let Some(e) = episode {
            args.extend(["--episode", e]);
        }
        ok(&mcaa(&args), "bag render");
        image::open(&png).unwrap().to_rgb8()
    };
    // The world's pixel of (x, y): 20 px of margin, 680 px for the larger side, y up.
    let scale = 680.0 / w.max(h) as f64;
    let px = |(x, y): (f32, f32)| {
        (
            20 + (x as f64 * scale).round() as u32,
            20 + ((h - y) as f64 * scale).round() as u32,
        )
    };
    let rover = [242u8, 140, 25];
    let ground = [246u8, 246, 240];
    // Strictly between the ground and the rover's colour in every channel that differs: a blend.
    let blend = |c: [u8; 3]| {
        c != ground
            && c != rover
            && (0..3).all(|k| c[k] >= ground[k].min(rover[k]) && c[k] <= ground[k].max(rover[k]))
    };
    let first = draw(None, "first.png");
    let second = draw(Some("1"), "second.png");
    let pixel = |img: &image::RgbImage, p: (u32, u32)| img.get_pixel(p.0, p.1).0;
    // Episode 0 by default: the rover, active, on its last position (B), solid.
    assert_eq!(
        pixel(&first, px(at(0, 60))),
        rover,
        "episode 0's last state, at B"
    );
    // Its first position is no rover (the last state is shown), only the trail's start.
    assert_ne!(
        pixel(&first, px(at(0, 0))),
        rover,
        "the first state drawn, not the last"
    );
    // Y up: the top band is in the picture's top; its mirror image is bare ground.
    let (bx, by) = at(0, 60);
    assert!(px((bx, by)).1 < 20 + (340.0 * h as f64 / w.max(h) as f64) as u32);
    assert_eq!(
        pixel(&first, px((bx, h - by))),
        ground,
        "y is drawn upside down"
    );
    // The trail: halfway along the path, a faint line of the rover's colour.
    let mid = at(0, 30);
    let trail = pixel(&first, px(mid));
    assert!(blend(trail), "no trail at {mid:?}: {trail:?}");
    // Nothing of episode 1 in episode 0's picture.
    assert_eq!(
        pixel(&first, px(at(1, 60))),
        ground,
        "episode 1 drawn into episode 0"
    );
    assert_eq!(
        pixel(&first, px(at(1, 30))),
        ground,
        "episode 1's trail in episode 0"
    );
    // --episode 1: the lower band, and the rover inactive on its last state: faded, not solid.
    assert_eq!(
        pixel(&second, px(at(0, 60))),
        ground,
        "episode 0 drawn for --episode 1"
    );
    let faded = pixel(&second, px(at(1, 60)));
    assert!(
        blend(faded),
        "an inactive rover is drawn faded, not {faded:?}"
    );
    assert!(blend(pixel(&second, px(at(1, 30)))), "episode 1's trail");
    std::fs::remove_dir_all(&dir).ok();
}
