use nodes::{DdsSettings, DiscoveryRange};

#[test]
fn domain_and_discovery_range_follow_the_ros_variables() {
    let s = DdsSettings::from_values(None, None).unwrap();
    assert_eq!((s.domain_id, s.range), (0, DiscoveryRange::Localhost));
    let s = DdsSettings::from_values(Some("42"), Some("localhost")).unwrap();
    assert_eq!((s.domain_id, s.range), (42, DiscoveryRange::Localhost));
    // Reaching other hosts is asked for explicitly.
    let s = DdsSettings::from_values(Some("7"), Some("SUBNET")).unwrap();
    assert_eq!(s.range, DiscoveryRange::Subnet);
    for bad in ["-1", "233", "x", "1.5"] {
        let e = DdsSettings::from_values(Some(bad), None).unwrap_err();
        assert!(e.to_string().contains("ROS_DOMAIN_ID"), "{e}");
    }
    let e = DdsSettings::from_values(None, Some("EVERYWHERE")).unwrap_err();
    assert!(e.to_string().contains("LOCALHOST"), "{e}");
    // Jazzy's other two: the middleware's own default (RustDDS: every interface), and none.
    let s = DdsSettings::from_values(None, Some("SYSTEM_DEFAULT")).unwrap();
    assert_eq!(s.range, DiscoveryRange::Subnet);
    let off = DdsSettings::from_values(None, Some("OFF")).unwrap();
    assert_eq!(off.range, DiscoveryRange::Off);
    // Static peers on this machine: under OFF, discovery reaches this machine only.
    for peers in ["127.0.0.1", "localhost; ::1", " 127.0.0.1 ;"] {
        let s = off.clone().with_static_peers(Some(peers)).unwrap();
        assert_eq!(s.range, DiscoveryRange::Localhost, "{peers}");
    }
    assert_eq!(
        off.clone().with_static_peers(Some("")).unwrap().range,
        DiscoveryRange::Off
    );
    let local = DdsSettings::from_values(None, None).unwrap();
    assert_eq!(
        local
            .clone()
            .with_static_peers(Some("127.0.0.1"))
            .unwrap()
            .range,
        DiscoveryRange::Localhost
    );
    // One on another host cannot be reached: refused, by name.
    let e = local
        .with_static_peers(Some("127.0.0.1;192.168.4.7"))
        .unwrap_err();
    assert!(e.to_string().contains("\"192.168.4.7\""), "{e}");
}

