//! The fleet file: a whole file read back field by field, and each kind of bad input refused
//! with the path of the field at fault.

use env_sim::{PoiKind, Species};
use fleet::{Base, Command, FleetFile, PoiSource, PoseSource};

const FULL: &str = "
scenario: loose
frame: { id: arena, origin: [2.0, -1.0], metres_per_unit: 0.1, yaw: 0.5 }
step_period: 0.5
control_rate: 10
pose_source: mocap
command: twist_stamped
robots:
  - { name: robot7, slot: rover_0, base: unicycle, battery: true }
  - { name: relay1, slot: comms_0, base: holonomic, pose_source: odometry }
  - { name: hawk, slot: drone_2 }
limits:
  unicycle: { linear: 0.3, angular: 1.5, linear_accel: 0.8, angular_accel: 3 }
  holonomic: { linear: 0.4, linear_accel: 0.6 }
safety: { geofence: [[0.0, 0.0], [5.0, 4.0]], min_separation: 0.25, pose_timeout: 0.4, command_latency: 0.03, pose_uncertainty: 0.02 }
pois:
  - { position: [1.0, 2.5], value: 10.0, kind: vanilla }
  - { position: [3, 1], value: 30, kind: timed, coupling: 2 }
  - { position: [4.5, 3.5], value: 10, kind: low-power }
detections: { capacity: 4, value: 5.0, kind: timed, coupling: 2, merge_within: 0.15 }
";

#[test]
fn a_full_file_reads_back_field_by_field() {
    let f = FleetFile::from_yaml(FULL, "full.yaml").unwrap();
    assert_eq!(f.scenario.name, "loose");
    assert_eq!(f.frame.frame_id, "arena");
    assert_eq!(f.frame.origin, [2.0, -1.0]);
    assert_eq!((f.frame.metres_per_unit, f.frame.yaw), (0.1, 0.5));
    assert_eq!((f.step_period, f.control_rate), (0.5, 10.0));
    assert_eq!(f.command, Command::TwistStamped);
    let r: Vec<(&str, &str, Species, Base, PoseSource, bool)> = f
        .robots
        .iter()
        .map(|r| {
            (
                r.name.as_str(),
                r.slot.as_str(),
                r.species,
                r.base,
                r.pose_source,
                r.battery,
            )
        })
        .collect();
    assert_eq!(
        r,
        [
            (
                "robot7",
                "rover_0",
                Species::Rover,
                Base::Unicycle,
                PoseSource::Mocap,
                true
            ),
            (
                "relay1",
                "comms_0",
                Species::Comms,
                Base::Holonomic,
                PoseSource::Odometry,
                false
            ),
            (
                "hawk",
                "drone_2",
                Species::Drone,
                Base::Holonomic,
                PoseSource::Mocap,
                false
            ),
        ]
    );
    let u = f.limits(Base::Unicycle);
    assert_eq!(
        (u.linear, u.angular, u.linear_accel, u.angular_accel),
        (0.3, 1.5, 0.8, 3.0)
    );
    let h = f.limits(Base::Holonomic);
    assert_eq!((h.linear, h.linear_accel), (0.4, 0.6));
    assert_eq!(f.safety.geofence, Some([[0.0, 0.0], [5.0, 4.0]]));
    assert_eq!(
        (f.safety.min_separation, f.safety.pose_timeout),
        (0.25, 0.4)
    );
    assert_eq!(
        (f.safety.command_latency, f.safety.pose_uncertainty),
        (0.03, 0.02)
    );
    let PoiSource::Listed(pois) = &f.pois else {
        panic!("{:?}", f.pois)
    };
    let p: Vec<([f64; 2], f32, PoiKind, u32)> = pois
        .iter()
        .map(|p| (p.position, p.value, p.kind, p.coupling))
        .collect();
    assert_eq!(
        p,
        [
            ([1.0, 2.5], 10.0, PoiKind::Vanilla, 1),
            ([3.0, 1.0], 30.0, PoiKind::Timed, 2),
            ([4.5, 3.5], 10.0, PoiKind::LowPower, 1),
        ]
    );
    let d = f.detections.as_ref().unwrap();
    assert_eq!(
        (d.capacity, d.value, d.kind, d.coupling, d.merge_within),
        (4, 5.0, PoiKind::Timed, 2, 0.15)
    );
    // Without the section, no detections are expected.
    let without = FULL.replace(
        "detections: { capacity: 4, value: 5.0, kind: timed, coupling: 2, merge_within: 0.15 }\n",
        "",
    );
    assert_ne!(without, FULL);
    assert_eq!(
        FleetFile::from_yaml(&without, "f.yaml").unwrap().detections,
        None
    );
}

/// `FULL` with `from` replaced by `to` must be refused at `field`, with `reason` in the message.
fn refused(from: &str, to: &str, field: &str, reason: &str) {
    assert!(FULL.contains(from), "{from:?} is not in the file");
    let text = FULL.replacen(from, to, 1);
    let e = FleetFile::from_yaml(&text, "lab.yaml").expect_err(&format!("accepted {to:?}"));
    assert_eq!(e.field(), Some(field), "{e}");
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("fleet `lab.yaml`: field `{field}`: ")),
        "{msg}"
    );
    assert!(msg.contains(reason), "{msg:?} lacks {reason:?}");
}

