//! `mcaa fleet` driving `mcaa fleet-sim`'s kinematic robots over DDS in wall time: the whole
//! team of `loose` through a recorded episode that `bag eval` scores, a robot that dies mid-run
//! stopped and counted inactive, and bad input refused before anything moves.

use crate::common;
use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};

/// `examples/fleet/loose-lab.yaml`, faster: a step every 0.25 s (15 s an episode) on bases that
/// move 3 m/s; comms0 and drone0 located by motion capture (`PoseStamped`), the rest by odometry.
fn fast_lab(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/fleet/loose-lab.yaml"
    ))
    .unwrap()
    .replace("step_period: 0.4", "step_period: 0.25")
    .replace("linear: 1.5", "linear: 3.0")
    .replace(
        "slot: comms_0, base: unicycle }",
        "slot: comms_0, base: unicycle, pose_source: mocap }",
    )
    .replace(
        "slot: drone_0, base: holonomic }",
        "slot: drone_0, base: holonomic, pose_source: mocap }",
    );
    assert_eq!(text.matches("pose_source: mocap").count(), 2);
    let path = dir.join("lab.yaml");
    std::fs::write(&path, text).unwrap();
    path
}

/// `mcaa fleet-sim` on `file` in `domain` (localhost discovery), with `args`; its stdout piped
/// when `read_stdout`.
fn fleet_sim(file: &Path, domain: &str, args: &[&str], read_stdout: bool) -> Child {
    fleet_sim_command(file, domain, args)
        .stdout(if read_stdout {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

fn fleet_sim_command(file: &Path, domain: &str, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mcaa"));
    c.args(["fleet-sim", "--fleet", file.to_str().unwrap()])
        .args(args)
        .env("ROS_DOMAIN_ID", domain)
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .env_remove("ROS_STATIC_PEERS")
        .env_remove("ROS_SECURITY_ENABLE");
    c
}

/// The JSON summary of a `mcaa fleet --json` run that played its 60 steps.
fn played_whole_episode(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["steps"], 60, "{summary}");
    summary
}

/// `mcaa fleet --policy greedy` on `file` in `domain`, with `args`, to its end; then `sim` is
/// stopped.
fn greedy_fleet(file: &Path, domain: &str, args: &[&str], sim: Child) -> Output {
    greedy_fleet_with(greedy_fleet_command(file, domain, args), sim)
}

fn greedy_fleet_command(file: &Path, domain: &str, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mcaa"));
    c.args([
        "fleet",
        "--fleet",
        file.to_str().unwrap(),
        "--policy",
        "greedy",
    ])
    .args(args)
    .env("ROS_DOMAIN_ID", domain)
    .env_remove("ROS_SECURITY_ENABLE");
    c
}

fn greedy_fleet_with(mut fleet: Command, mut sim: Child) -> Output {
    let out = fleet.output().unwrap();
    let _ = sim.kill();
    let _ = sim.wait();
    out
}

/// greedy on `file` (episode seed 31) driving `fleet-sim` (with `sim_args` besides the seed and a
/// 60 s run), recorded to `dir/run.bag`: the run's JSON summary, its standard error, and the
/// bag's episode as `bag eval` scores it, which must be whole and the run's own figure.
fn recorded_greedy_run(
    dir: &Path,
    file: &Path,
    domain: &crate::domain::Domain,
    sim_args: &[&str],
) -> (Value, String, Value) {
    let mut args = vec!["--seed", "31", "--duration", "60"];
    args.extend_from_slice(sim_args);
    let sim = fleet_sim(file, &domain.env(), &args, false);
    let bag = dir.join("run.bag");
    let out = greedy_fleet(
        file,
        &domain.env(),
        &["--seed", "31", "--json", "--record", bag.to_str().unwrap()],
        sim,
    );
    let summary = played_whole_episode(&out);
    let eval = common::mcaa(&["bag", "eval", bag.to_str().unwrap(), "--json"]);
    assert!(
        eval.status.success(),
        "{}",
        String::from_utf8_lossy(&eval.stderr)
    );
    let eval: Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert_eq!(eval["ok"], true, "{eval}");
    let ep = eval["episodes"][0].clone();
    assert_eq!(ep["states"], 61);
    let fitness = ep["recomputed"].as_f64().unwrap();
    assert!((fitness - summary["team_fitness"].as_f64().unwrap()).abs() < 1e-6);
    (
        summary,
        String::from_utf8_lossy(&out.stderr).into_owned(),
        ep,
    )
}

#[test]
fn greedy_drives_the_wall_time_fleet_through_a_recorded_episode_and_a_dead_robot_stops() {
    let dir = common::temp_dir("fleet-greedy");
    // Commands as TwistStamped (Nav2's default in Jazzy) here; the rclpy test takes Twist.
    let file = fast_lab(&dir);
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("command: twist\n"));
    std::fs::write(
        &file,
        text.replace("command: twist\n", "command: twist_stamped\n"),
    )
    .unwrap();
    let domain = crate::domain::lease();
    // The recording scores as it ran, state by state.
    let (summary, _, ep) = recorded_greedy_run(&dir, &file, &domain, &["--kill", "rover3@5"]);
    // Separation in wall time is logged, not yet promised: at 3 m/s a pose 20 ms old is 6 cm
    // behind, more than this arena's 2 cm (see docs/FLEET.md).
    eprintln!("separation: {summary}");
    // The step period held in wall time (the loop sleeps to its ticks).
    let period = summary["step_period_measured"].as_f64().unwrap();
    assert!((period - 0.25).abs() < 0.0125, "{summary}");
    // rover3 died at 5 s: the watchdog halted it, and the team counts it inactive.
    assert!(summary["watchdog_halts"].as_u64().unwrap() > 0, "{summary}");
    let fitness = ep["recomputed"].as_f64().unwrap();
    // A team that plays: well above the random team's 57 on loose, with one rover lost.
    assert!(fitness > 120.0, "{fitness}");
}

#[test]
fn poses_in_the_wrong_frame_are_refused_and_the_fleet_never_starts() {
    let dir = common::temp_dir("fleet-frame");
    let file = fast_lab(&dir);
    let domain = crate::domain::lease();
    let sim = fleet_sim(
        &file,
        &domain.env(),
        &["--duration", "30", "--wrong-frame", "rover2"],
        false,
    );
    let log = dir.join("commands.jsonl");
    let out = greedy_fleet(
        &file,
        &domain.env(),
        &[
            "--start-timeout",
            "4",
            "--command-log",
            log.to_str().unwrap(),
        ],
        sim,
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("rover2: refused a pose in frame `odom`: the fleet's frame is `map`"),
        "{err}"
    );
    assert!(err.contains("no pose within 4 s from: rover2"), "{err}");
    // No robot was ever commanded to move.
    let log = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(
        log.lines()
            .all(|l| l.contains("\"linear\":[0.0,0.0]") && l.contains("\"angular\":0.0")),
        "a command that moved: {}",
        log.lines().find(|l| !l.contains("[0.0,0.0]")).unwrap_or("")
    );
}

#[test]
fn a_fleet_whose_slots_are_not_the_teams_or_a_bad_file_is_refused_before_anything_moves() {
    let dir = common::temp_dir("fleet-refusals");
    let file = fast_lab(&dir);
    let text = std::fs::read_to_string(&file).unwrap();
    // The fleet file `text` with `from` replaced by `to`, refused with `reason` in its error.
    let refused = |name: &str, from: &str, to: &str, reason: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text.replace(from, to)).unwrap();
        let out = common::mcaa(&[
            "fleet",
            "--fleet",
            path.to_str().unwrap(),
            "--policy",
            "greedy",
        ]);
        assert!(!out.status.success(), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(reason), "{name}: {err}");
    };
    refused(
        "short.yaml",
        "  - { name: comms3, slot: comms_3, base: unicycle }\n",
        "",
        "slots without a robot [comms_3]",
    );
    refused(
        "bad.yaml",
        "step_period: 0.25",
        "step_period: -1",
        "field `step_period`",
    );
}

