//! `/env/markers`: the world as RViz and Foxglove draw it, in the `world` frame (x, y in the
//! plane, z up; one unit one metre): agents by species, their observation radii as translucent
//! discs, POIs by kind and state.

use crate::geometry_msgs::{Point, Pose, Quaternion, Vector3};
use crate::mcaa_msgs::{EnvState, species};
use crate::std_msgs::ColorRGBA;
use crate::visualization_msgs::{Marker, MarkerArray, marker};

const fn rgba(r: f32, g: f32, b: f32, a: f32) -> ColorRGBA {
    ColorRGBA { r, g, b, a }
}

/// Species colours: rovers orange, drones blue, comms purple; the same in `mcaa bag render`.
pub const ROVER: ColorRGBA = rgba(0.95, 0.55, 0.1, 1.0);
pub const DRONE: ColorRGBA = rgba(0.2, 0.5, 0.95, 1.0);
pub const COMMS: ColorRGBA = rgba(0.6, 0.3, 0.8, 1.0);
/// POI kinds: vanilla grey, timed yellow, low-power teal (dim until detected); captured green.
pub const VANILLA: ColorRGBA = rgba(0.6, 0.6, 0.6, 1.0);
pub const TIMED: ColorRGBA = rgba(0.95, 0.85, 0.2, 1.0);
pub const LOW_POWER: ColorRGBA = rgba(0.2, 0.8, 0.75, 1.0);
pub const CAPTURED: ColorRGBA = rgba(0.2, 0.8, 0.3, 1.0);

fn base(state: &EnvState, ns: &str, id: i32, kind: i32) -> Marker {
    Marker {
        header: state.header.clone(),
        ns: ns.into(),
        id,
        r#type: kind,
        action: marker::ADD,
        pose: Pose {
            position: Point::default(),
            orientation: Quaternion::identity(),
        },
        ..Default::default()
    }
}

fn at(m: &mut Marker, x: f32, y: f32, z: f64) {
    m.pose.position = Point {
        x: x as f64,
        y: y as f64,
        z,
    };
}

/// Every marker of one state; the first clears the previous state's.
pub fn of_state(state: &EnvState, scenario: &env_sim::Scenario) -> MarkerArray {
    let mut markers = vec![Marker {
        action: marker::DELETEALL,
        ..base(state, "", 0, marker::CUBE)
    }];
    // The world's floor.
    let (w, h) = (scenario.world.width as f64, scenario.world.height as f64);
    let mut floor = base(state, "world", 0, marker::CUBE);
    at(&mut floor, (w / 2.0) as f32, (h / 2.0) as f32, -0.05);
    floor.scale = Vector3 { x: w, y: h, z: 0.1 };
    floor.color = rgba(0.15, 0.15, 0.18, 1.0);
    markers.push(floor);
    for (k, p) in state.pois.iter().enumerate() {
        let mut m = base(state, "pois", k as i32, marker::CYLINDER);
        at(&mut m, p.x, p.y, 0.5);
        m.scale = Vector3 {
            x: 1.2,
            y: 1.2,
            z: 1.0,
        };
        m.color = if p.best_score > 0.0 {
            CAPTURED
        } else {
            match env_sim::PoiKind::of(p.timed, p.low_power) {
                env_sim::PoiKind::LowPower => ColorRGBA {
                    a: if p.detected { 1.0 } else { 0.35 },
                    ..LOW_POWER
                },
                env_sim::PoiKind::Timed => TIMED,
                env_sim::PoiKind::Vanilla => VANILLA,
            }
        };
        markers.push(m);
    }
    for (k, a) in state.agents.iter().enumerate() {
        let color = match a.species {
            species::ROVER => ROVER,
            species::DRONE => DRONE,
            _ => COMMS,
        };
        let dim = if a.active { 1.0 } else { 0.3 };
        let mut body = base(state, "agents", k as i32, marker::SPHERE);
        at(&mut body, a.x, a.y, 0.5 + a.z as f64 * 2.0);
        body.scale = Vector3 {
            x: 1.0,
            y: 1.0,
            z: 1.0,
        };
        body.color = ColorRGBA { a: dim, ..color };
        body.text = a.agent_id.clone();
        markers.push(body);
        if a.active {
            // Drones see a square footprint, the others a disc.
            let kind = if a.species == species::DRONE {
                marker::CUBE
            } else {
                marker::CYLINDER
            };
            let mut r = base(state, "radii", k as i32, kind);
            at(&mut r, a.x, a.y, 0.02);
            let d = 2.0 * a.radius as f64;
            r.scale = Vector3 {
                x: d,
                y: d,
                z: 0.02,
            };
            r.color = ColorRGBA { a: 0.12, ..color };
            markers.push(r);
        }
    }
    MarkerArray { markers }
}

