//! The Rust messages against their `.msg` files and the Jazzy definitions, CDR against bytes
//! worked out by hand, and decoders fed arbitrary bytes.

use msgs::builtin_interfaces::Time;
use msgs::mcaa_msgs::{
    AgentAction, AgentObservation, AgentState, EnvState, PoiState, TrainingProgress, species,
};
use msgs::std_msgs::Header;
use msgs::visualization_msgs::{Marker, MarkerArray};
use msgs::{Field, RosMessage, cdr};
use proptest::prelude::*;

const PRIMITIVES: [&str; 15] = [
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "float32", "float64", "string", "wstring",
];

/// The fields and constants of a `.msg` text: `type name` lines, comments and blank lines
/// skipped, `type NAME=value` lines as constants; a type without a package gets `package`'s.
fn parse_msg(text: &str, package: &str) -> (Vec<(String, String)>, Vec<(String, String)>) {
    let (mut fields, mut constants) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let line = line.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        let (ty, rest) = line.split_once(char::is_whitespace).expect(line);
        let rest = rest.trim();
        if let Some((name, value)) = rest.split_once('=') {
            constants.push((name.trim().to_string(), value.trim().to_string()));
            continue;
        }
        let name = rest.split_whitespace().next().unwrap();
        let base = ty.trim_end_matches("[]");
        let ty = if PRIMITIVES.contains(&base) || base.contains('/') {
            ty.to_string()
        } else {
            format!("{package}/{ty}")
        };
        fields.push((ty, name.to_string()));
    }
    (fields, constants)
}

fn rust_fields<M: RosMessage>() -> Vec<(String, String)> {
    M::fields()
        .into_iter()
        .map(|Field { name, ros_type }| (ros_type, name.to_string()))
        .collect()
}