/// One robot of the fleet is an rclpy node (Fast DDS) beside `fleet-sim`'s 19 (RustDDS): the
/// fleet drives it through the whole episode, and every command it received is the one the
/// fleet sent it, bit for bit and in order. Mid-run it calls the fleet's emergency stop
/// (`std_srvs/SetBool`), and every robot is sent zero until it releases it.
#[test]
fn an_rclpy_robot_on_fast_dds_is_driven_by_the_fleet_with_the_commands_the_fleet_sent() {
    let dir = common::temp_dir("fleet-rclpy");
    let file = fast_lab(&dir);
    let py = crate::rclpy_peer::rclpy_python();
    let domain = crate::domain::lease();
    let mut sim = fleet_sim(
        &file,
        &domain.env(),
        &["--seed", "32", "--duration", "120", "--except", "rover0"],
        true,
    );
    let mut line = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(sim.stdout.take().unwrap()),
        &mut line,
    )
    .unwrap();
    let start: Value = serde_json::from_str(&line).unwrap();
    assert_eq!(start["name"], "rover0");
    let mut robot = Command::new(&py);
    robot
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/rclpy_fleet_robot.py"
        ))
        .args([
            "--ros-args",
            "-p",
            "name:=rover0",
            "-p",
            "print_commands:=true",
        ])
        .args([
            "-p",
            "duration:=90.0",
            "-p",
            "estop_at:=4.0",
            "-p",
            "release_at:=6.0",
        ])
        .args(["-p", &format!("x:={:?}", start["x"].as_f64().unwrap())])
        .args(["-p", &format!("y:={:?}", start["y"].as_f64().unwrap())])
        .args(["-p", &format!("yaw:={:?}", start["yaw"].as_f64().unwrap())])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    crate::rclpy_peer::fast_dds_loopback(&mut robot, &domain.env());
    let robot = robot.spawn().unwrap();
    let log = dir.join("commands.jsonl");
    let out = greedy_fleet(
        &file,
        &domain.env(),
        &[
            "--seed",
            "32",
            "--json",
            "--start-timeout",
            "60",
            "--command-log",
            log.to_str().unwrap(),
        ],
        sim,
    );
    // Stop the robot as Ctrl-C would: it prints what it received and where it ended.
    unsafe { libc::kill(robot.id() as i32, libc::SIGINT) };
    let robot = robot.wait_with_output().unwrap();
    played_whole_episode(&out);
    let command = |v: &Value| -> (u64, u64, u64) {
        let l = v["linear"].as_array().unwrap();
        (
            l[0].as_f64().unwrap().to_bits(),
            l[1].as_f64().unwrap().to_bits(),
            v["angular"].as_f64().unwrap().to_bits(),
        )
    };
    // The commands before the team started (every robot's first pose) may go before the rclpy
    // robot's subscription matched; those of the episode must all come.
    let mut playing_sent = 0usize;
    let sent: Vec<(u64, u64, u64)> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|v| v["robot"] == "rover0")
        .map(|v| (v["playing"] == true, command(&v)))
        .collect::<Vec<_>>()
        .into_iter()
        .map(|(playing, c)| {
            playing_sent += playing as usize;
            c
        })
        .collect();
    let text = String::from_utf8_lossy(&robot.stdout);
    let lines: Vec<Value> = text
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    let received: Vec<(u64, u64, u64)> = lines
        .iter()
        .filter(|v| v.get("linear").is_some())
        .map(command)
        .collect();
    let done = lines
        .iter()
        .find(|v| v.get("done").is_some())
        .unwrap_or_else(|| panic!("{text}\n{}", String::from_utf8_lossy(&robot.stderr)));
    // Every command of the episode came (reliable, in order).
    assert!(
        received.len() >= playing_sent,
        "received {} of {} sent, {playing_sent} of them in the episode",
        received.len(),
        sent.len()
    );
    let mut it = sent.iter();
    for (k, c) in received.iter().enumerate() {
        assert!(
            it.any(|s| s == c),
            "command {k} received {c:?} was not sent in that order"
        );
    }
    assert!(
        sent.iter().filter(|c| c.0 != 0.0f64.to_bits()).count() > 50,
        "rover0 was driven"
    );
    // The emergency stop: both calls answered, and a stretch of the episode's ticks with every
    // robot sent zero, of about the 2 s between them (a tick is 50 ms).
    let answers: Vec<&Value> = lines.iter().filter(|v| v.get("estop").is_some()).collect();
    assert_eq!(answers.len(), 2, "{text}");
    assert!(answers.iter().all(|a| a["success"] == true), "{answers:?}");
    let mut ticks: Vec<(f64, bool)> = Vec::new();
    for v in std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|v| v["playing"] == true)
    {
        let t = v["t"].as_f64().unwrap();
        let zero = command(&v) == (0.0f64.to_bits(), 0.0f64.to_bits(), 0.0f64.to_bits());
        match ticks.last_mut() {
            Some((last, all)) if *last == t => *all &= zero,
            _ => ticks.push((t, zero)),
        }
    }
    let (mut longest, mut run) = (0usize, 0usize);
    for &(_, all_zero) in &ticks {
        run = if all_zero { run + 1 } else { 0 };
        longest = longest.max(run);
    }
    assert!(
        (30..=60).contains(&longest),
        "{longest} ticks with every robot stopped"
    );
    let end = done["pose"].as_array().unwrap();
    let moved = (end[0].as_f64().unwrap() - start["x"].as_f64().unwrap())
        .hypot(end[1].as_f64().unwrap() - start["y"].as_f64().unwrap());
    assert!(moved > 0.1, "the rclpy robot moved {moved} m");
}

