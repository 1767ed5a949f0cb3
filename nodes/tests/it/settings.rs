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