/// Under `OFF`, a participant finds nobody, not even one on this machine; under `LOCALHOST` the
/// same pair finds each other.
#[test]
fn discovery_off_finds_nobody() {
    use std::time::{Duration, Instant};
    let lease = crate::domain::lease();
    let on = |range| DdsSettings {
        domain_id: lease.id(),
        range,
        security: None,
    };
    let found = |range| {
        let a = on(range).context().unwrap();
        let b = on(DiscoveryRange::Localhost).context().unwrap();
        let mut writer = nodes::topics::new_node(&a, "/", "off_writer").unwrap();
        let mut reader = nodes::topics::new_node(&b, "/", "off_reader").unwrap();
        let _p = nodes::topics::publisher::<msgs::rosgraph_msgs::Clock>(&mut writer, "/off_probe")
            .unwrap();
        let _s =
            nodes::topics::subscription::<msgs::rosgraph_msgs::Clock>(&mut reader, "/off_probe")
                .unwrap();
        let mut spinners = [&mut writer, &mut reader];
        nodes::topics::spin(&mut spinners).unwrap();
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(3) {
            if reader.publisher_count("/off_probe") > 0 {
                return true;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        false
    };
    assert!(
        found(DiscoveryRange::Localhost),
        "the control pair never matched"
    );
    assert!(
        !found(DiscoveryRange::Off),
        "an OFF participant was discovered"
    );
}

/// A robot runs inference only: the nodes (and `mcaa-agent`) link no candle, no training code.
#[test]
fn the_agent_node_builds_without_candle() {
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "tree",
            "-p",
            "nodes",
            "-e",
            "normal",
            "--prefix",
            "none",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tree = String::from_utf8_lossy(&out.stdout);
    assert!(tree.contains("policies v"), "{tree}");
    assert!(tree.contains("rustdds v"), "{tree}");
    let candle: Vec<&str> = tree.lines().filter(|l| l.contains("candle")).collect();
    assert!(candle.is_empty(), "candle in the agent's build: {candle:?}");
}

/// One QoS definition, `msgs::topics::INTERFACE_QOS`, reaches DDS and bags alike: the nodes'
/// ros2-client profile and the bags' `offered_qos_profiles` say the same reliability, durability
/// and depth, for the interface's profile and for any other.
#[test]
fn nodes_and_bags_take_the_qos_from_one_definition() {
    use msgs::topics::{Durability, INTERFACE_QOS, Qos, Reliability};
    use ros2_client::qos::{self as q, History};
    // The interface's profile, by hand: what rclcpp, rclpy and rosbag2 default to.
    assert_eq!(
        (
            INTERFACE_QOS.reliability,
            INTERFACE_QOS.durability,
            INTERFACE_QOS.depth
        ),
        (Reliability::Reliable, Durability::Volatile, 10)
    );
    let other = Qos {
        reliability: Reliability::BestEffort,
        durability: Durability::TransientLocal,
        depth: 3,
    };
    for (qos, reliable, transient) in [(INTERFACE_QOS, true, false), (other, false, true)] {
        let p = nodes::topics::profile(&qos);
        assert_eq!(
            matches!(p.reliability, q::Reliability::Reliable { .. }),
            reliable
        );
        assert_eq!(p.durability == q::Durability::TransientLocal, transient);
        assert_eq!(p.history, History::KeepLast { depth: qos.depth });
        let yaml = bags::qos::offered_qos_profiles(&qos, 0);
        let field = |name: &str| {
            yaml.lines()
                .find_map(|l| l.trim_start_matches("- ").trim().strip_prefix(name))
                .unwrap_or_else(|| panic!("no {name} in {yaml}"))
                .to_string()
        };
        let want_rel = if reliable { "reliable" } else { "best_effort" };
        let want_dur = if transient {
            "transient_local"
        } else {
            "volatile"
        };
        assert_eq!(field("reliability: "), want_rel);
        assert_eq!(field("durability: "), want_dur);
        assert_eq!(field("depth: "), qos.depth.to_string());
        assert_eq!(field("history: "), "keep_last");
    }
    // The nodes' topics are on the interface's profile.
    assert_eq!(nodes::topics::qos(), nodes::topics::profile(&INTERFACE_QOS));
    // A bag written by `bags` offers it on every channel.
    assert_eq!(
        bags::qos::interface_profile(),
        bags::qos::offered_qos_profiles(&INTERFACE_QOS, 0)
    );
}

/// Test domains are leased: held leases are distinct ids in the range, each locked against any
/// other taker (another test, another `cargo test` on the host).
#[test]
fn leased_test_domains_are_never_shared() {
    use crate::domain::{FIRST, LAST, lease, try_lock};
    let leases: Vec<_> = (0..5).map(|_| lease()).collect();
    let mut ids: Vec<u16> = leases.iter().map(|l| l.id()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), 5, "{leases:?}");
    for l in &leases {
        assert!((FIRST..=LAST).contains(&l.id()));
        assert!(try_lock(l.id()).is_none(), "domain {} taken twice", l.id());
    }
}

/// `ROS_SECURITY_*` as rcl reads them: on only for exactly `true`, Permissive unless `Enforce`,
/// the override's enclave over a node's `--enclave`, and the enclave's folder in the keystore.
#[test]
fn security_follows_the_sros2_variables() {
    use nodes::security::{SecuritySettings, Strategy};
    use std::path::PathBuf;
    let read = SecuritySettings::from_values;
    for off in [None, Some("True"), Some("1"), Some("")] {
        assert_eq!(
            read(off, Some("Enforce"), Some("/k"), None).unwrap(),
            None,
            "{off:?}"
        );
    }
    let on = read(Some("true"), None, Some("/k"), None).unwrap().unwrap();
    assert_eq!(
        (on.strategy, on.enclave.as_str()),
        (Strategy::Permissive, "/")
    );
    assert_eq!(on.enclave_dir(), PathBuf::from("/k/enclaves"));
    let rover = on.clone().in_enclave("/robots/rover0").unwrap();
    assert_eq!(
        rover.enclave_dir(),
        PathBuf::from("/k/enclaves/robots/rover0")
    );
    let pinned = read(Some("true"), Some("Enforce"), Some("/k"), Some("/a"))
        .unwrap()
        .unwrap()
        .in_enclave("/b")
        .unwrap();
    assert_eq!(
        (pinned.strategy, pinned.enclave.as_str()),
        (Strategy::Enforce, "/a")
    );
    let e = read(Some("true"), None, None, None).unwrap_err();
    assert!(e.to_string().contains("ROS_SECURITY_KEYSTORE"), "{e}");
    for bad in ["fleet", "/fleet/", "/a//b", "/a-b", "/a b"] {
        let e = on.clone().in_enclave(bad).unwrap_err();
        assert!(e.to_string().contains(bad), "{bad}: {e}");
        assert!(
            read(Some("true"), None, Some("/k"), Some(bad)).is_err(),
            "{bad}"
        );
    }
}

/// An enclave short of a file: Enforce refuses and names it, Permissive runs unsecured; a
/// keystore made here gives an enclave all six files, and refuses an enclave before its CA.
#[test]
fn a_missing_enclave_file_is_refused_under_enforce_and_a_new_keystore_has_them_all() {
    use nodes::security::{ENCLAVE_FILES, SecuritySettings, create_enclave, create_keystore};
    let keys = std::env::temp_dir().join(format!("mcaa-keys-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&keys);
    let e = create_enclave(&keys, "/fleet").unwrap_err();
    assert!(e.to_string().contains("ca.cert.pem"), "{e}");
    assert!(create_keystore(&keys).unwrap());
    assert!(
        !create_keystore(&keys).unwrap(),
        "an existing keystore is kept"
    );
    let dir = create_enclave(&keys, "/fleet").unwrap();
    assert_eq!(dir, keys.join("enclaves").join("fleet"));
    assert!(create_enclave(&keys, "/").is_err());
    let settings = |strategy| {
        SecuritySettings::from_values(Some("true"), Some(strategy), keys.to_str(), Some("/fleet"))
            .unwrap()
            .unwrap()
    };
    assert_eq!(settings("Enforce").resolve().unwrap(), Some(dir.clone()));
    for f in ENCLAVE_FILES {
        assert!(dir.join(f).is_file(), "{f}");
    }
    std::fs::remove_file(dir.join("permissions.p7s")).unwrap();
    let e = settings("Enforce").resolve().unwrap_err().to_string();
    assert!(e.contains("lacks permissions.p7s ("), "{e}");
    assert_eq!(settings("Permissive").resolve().unwrap(), None);
    let _ = std::fs::remove_dir_all(&keys);
}