/// On the default discovery range (localhost) every UDP socket of an mcaa node is bound to
/// loopback or to the discovery multicast group, never to all interfaces: no other host can
/// send it a datagram (`ss -uapn`, as a user would check).
#[test]
fn on_localhost_every_socket_is_bound_to_loopback() {
    let dir = common::temp_dir("fleet-sockets");
    let file = fast_lab(&dir);
    let domain = crate::domain::lease();
    let mut sim = fleet_sim(&file, &domain.env(), &["--duration", "20"], false);
    let pid = format!("pid={},", sim.id());
    let mut bound: Vec<String> = Vec::new();
    let start = std::time::Instant::now();
    // The participant opens its sockets as it starts: wait until the user-traffic ones are up.
    while start.elapsed() < std::time::Duration::from_secs(10) {
        let ss = Command::new("ss")
            .args(["-uapn"])
            .output()
            .expect("ss (iproute2)");
        bound = String::from_utf8_lossy(&ss.stdout)
            .lines()
            .filter(|l| l.contains(&pid))
            .map(|l| l.split_whitespace().nth(3).unwrap_or("").to_string())
            .collect();
        if bound.len() >= 5 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let _ = sim.kill();
    let _ = sim.wait();
    assert!(bound.len() >= 5, "sockets of the fleet-sim: {bound:?}");
    for local in &bound {
        assert!(
            local.starts_with("127.0.0.1:") || local.starts_with("239.255.0.1:"),
            "a socket bound to {local}: {bound:?}"
        );
    }
}

/// The variables that put a process under DDS security in `keystore`, refusing to start
/// without its enclave.
#[test]
fn a_detector_adds_pois_over_dds_and_the_bag_scores_them() {
    use msgs::geometry_msgs::{Point, PointStamped};
    let dir = common::temp_dir("fleet-detections");
    let file = fast_lab(&dir);
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(
        &file,
        format!(
            "{text}detections: {{ capacity: 2, value: 10.0, kind: vanilla, merge_within: 0.1 }}\n"
        ),
    )
    .unwrap();
    let domain = crate::domain::lease();
    // A detector on its own participant reports, every 0.2 s while the fleet runs, two POIs of
    // the 5 m arena in its frame (`map`) and one in another frame.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let detector = {
        let (ctx, stop) = (domain.context(), stop.clone());
        std::thread::spawn(move || {
            let mut node = nodes::topics::new_node(&ctx, "/", "detector").unwrap();
            let publisher =
                nodes::topics::publisher::<PointStamped>(&mut node, "/fleet/poi_detections")
                    .unwrap();
            let report = |frame: &str, x: f64, y: f64| {
                let mut m = PointStamped {
                    point: Point { x, y, z: 0.0 },
                    ..Default::default()
                };
                m.header.frame_id = frame.into();
                m
            };
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                for m in [
                    report("map", 1.0, 1.0),
                    report("map", 4.0, 2.5),
                    report("odom", 2.0, 2.0),
                ] {
                    let _ =
                        nodes::topics::publish(&publisher, m, std::time::Duration::from_millis(5));
                }
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
        })
    };
    let (summary, log, ep) = recorded_greedy_run(&dir, &file, &domain, &[]);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    detector.join().unwrap();
    // Both POIs placed once (every report after the first is the same POI, merged), and every
    // report in the other frame refused.
    assert_eq!(summary["pois_detected"], 2, "{summary}");
    assert!(
        summary["detections_refused"].as_u64().unwrap() > 10,
        "{summary}"
    );
    assert!(
        log.contains("a detection in frame `odom`: the fleet's frame is `map`"),
        "{log}"
    );
    // The bag holds the scenario's 24 POIs and the 2 slots, and scores as it ran.
    assert_eq!(ep["pois"], 26, "{ep}");
}

