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