#[test]
fn each_bad_field_is_refused_by_its_path() {
    refused(
        "step_period: 0.5",
        "step_perod: 0.5",
        "step_perod",
        "unknown field",
    );
    refused(
        "scenario: loose",
        "scenario: nowhere",
        "scenario",
        "nowhere",
    );
    refused(
        "scenario: loose",
        "scenario: adapt",
        "scenario",
        "has stages",
    );
    refused(
        "metres_per_unit: 0.1",
        "metres_per_unit: -0.1",
        "frame.metres_per_unit",
        "positive",
    );
    refused(
        "origin: [2.0, -1.0]",
        "origin: [2.0]",
        "frame.origin",
        "want [x, y]",
    );
    refused("yaw: 0.5", "yaw: .nan", "frame.yaw", "finite");
    refused(
        "control_rate: 10",
        "control_rate: fast",
        "control_rate",
        "want a number",
    );
    refused(
        "command: twist_stamped",
        "command: twisty",
        "command",
        "twist or twist_stamped",
    );
    refused(
        "pose_source: mocap",
        "pose_source: gps",
        "pose_source",
        "odometry or mocap",
    );
    refused(
        "name: relay1",
        "name: robot7",
        "robots[1].name",
        "named twice",
    );
    refused(
        "name: hawk",
        "name: 9hawk",
        "robots[2].name",
        "not a ROS name",
    );
    refused(
        "slot: comms_0",
        "slot: rover_0",
        "robots[1].slot",
        "already robot7's",
    );
    refused(
        "slot: drone_2",
        "slot: drone_x",
        "robots[2].slot",
        "\"x\" is not an index",
    );
    refused(
        "slot: drone_2",
        "slot: plane_0",
        "robots[2].slot",
        "no species \"plane\"",
    );
    refused(
        "slot: drone_2",
        "slot: drone",
        "robots[2].slot",
        "<species>_<index>",
    );
    refused(
        "base: holonomic",
        "base: legged",
        "robots[1].base",
        "unicycle or holonomic",
    );
    refused(
        "battery: true",
        "battery: 1",
        "robots[0].battery",
        "true or false",
    );
    refused(
        "angular: 1.5",
        "angular: 0",
        "limits.unicycle.angular",
        "positive",
    );
    refused(
        "holonomic: { linear: 0.4",
        "holonomic: { angular: 0.4",
        "limits.holonomic.angular",
        "unknown field",
    );
    refused(
        "[[0.0, 0.0], [5.0, 4.0]]",
        "[[5.0, 0.0], [0.0, 4.0]]",
        "safety.geofence",
        "below and left",
    );
    refused(
        "min_separation: 0.25",
        "min_separation: -1",
        "safety.min_separation",
        "zero or more",
    );
    refused(
        "kind: low-power",
        "kind: golden",
        "pois[2].kind",
        "vanilla, timed or low_power",
    );
    refused(
        "coupling: 2",
        "coupling: 0",
        "pois[1].coupling",
        "at least 1",
    );
    refused(
        "value: 10.0, kind: vanilla",
        "value: -10.0, kind: vanilla",
        "pois[0].value",
        "positive",
    );
    refused("position: [3, 1], ", "", "pois[1].position", "missing");
    refused(
        "capacity: 4",
        "capacity: 0",
        "detections.capacity",
        "from 1 to 64",
    );
    refused(
        "capacity: 4",
        "capacity: 65",
        "detections.capacity",
        "from 1 to 64",
    );
    refused("capacity: 4, ", "", "detections.capacity", "missing");
    refused(
        "value: 5.0, kind: timed",
        "value: 0, kind: timed",
        "detections.value",
        "positive",
    );
    refused(
        "5.0, kind: timed",
        "5.0, kind: bright",
        "detections.kind",
        "want vanilla",
    );
    refused(
        "merge_within: 0.15",
        "merge_within: -1",
        "detections.merge_within",
        "",
    );
    refused(
        "merge_within: 0.15",
        "merge: 0.15",
        "detections.merge",
        "unknown field",
    );
}

#[test]
fn the_file_as_a_whole_is_refused_when_it_is_no_fleet() {
    let e = FleetFile::from_yaml("robots: [unclosed", "a.yaml").unwrap_err();
    assert_eq!(e.field(), Some("(file)"));
    assert!(e.to_string().contains("not YAML"), "{e}");
    let e = FleetFile::from_yaml("- 1\n- 2\n", "a.yaml").unwrap_err();
    assert_eq!(e.field(), Some("(root)"));
    let e = FleetFile::from_yaml("scenario: loose\npois: { seed: 1 }\n", "a.yaml").unwrap_err();
    assert_eq!(e.field(), Some("robots"));
    assert!(e.to_string().ends_with("missing"), "{e}");
    let e = FleetFile::from_yaml("scenario: loose\nrobots: []\npois: { seed: 1 }\n", "a.yaml")
        .unwrap_err();
    assert!(e.to_string().contains("at least one robot"), "{e}");
    let e = FleetFile::from_yaml(
        "scenario: loose\nrobots: [{name: a, slot: rover_0}]\npois: { seed: -1 }\n",
        "a.yaml",
    )
    .unwrap_err();
    assert_eq!(e.field(), Some("pois.seed"));
    let e = FleetFile::load(std::path::Path::new("/nonexistent/fleet.yaml")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("fleet `/nonexistent/fleet.yaml`: field `(file)`: cannot read"),
        "{e}"
    );
}

#[test]
fn the_slots_must_be_the_bundles() {
    let f = FleetFile::from_yaml(FULL, "full.yaml").unwrap();
    let slots = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    assert_eq!(
        f.check_slots(&slots(&["comms_0", "drone_2", "rover_0"]), "b"),
        Ok(())
    );
    assert_eq!(
        f.check_slots(&slots(&["rover_0", "rover_1", "comms_0"]), "team.safetensors"),
        Err("the fleet does not match bundle `team.safetensors`: slots without a robot [rover_1], robots' slots the bundle lacks [drone_2]".into())
    );
}