fn secured<'a>(c: &'a mut Command, keystore: &Path) -> &'a mut Command {
    c.env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_STRATEGY", "Enforce")
        .env("ROS_SECURITY_KEYSTORE", keystore)
        .env_remove("ROS_SECURITY_ENCLAVE_OVERRIDE")
}

/// What a participant without credentials got on `domain` in `seconds`: it reads rover0's
/// odometry and commands and, when `drive`, sends every robot of `file` a full-speed command
/// 20 times a second (then it reads its own commands too). Returns (odometry samples, command
/// samples) read.
fn intruder(
    domain: &crate::domain::Domain,
    file: &Path,
    seconds: f64,
    drive: bool,
) -> (usize, usize) {
    use msgs::geometry_msgs::Twist;
    use msgs::nav_msgs::Odometry;
    let names: Vec<String> = fleet::FleetFile::load(file)
        .unwrap()
        .robots
        .iter()
        .map(|r| r.name.clone())
        .collect();
    let ctx = domain.context();
    let mut node = nodes::topics::new_node(&ctx, "/", "intruder").unwrap();
    let odom = nodes::topics::subscription::<Odometry>(&mut node, "/rover0/odom").unwrap();
    let cmds = nodes::topics::subscription::<Twist>(&mut node, "/rover0/cmd_vel").unwrap();
    let pubs: Vec<_> = names
        .iter()
        .filter(|_| drive)
        .map(|n| nodes::topics::publisher::<Twist>(&mut node, &format!("/{n}/cmd_vel")).unwrap())
        .collect();
    let (mut seen_odom, mut seen_cmds) = (0, 0);
    let start = std::time::Instant::now();
    while start.elapsed().as_secs_f64() < seconds {
        let mut go = Twist::default();
        go.linear.x = 3.0;
        go.angular.z = 1.0;
        for p in &pubs {
            let _ = nodes::topics::publish(p, go.clone(), std::time::Duration::from_millis(1));
        }
        while let Ok(Some(_)) = odom.take() {
            seen_odom += 1;
        }
        while let Ok(Some(_)) = cmds.take() {
            seen_cmds += 1;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    (seen_odom, seen_cmds)
}

/// The robots' truth file of a fleet-sim run: (commands that reached them, path covered).
fn truth_of(path: &Path) -> (u64, f64) {
    let t: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    (
        t["commands"].as_u64().unwrap(),
        t["travelled"].as_f64().unwrap(),
    )
}

/// Under SROS2 security (a keystore from `mcaa keystore --fleet`, strategy Enforce), the
/// secured fleet plays its episode; a participant without credentials on the same domain
/// reads none of the poses or commands, and its commands move no robot. The same intruder
/// against the unsecured fleet-sim reads its odometry and drives its robots: what the test
/// measures is the security, not a deaf intruder.
#[test]
fn under_dds_security_the_fleet_plays_and_a_participant_without_credentials_reads_and_moves_nothing()
 {
    let dir = common::temp_dir("fleet-secure");
    let file = fast_lab(&dir);
    let keys = dir.join("keys");
    let made = common::mcaa(&[
        "keystore",
        keys.to_str().unwrap(),
        "--fleet",
        file.to_str().unwrap(),
    ]);
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    for enclave in ["mcaa_fleet", "mcaa_fleet_sim", "rover0"] {
        for f in nodes::security::ENCLAVE_FILES {
            assert!(
                keys.join("enclaves").join(enclave).join(f).is_file(),
                "{enclave}/{f}"
            );
        }
    }

    // The intruder against robots without security: it reads and drives them.
    let open = crate::domain::lease();
    let truth = dir.join("open.json");
    let mut sim = fleet_sim(
        &file,
        &open.env(),
        &["--duration", "6", "--truth", truth.to_str().unwrap()],
        false,
    );
    let (odom, _) = intruder(&open, &file, 4.0, true);
    sim.wait().unwrap();
    let (commands, travelled) = truth_of(&truth);
    assert!(
        odom > 0 && commands > 0 && travelled > 1.0,
        "open: {odom} {commands} {travelled}"
    );

    // The same against secured robots: nothing read, nothing moved.
    let shut = crate::domain::lease();
    let truth = dir.join("secured.json");
    let mut sim = secured(
        &mut fleet_sim_command(
            &file,
            &shut.env(),
            &["--duration", "6", "--truth", truth.to_str().unwrap()],
        ),
        &keys,
    )
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let (odom, _) = intruder(&shut, &file, 4.0, true);
    let status = sim.wait().unwrap();
    assert!(status.success());
    let (commands, travelled) = truth_of(&truth);
    assert_eq!((odom, commands, travelled), (0, 0, 0.0), "secured");

    // The secured fleet drives the secured robots through an episode, the intruder beside it
    // reading nothing.
    let domain = crate::domain::lease();
    let domain_env = domain.env();
    let sim = secured(
        &mut fleet_sim_command(&file, &domain_env, &["--seed", "31", "--duration", "60"]),
        &keys,
    )
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .spawn()
    .unwrap();
    let watcher = {
        let file = file.clone();
        std::thread::spawn(move || {
            let (odom, cmds) = intruder(&domain, &file, 12.0, false);
            (odom, cmds)
        })
    };
    let mut fleet = greedy_fleet_command(&file, &domain_env, &["--seed", "31", "--json"]);
    secured(&mut fleet, &keys);
    let out = greedy_fleet_with(fleet, sim);
    let (odom, cmds) = watcher.join().unwrap();
    let summary = played_whole_episode(&out);
    assert!(
        summary["team_fitness"].as_f64().unwrap() > 120.0,
        "{summary}"
    );
    assert_eq!(
        (odom, cmds),
        (0, 0),
        "the intruder beside the secured fleet"
    );
}
