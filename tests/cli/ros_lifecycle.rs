//! Processes of the ROS side stop cleanly: an agent on SIGTERM, `mcaa launch` on Ctrl-C with
//! every agent it started; `mcaa train --ros` publishes its progress.

use crate::common;
use msgs::mcaa_msgs::TrainingProgress;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn wait_exit(child: &mut std::process::Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Some(s) = child.try_wait().unwrap() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

fn signal(child: &std::process::Child, sig: libc::c_int) {
    // SAFETY: a signal to a child of this test that has not been reaped.
    unsafe { libc::kill(child.id() as libc::pid_t, sig) };
}

/// The child's stderr, line by line, read on a thread of its own (the pipe never fills).
fn stderr_lines(child: &mut std::process::Child) -> std::sync::mpsc::Receiver<String> {
    use std::io::BufRead;
    let err = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for l in std::io::BufReader::new(err).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    rx
}

#[test]
fn an_agent_stops_cleanly_on_sigterm() {
    let dir = common::temp_dir("agent-sigterm");
    let bundle = crate::launch::bundle_file(&dir);
    let domain = crate::domain::lease();
    let mut agent = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args(["agent", "--bundle", bundle.to_str().unwrap()])
        .env("ROS_DOMAIN_ID", domain.env())
        .env("RUST_LOG", "info,rustdds=off,ros2_client=error")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Signalled once it says it serves (its signal handlers are in place by then), not after a
    // guess at how long starting takes.
    let lines = stderr_lines(&mut agent);
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut seen = Vec::new();
    while !seen.iter().any(|l: &String| l.contains("serving")) {
        let left = deadline.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left) {
            Ok(l) => seen.push(l),
            Err(_) => panic!("no \"serving\" line within 60 s: {seen:?}"),
        }
    }
    signal(&agent, libc::SIGTERM);
    let status = wait_exit(&mut agent, Duration::from_secs(5)).expect("stopped within 5 s");
    assert!(status.success(), "{status:?}");
    seen.extend(lines.iter());
    assert!(seen.iter().any(|l| l.contains("stopped")), "{seen:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn launch_interrupted_stops_every_agent_it_started() {
    let dir = common::temp_dir("launch-sigint");
    let bundle = crate::launch::bundle_file(&dir);
    let b = bundle.to_str().unwrap().to_string();
    let domain = crate::domain::lease();
    let mut launch = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "launch",
            "--scenario",
            "loose",
            "--bundle",
            &b,
            "--episodes",
            "100000",
        ])
        .env("ROS_DOMAIN_ID", domain.env())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let agents = || {
        let o = Command::new("pgrep")
            .args(["-f", &format!("agent --bundle {b}")])
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).lines().count()
    };
    // Running: 8 agent processes.
    let start = Instant::now();
    while agents() < 8 && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(agents(), 8);
    std::thread::sleep(Duration::from_millis(500));
    signal(&launch, libc::SIGINT);
    let status = wait_exit(&mut launch, Duration::from_secs(10)).expect("launch stopped");
    assert!(!status.success(), "an interrupted launch reports it");
    let err = String::from_utf8_lossy(&launch.wait_with_output().unwrap().stderr).into_owned();
    assert!(err.contains("interrupted"), "{err}");
    assert_eq!(agents(), 0, "agents left running");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn train_takes_ros_arguments_only_with_ros() {
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args(["train", "--scenario", "loose", "--out", "/nonexistent/run"])
        .args(["--ros-args", "-r", "__ns:=/lab"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("runs with --ros only"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn train_publishes_its_progress_on_ros() {
    let dir = common::temp_dir("train-ros");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, crate::train::TINY).unwrap();
    let domain = crate::domain::lease();
    let ctx = domain.context();
    let mut node = nodes::topics::new_node(&ctx, "/", "progress_probe").unwrap();
    // The learner node takes rcl's command line: its topic remapped.
    let sub = nodes::topics::subscription::<TrainingProgress>(&mut node, "/lab/progress").unwrap();
    let mut train = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "train",
            "--scenario",
            "loose",
            "--config",
            cfg.to_str().unwrap(),
        ])
        .args([
            "--out",
            dir.join("run").to_str().unwrap(),
            "--iterations",
            "2",
            "--seed",
            "7",
            "--ros",
        ])
        .args(["--ros-args", "-r", "/learner/progress:=/lab/progress"])
        .env("ROS_DOMAIN_ID", domain.env())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read while it runs: a reader may drop what a writer that is gone had sent.
    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        while let Ok(Some((m, _))) = sub.take() {
            got.push(m);
        }
        if let Some(s) = train.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "train did not finish");
        std::thread::sleep(Duration::from_millis(10));
    };
    assert!(status.success(), "{:?}", train.wait_with_output().unwrap());
    // Discovery may miss the first step's message; the second one arrives.
    let last = got.last().expect("no /learner/progress received");
    assert_eq!(last.iteration, 2);
    assert_eq!(last.species, ["rover", "drone", "comms"]);
    assert!((last.mu.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    let metrics = std::fs::read_to_string(dir.join("run/metrics.jsonl")).unwrap();
    let m: serde_json::Value = serde_json::from_str(metrics.lines().last().unwrap()).unwrap();
    assert_eq!(
        last.best_team_fitness,
        m["best_team_fitness"].as_f64().unwrap()
    );
    assert_eq!(
        last.archive_sizes[0] as u64,
        m["archive_rover"].as_u64().unwrap()
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `mcaa record --topics`: records the topics named that it knows the type of (`/env/state`,
/// `/learner/progress`), not those not named (`/clock`), skips a named topic of an unknown type
/// (`/chatter`), and on Ctrl-C (SIGINT) finishes a bag that `bag info` opens, with what it
/// said it recorded.
#[test]
fn record_takes_the_named_topics_skips_unknown_types_and_finishes_on_sigint() {
    #[derive(serde::Serialize, Clone)]
    struct Unknown {
        text: String,
    }
    let dir = common::temp_dir("record-topics");
    let bag = dir.join("bag");
    let domain = crate::domain::lease();
    let ctx = domain.context();
    let mut node = nodes::topics::new_node(&ctx, "/", "record_probe").unwrap();
    let progress =
        nodes::topics::publisher::<TrainingProgress>(&mut node, nodes::topics::LEARNER_PROGRESS)
            .unwrap();
    let state =
        nodes::topics::publisher::<msgs::mcaa_msgs::EnvState>(&mut node, nodes::topics::ENV_STATE)
            .unwrap();
    let clock =
        nodes::topics::publisher::<msgs::rosgraph_msgs::Clock>(&mut node, nodes::topics::CLOCK)
            .unwrap();
    let chatter_topic = node
        .create_topic(
            &ros2_client::Name::parse("/chatter").unwrap(),
            ros2_client::MessageTypeName::new("mcaa_test", "Unknown"),
            &nodes::topics::qos(),
        )
        .unwrap();
    let chatter = node
        .create_publisher::<Unknown>(&chatter_topic, None)
        .unwrap();
    let mut rec = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "record",
            "--out",
            bag.to_str().unwrap(),
            "--duration",
            "120",
        ])
        .args(["--topics", "/env/state", "/learner/progress", "/chatter"])
        .env("ROS_DOMAIN_ID", domain.env())
        .env("RUST_LOG", "info,rustdds=off,ros2_client=error")
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let lines = stderr_lines(&mut rec);
    let mut seen: Vec<String> = Vec::new();
    let has = |seen: &[String], topic: &str, what: &str| {
        seen.iter().any(|l| l.contains(topic) && l.contains(what))
    };
    // Publish until the recorder has subscribed the two topics and said it skips the third,
    // then a while longer (its readers match), then stop it.
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut done_at: Option<Instant> = None;
    let mut step = 0u32;
    while done_at.is_none_or(|t| t.elapsed() < Duration::from_secs(2)) {
        assert!(
            Instant::now() < deadline,
            "the recorder never subscribed: {seen:?}"
        );
        let _ = progress.publish(TrainingProgress {
            iteration: step,
            ..Default::default()
        });
        let _ = state.publish(msgs::mcaa_msgs::EnvState {
            step,
            ..Default::default()
        });
        let _ = clock.publish(msgs::rosgraph_msgs::Clock::default());
        let _ = chatter.publish(Unknown {
            text: "hello".into(),
        });
        step += 1;
        std::thread::sleep(Duration::from_millis(20));
        seen.extend(lines.try_iter());
        if done_at.is_none()
            && has(&seen, "/env/state", "recording")
            && has(&seen, "/learner/progress", "recording")
            && has(&seen, "/chatter", "not recordable: skipped")
        {
            done_at = Some(Instant::now());
        }
    }
    signal(&rec, libc::SIGINT);
    let status = wait_exit(&mut rec, Duration::from_secs(20)).expect("record stopped on SIGINT");
    seen.extend(lines.iter());
    assert!(status.success(), "{status:?}: {seen:?}");
    let said = seen
        .iter()
        .find(|l| l.starts_with("recorded "))
        .unwrap_or_else(|| panic!("{seen:?}"));
    let info = common::mcaa(&["bag", "info", "--json", bag.to_str().unwrap()]);
    assert!(
        info.status.success(),
        "{}",
        String::from_utf8_lossy(&info.stderr)
    );
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    let mut topics: Vec<(String, String, u64)> = info["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            (
                t["name"].as_str().unwrap().to_string(),
                t["type"].as_str().unwrap().to_string(),
                t["count"].as_u64().unwrap(),
            )
        })
        .collect();
    topics.sort();
    let names: Vec<&str> = topics.iter().map(|t| t.0.as_str()).collect();
    assert_eq!(names, ["/env/state", "/learner/progress"], "{topics:?}");
    assert_eq!(topics[1].1, "mcaa_msgs/msg/TrainingProgress");
    assert!(topics.iter().all(|t| t.2 > 10), "{topics:?}");
    let total = info["messages"].as_u64().unwrap();
    assert!(
        said.starts_with(&format!("recorded {total} messages on 2 topics")),
        "{said}"
    );
    // The progress recorded is what was published, in order.
    let b = bags::Bag::open(&bag).unwrap();
    let got: Vec<TrainingProgress> = b.read(nodes::topics::LEARNER_PROGRESS).unwrap();
    assert!(got.windows(2).all(|w| w[1].iteration == w[0].iteration + 1));
    std::fs::remove_dir_all(&dir).ok();
}