fn msg_file(name: &str) -> String {
    std::fs::read_to_string(format!("{}/msg/{name}.msg", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn check_against_file<M: RosMessage>() {
    let (fields, _) = parse_msg(&msg_file(M::NAME), M::PACKAGE);
    assert_eq!(
        rust_fields::<M>(),
        fields,
        "{} drifted from its .msg",
        M::NAME
    );
    assert_eq!(M::definition(), msg_file(M::NAME));
    assert_eq!(M::TYPE_NAME, format!("mcaa_msgs/msg/{}", M::NAME));
    assert_eq!(
        M::dds_type_name(),
        format!("mcaa_msgs::msg::dds_::{}_", M::NAME)
    );
}

#[test]
fn every_msg_file_matches_its_rust_type() {
    check_against_file::<AgentObservation>();
    check_against_file::<AgentAction>();
    check_against_file::<AgentState>();
    check_against_file::<PoiState>();
    check_against_file::<EnvState>();
    check_against_file::<TrainingProgress>();
    // And no .msg file is left without a Rust type.
    let mut files: Vec<String> = std::fs::read_dir(format!("{}/msg", env!("CARGO_MANIFEST_DIR")))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let mut known: Vec<String> = msgs::mcaa_msgs::definitions()
        .iter()
        .map(|(n, _)| format!("{}.msg", n.rsplit('/').next().unwrap()))
        .collect();
    known.sort();
    assert_eq!(files, known);
    // The CMakeLists.txt generates every one of them.
    let cmake =
        std::fs::read_to_string(format!("{}/CMakeLists.txt", env!("CARGO_MANIFEST_DIR"))).unwrap();
    for f in &files {
        assert!(
            cmake.contains(&format!("\"msg/{f}\"")),
            "{f} missing from CMakeLists.txt"
        );
    }
}

#[test]
fn species_constants_are_the_msg_constants() {
    for file in ["AgentObservation", "AgentState"] {
        let (_, constants) = parse_msg(&msg_file(file), "mcaa_msgs");
        let want: Vec<(String, String)> = [
            ("ROVER", species::ROVER),
            ("DRONE", species::DRONE),
            ("COMMS", species::COMMS),
        ]
        .iter()
        .map(|(n, v)| (n.to_string(), v.to_string()))
        .collect();
        assert_eq!(constants, want, "{file}");
    }
    for s in env_sim::Species::ALL {
        assert_eq!(species::from_wire(species::of(s)), Some(s));
    }
    assert_eq!(species::of(env_sim::Species::Drone), 1);
    assert_eq!(species::from_wire(3), None);
}

/// `(type, name)` pairs as the field lists compare them.
fn f(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs
        .iter()
        .map(|(t, n)| (t.to_string(), n.to_string()))
        .collect()
}

/// The standard messages field for field as ROS 2 Jazzy defines them.
#[test]
fn standard_messages_are_jazzys() {
    assert_eq!(
        rust_fields::<msgs::builtin_interfaces::Time>(),
        f(&[("int32", "sec"), ("uint32", "nanosec")])
    );
    assert_eq!(
        rust_fields::<Header>(),
        f(&[("builtin_interfaces/Time", "stamp"), ("string", "frame_id")])
    );
    assert_eq!(
        rust_fields::<msgs::rosgraph_msgs::Clock>(),
        f(&[("builtin_interfaces/Time", "clock")])
    );
    assert_eq!(
        rust_fields::<msgs::geometry_msgs::Pose>(),
        f(&[
            ("geometry_msgs/Point", "position"),
            ("geometry_msgs/Quaternion", "orientation")
        ])
    );
    assert_eq!(
        rust_fields::<Marker>(),
        f(&[
            ("std_msgs/Header", "header"),
            ("string", "ns"),
            ("int32", "id"),
            ("int32", "type"),
            ("int32", "action"),
            ("geometry_msgs/Pose", "pose"),
            ("geometry_msgs/Vector3", "scale"),
            ("std_msgs/ColorRGBA", "color"),
            ("builtin_interfaces/Duration", "lifetime"),
            ("bool", "frame_locked"),
            ("geometry_msgs/Point[]", "points"),
            ("std_msgs/ColorRGBA[]", "colors"),
            ("string", "texture_resource"),
            ("sensor_msgs/CompressedImage", "texture"),
            ("visualization_msgs/UVCoordinate[]", "uv_coordinates"),
            ("string", "text"),
            ("string", "mesh_resource"),
            ("visualization_msgs/MeshFile", "mesh_file"),
            ("bool", "mesh_use_embedded_materials"),
        ])
    );
    assert_eq!(
        rust_fields::<msgs::sensor_msgs::CompressedImage>(),
        f(&[
            ("std_msgs/Header", "header"),
            ("string", "format"),
            ("uint8[]", "data")
        ])
    );
}

/// The `ros2msg` schema: the definition, then every dependency once after 80 `=`.
#[test]
fn schemas_carry_every_dependency_once() {
    let s = EnvState::schema();
    assert!(s.starts_with(&msg_file("EnvState")));
    let sep = format!("\n{}\n", "=".repeat(80));
    let parts: Vec<&str> = s.split(&sep).collect();
    let mut names: Vec<&str> = parts[1..]
        .iter()
        .map(|p| p.lines().next().unwrap().strip_prefix("MSG: ").unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "builtin_interfaces/Time",
            "mcaa_msgs/AgentState",
            "mcaa_msgs/PoiState",
            "std_msgs/Header"
        ]
    );
    let m = MarkerArray::schema();
    for dep in [
        "visualization_msgs/Marker",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3",
        "std_msgs/ColorRGBA",
        "builtin_interfaces/Duration",
        "sensor_msgs/CompressedImage",
        "visualization_msgs/UVCoordinate",
        "visualization_msgs/MeshFile",
    ] {
        assert_eq!(m.matches(&format!("MSG: {dep}\n")).count(), 1, "{dep}");
    }
    assert!(m.contains("int32 SPHERE=2\n"));
    assert!(m.starts_with("visualization_msgs/Marker[] markers\n"));
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// AgentAction by hand: strings are a u32 length counting the NUL, then the bytes and the NUL;
/// every u32 is aligned to 4 from the start of the payload (after the 4-byte header).
#[test]
fn agent_action_cdr_by_hand() {
    let msg = AgentAction {
        header: Header {
            stamp: Time {
                sec: 3,
                nanosec: 500,
            },
            frame_id: "w".into(),
        },
        agent_id: "r".into(),
        step: 7,
        data: vec![1.0, 2.0],
    };
    let want: Vec<u8> = [
        &[0x00, 0x01, 0x00, 0x00][..], // CDR little-endian
        &[3, 0, 0, 0],                 // 0: sec
        &[0xf4, 0x01, 0, 0],           // 4: nanosec 500
        &[2, 0, 0, 0, b'w', 0],        // 8: frame_id "w" (length 2 with the NUL)
        &[0, 0],                       // 14: padding to 16
        &[2, 0, 0, 0, b'r', 0],        // 16: agent_id "r"
        &[0, 0],                       // 22: padding to 24
        &[7, 0, 0, 0],                 // 24: step
        &[2, 0, 0, 0],                 // 28: data, 2 elements
        &[0, 0, 0x80, 0x3f],           // 32: 1.0f32
        &[0, 0, 0, 0x40],              // 36: 2.0f32
    ]
    .concat();
    let got = cdr::encode(&msg).unwrap();
    assert_eq!(hex(&got), hex(&want));
    assert_eq!(cdr::decode::<AgentAction>(&want).unwrap(), msg);
}

/// EnvState by hand: a u8 and bools take one byte unaligned, f32 aligns to 4, f64 to 8.
#[test]
fn env_state_cdr_by_hand() {
    let msg = EnvState {
        header: Header::default(),
        episode: 1,
        step: 2,
        agents: vec![AgentState {
            agent_id: "a".into(),
            species: species::COMMS,
            x: 1.5,
            y: 0.0,
            z: 0.0,
            radius: 5.0,
            energy: 1.0,
            settled: true,
            active: false,
        }],
        pois: vec![PoiState {
            id: 9,
            timed: true,
            low_power: false,
            x: 0.0,
            y: 0.0,
            value: 0.0,
            coupling: 3,
            detected: true,
            best_score: 0.0,
        }],
        team_fitness: 2.5,
    };
    let want: Vec<u8> = [
        &[0x00, 0x01, 0x00, 0x00][..],
        &[0, 0, 0, 0, 0, 0, 0, 0],       // 0: stamp 0 s 0 ns
        &[1, 0, 0, 0, 0],                // 8: frame_id "" (just the NUL)
        &[0, 0, 0],                      // 13: padding to 16
        &[1, 0, 0, 0],                   // 16: episode
        &[2, 0, 0, 0],                   // 20: step
        &[1, 0, 0, 0],                   // 24: one agent
        &[2, 0, 0, 0, b'a', 0],          // 28: agent_id "a"
        &[2],                            // 34: species COMMS
        &[0],                            // 35: padding to 36
        &[0, 0, 0xc0, 0x3f],             // 36: x 1.5
        &[0, 0, 0, 0],                   // 40: y
        &[0, 0, 0, 0],                   // 44: z
        &[0, 0, 0xa0, 0x40],             // 48: radius 5.0
        &[0, 0, 0x80, 0x3f],             // 52: energy 1.0
        &[1, 0],                         // 56: settled, active
        &[0, 0],                         // 58: padding to 60
        &[1, 0, 0, 0],                   // 60: one POI
        &[9, 0, 0, 0],                   // 64: id
        &[1, 0],                         // 68: timed, low_power
        &[0, 0],                         // 70: padding to 72
        &[0; 12],                        // 72: x, y, value
        &[3, 0, 0, 0],                   // 84: coupling
        &[1],                            // 88: detected
        &[0, 0, 0],                      // 89: padding to 92
        &[0, 0, 0, 0],                   // 92: best_score
        &[0, 0, 0, 0, 0, 0, 0x04, 0x40], // 96: team_fitness 2.5, aligned to 8
    ]
    .concat();
    assert_eq!(hex(&cdr::encode(&msg).unwrap()), hex(&want));
    assert_eq!(cdr::decode::<EnvState>(&want).unwrap(), msg);
}

#[test]
fn bad_headers_are_refused() {
    assert!(matches!(
        cdr::decode::<AgentAction>(&[0, 1]),
        Err(msgs::Error::TooShort(2))
    ));
    assert!(matches!(
        cdr::decode::<AgentAction>(&[0, 7, 0, 0, 1, 2, 3]),
        Err(msgs::Error::Encapsulation(0, 7))
    ));
    // A sequence length beyond the payload is an error, not an allocation of 4 G floats.
    let mut bytes = cdr::encode(&AgentAction::default()).unwrap();
    let n = bytes.len();
    bytes[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(cdr::decode::<AgentAction>(&bytes).is_err());
}

#[test]
fn states_convert_both_ways() {
    let scenario = env_sim::Scenario::load("loose").unwrap();
    let mut batch = env_sim::EnvBatch::uniform(&scenario, scenario.team, 1).unwrap();
    let mut out = batch.new_output();
    batch.reset(&[5], &mut out).unwrap();
    let state = batch.snapshot(0, 3);
    let msg = msgs::state_to_msg(&state, msgs::sim_time(3, 0, 60));
    assert_eq!(
        msg.header.stamp,
        Time {
            sec: 183,
            nanosec: 0
        }
    );
    assert_eq!(msg.header.frame_id, "world");
    assert_eq!(msgs::state_from_msg(&msg).unwrap(), state);
    let back: EnvState = cdr::decode(&cdr::encode(&msg).unwrap()).unwrap();
    assert_eq!(back, msg);
}

fn arb_action() -> impl Strategy<Value = AgentAction> {
    (
        any::<i32>(),
        any::<u32>(),
        ".{0,12}",
        ".{0,12}",
        any::<u32>(),
        prop::collection::vec(any::<f32>(), 0..8),
    )
        .prop_map(
            |(sec, nanosec, frame_id, agent_id, step, data)| AgentAction {
                header: Header {
                    stamp: Time { sec, nanosec },
                    frame_id,
                },
                agent_id,
                step,
                data,
            },
        )
}

proptest! {
    #[test]
    fn actions_round_trip(msg in arb_action()) {
        let back: AgentAction = cdr::decode(&cdr::encode(&msg).unwrap()).unwrap();
        // Bit for bit, NaN payloads included.
        prop_assert_eq!(
            back.data.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            msg.data.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        prop_assert_eq!(back.agent_id, msg.agent_id);
        prop_assert_eq!(back.step, msg.step);
        prop_assert_eq!(back.header, msg.header);
    }

    /// Whatever arrives on a topic, decoding gives a message or an error, never a panic.
    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..256), le in any::<bool>()) {
        let mut bytes = bytes;
        if bytes.len() >= 2 {
            bytes[0] = 0;
            bytes[1] = le as u8;
        }
        let _ = cdr::decode::<AgentAction>(&bytes);
        let _ = cdr::decode::<AgentObservation>(&bytes);
        let _ = cdr::decode::<EnvState>(&bytes);
        let _ = cdr::decode::<TrainingProgress>(&bytes);
        let _ = cdr::decode::<MarkerArray>(&bytes);
        let _ = cdr::decode::<msgs::rosgraph_msgs::Clock>(&bytes);
    }
}

#[test]
fn encode_into_appends_what_encode_gives() {
    let a = msgs::mcaa_msgs::AgentAction {
        agent_id: "drone_2".into(),
        step: 9,
        data: vec![0.25, 1.0, -3.0],
        ..Default::default()
    };
    let c = msgs::rosgraph_msgs::Clock::default();
    let mut buf = vec![7u8; 3]; // any offset: CDR aligns from each message's own start
    msgs::cdr::encode_into(&mut buf, &a).unwrap();
    let mid = buf.len();
    msgs::cdr::encode_into(&mut buf, &c).unwrap();
    assert_eq!(&buf[3..mid], &msgs::cdr::encode(&a).unwrap()[..]);
    assert_eq!(&buf[mid..], &msgs::cdr::encode(&c).unwrap()[..]);
}

#[test]
fn the_hand_written_observation_encoder_gives_the_serde_bytes() {
    // Every alignment case: ids and frames of lengths 0 to 9, data of 0, 1, 27 and 903 values.
    for (k, n) in [0usize, 1, 27, 903].into_iter().enumerate() {
        for id_len in 0..10 {
            let o = msgs::mcaa_msgs::AgentObservation {
                header: msgs::std_msgs::Header {
                    stamp: msgs::builtin_interfaces::Time {
                        sec: -3 + k as i32 * 1000,
                        nanosec: 7 + id_len as u32,
                    },
                    frame_id: "w".repeat((id_len + k) % 6),
                },
                agent_id: "r".repeat(id_len),
                species: (id_len % 3) as u8,
                step: 60 - id_len as u32,
                data: (0..n).map(|i| i as f32 * 0.37 - 2.0).collect(),
                done: id_len % 2 == 1,
            };
            let mut fast = vec![9u8; id_len % 4];
            let start = fast.len();
            msgs::cdr::encode_observation_into(&mut fast, &o);
            assert_eq!(
                &fast[start..],
                &msgs::cdr::encode(&o).unwrap()[..],
                "{n} values, id {id_len}"
            );
        }
    }
}

fn fields_of(list: Vec<Field>) -> Vec<(String, String)> {
    list.into_iter()
        .map(|Field { name, ros_type }| (ros_type, name.to_string()))
        .collect()
}

/// Every `.srv` file's request and response against its Rust types (an empty half is the one
/// dummy byte ROS 2 gives it), every file has a type, and CMake generates each.
#[test]
fn every_srv_file_matches_its_rust_types() {
    let dir = format!("{}/srv", env!("CARGO_MANIFEST_DIR"));
    let cmake =
        std::fs::read_to_string(format!("{}/CMakeLists.txt", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let defs = msgs::mcaa_srv::definitions();
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let mut known: Vec<String> = defs.iter().map(|(n, _, _)| format!("{n}.srv")).collect();
    known.sort();
    assert_eq!(files, known);
    let dummy = vec![(
        "uint8".to_string(),
        "structure_needs_at_least_one_member".to_string(),
    )];
    for (name, request, response) in defs {
        let text = std::fs::read_to_string(format!("{dir}/{name}.srv")).unwrap();
        let (q, r) = text.split_once("\n---\n").expect("a .srv has a --- line");
        let (mut want_q, _) = parse_msg(q, "mcaa_msgs");
        let (want_r, _) = parse_msg(r, "mcaa_msgs");
        if want_q.is_empty() {
            want_q = dummy.clone();
        }
        assert_eq!(fields_of(request), want_q, "{name} request");
        assert_eq!(fields_of(response), want_r, "{name} response");
        assert!(
            cmake.contains(&format!("\"srv/{name}.srv\"")),
            "{name}.srv missing from CMakeLists.txt"
        );
    }
}

/// lifecycle_msgs as Jazzy defines it, and a request's CDR worked out by hand.
#[test]
fn lifecycle_messages_are_jazzys() {
    use msgs::lifecycle_msgs::{
        ChangeState, GetAvailableTransitions, GetState, State, Transition, TransitionEvent,
    };
    use msgs::{RosService, ServicePart};
    assert_eq!(
        rust_fields::<State>(),
        f(&[("uint8", "id"), ("string", "label")])
    );
    assert_eq!(
        rust_fields::<TransitionEvent>(),
        f(&[
            ("uint64", "timestamp"),
            ("lifecycle_msgs/Transition", "transition"),
            ("lifecycle_msgs/State", "start_state"),
            ("lifecycle_msgs/State", "goal_state"),
        ])
    );
    assert!(State::definition().contains("uint8 PRIMARY_STATE_ACTIVE = 3\n"));
    assert!(State::definition().contains("uint8 TRANSITION_STATE_ERRORPROCESSING = 15\n"));
    assert!(Transition::definition().contains("uint8 TRANSITION_ACTIVE_SHUTDOWN = 7\n"));
    assert!(Transition::definition().contains("uint8 TRANSITION_ON_DEACTIVATE_SUCCESS = 40\n"));
    assert_eq!(
        fields_of(<ChangeState as RosService>::Request::fields()),
        f(&[("lifecycle_msgs/Transition", "transition")])
    );
    assert_eq!(
        fields_of(<GetState as RosService>::Response::fields()),
        f(&[("lifecycle_msgs/State", "current_state")])
    );
    assert_eq!(
        fields_of(<GetAvailableTransitions as RosService>::Response::fields()),
        f(&[(
            "lifecycle_msgs/TransitionDescription[]",
            "available_transitions"
        )])
    );
    // change_state(activate): uint8 3, padding to 4, the label's length 9 and "activate\0".
    let req = msgs::lifecycle_msgs::ChangeStateRequest {
        transition: Transition {
            id: 3,
            label: "activate".into(),
        },
    };
    let bytes = cdr::encode(&req).unwrap();
    assert_eq!(
        hex(&bytes),
        "00 01 00 00 03 00 00 00 09 00 00 00 61 63 74 69 76 61 74 65 00"
    );
}