/// The markers moved into another fixed frame (a fleet's `map`): each position goes to
/// `origin + R(yaw) * metres_per_unit * p` (heights scaled, not shifted), each size scales by
/// `metres_per_unit`, each orientation turns by `yaw`, and the frame id is `frame_id`.
pub fn to_frame(
    array: &mut MarkerArray,
    frame_id: &str,
    origin: [f64; 2],
    metres_per_unit: f64,
    yaw: f64,
) {
    let (s, c) = yaw.sin_cos();
    let turn = Quaternion::from_yaw(yaw);
    for m in &mut array.markers {
        m.header.frame_id = frame_id.to_string();
        let p = &mut m.pose.position;
        let (x, y) = (p.x * metres_per_unit, p.y * metres_per_unit);
        p.x = origin[0] + c * x - s * y;
        p.y = origin[1] + s * x + c * y;
        p.z *= metres_per_unit;
        let q = m.pose.orientation.clone();
        // turn * q (Hamilton product; turn is about z alone).
        m.pose.orientation = Quaternion {
            x: turn.w * q.x - turn.z * q.y,
            y: turn.w * q.y + turn.z * q.x,
            z: turn.w * q.z + turn.z * q.w,
            w: turn.w * q.w - turn.z * q.z,
        };
        m.scale.x *= metres_per_unit;
        m.scale.y *= metres_per_unit;
        m.scale.z *= metres_per_unit;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markers_move_into_a_fleets_frame_by_hand_computed_amounts() {
        let mut a = MarkerArray {
            markers: vec![Marker {
                pose: Pose {
                    position: Point {
                        x: 10.0,
                        y: 0.0,
                        z: 2.0,
                    },
                    orientation: Quaternion::identity(),
                },
                scale: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 0.5,
                },
                ..Default::default()
            }],
        };
        to_frame(&mut a, "map", [2.0, -1.0], 0.1, std::f64::consts::FRAC_PI_2);
        let m = &a.markers[0];
        assert_eq!(m.header.frame_id, "map");
        // World (10, 0) is 1 m along the world's x, which is map's y.
        let p = &m.pose.position;
        assert!(
            (p.x - 2.0).abs() < 1e-12 && (p.y - 0.0).abs() < 1e-12 && (p.z - 0.2).abs() < 1e-12
        );
        assert!((m.pose.orientation.yaw() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((m.scale.x - 0.1).abs() < 1e-12 && (m.scale.y - 0.2).abs() < 1e-12);
    }

    #[test]
    fn a_state_draws_as_markers_in_the_world_frame() {
        let scenario = env_sim::Scenario::load("loose").unwrap();
        let mut batch = env_sim::EnvBatch::uniform(&scenario, scenario.team, 1).unwrap();
        let mut out = batch.new_output();
        batch.reset(&[3], &mut out).unwrap();
        let state = crate::state_to_msg(&batch.snapshot(0, 0), crate::sim_time(0, 0, 60));
        let m = of_state(&state, &scenario).markers;
        // DELETEALL, the floor, 24 POIs, 20 agents and their 20 radii (all active on state 0).
        assert_eq!(m.len(), 1 + 1 + 24 + 20 + 20);
        assert_eq!(m[0].action, marker::DELETEALL);
        assert!(m.iter().all(|x| x.header.frame_id == "world"));
        let ns = |n: &str| m.iter().filter(|x| x.ns == n).count();
        assert_eq!((ns("pois"), ns("agents"), ns("radii")), (24, 20, 20));
        let agent = |id: &str| m.iter().find(|x| x.ns == "agents" && x.text == id).unwrap();
        assert_eq!(agent("rover_0").color, ROVER);
        assert_eq!(agent("drone_0").color, DRONE);
        assert_eq!(agent("comms_0").color, COMMS);
        // A rover's radius disc is 2 o wide at its position; a drone's footprint a square.
        let radius = |k: usize| {
            m.iter()
                .find(|x| x.ns == "radii" && x.id == k as i32)
                .unwrap()
        };
        assert_eq!(radius(0).scale.x, 6.0);
        assert_eq!(radius(0).pose.position.x, state.agents[0].x as f64);
        assert_eq!(radius(10).r#type, marker::CUBE);
        assert_eq!(radius(10).scale.x, 10.0);
        // Undetected low-power POIs are faint; kinds have their colours.
        for (p, mk) in state.pois.iter().zip(m.iter().filter(|x| x.ns == "pois")) {
            let want = if p.low_power {
                if p.detected { 1.0 } else { 0.35 }
            } else {
                1.0
            };
            assert_eq!(mk.color.a, want);
            assert_eq!(mk.pose.position.x, p.x as f64);
        }
    }
}
