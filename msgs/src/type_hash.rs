//! The type hash of REP-2011 (RIHS01), the hash Jazzy puts in each endpoint's USER_DATA and in a
//! bag's `type_description_hash`: SHA-256 of the type description (the type's fields and every
//! type it references, sorted by name, default values left out) written as JSON the way
//! `rosidl_generator_type_description` writes it.

use crate::message::{Field, MessageDef};

/// Every message type the crate defines, by `pkg/msg/Type`, with its type hash.
pub fn type_hashes() -> &'static [(&'static str, String)] {
    use crate::RosMessage;
    static HASHES: std::sync::OnceLock<Vec<(&'static str, String)>> = std::sync::OnceLock::new();
    macro_rules! each {
        ($($t:ty),* $(,)?) => { vec![$((<$t>::TYPE_NAME, <$t>::type_hash())),*] };
    }
    HASHES.get_or_init(|| {
        use crate::{
            builtin_interfaces as bi, geometry_msgs as gm, lifecycle_msgs as lm, mcaa_msgs as mm,
            nav_msgs as nm, rosgraph_msgs as rg, sensor_msgs as sm, std_msgs as st,
            visualization_msgs as vm,
        };
        each![
            bi::Time,
            bi::Duration,
            st::Header,
            st::ColorRGBA,
            rg::Clock,
            gm::Point,
            gm::Pose,
            gm::Quaternion,
            gm::Vector3,
            gm::Twist,
            gm::TwistStamped,
            gm::PointStamped,
            gm::PoseStamped,
            gm::PoseWithCovariance,
            gm::TwistWithCovariance,
            nm::Odometry,
            st::Bool,
            sm::CompressedImage,
            sm::BatteryState,
            vm::Marker,
            vm::MarkerArray,
            vm::MeshFile,
            vm::UVCoordinate,
            lm::State,
            lm::Transition,
            lm::TransitionDescription,
            lm::TransitionEvent,
            mm::AgentObservation,
            mm::AgentAction,
            mm::AgentState,
            mm::PoiState,
            mm::EnvState,
            mm::TrainingProgress,
        ]
    })
}

/// Every service type the crate defines, by `pkg/srv/Name`, with its type hash.
pub fn service_type_hashes() -> &'static [(String, String)] {
    use crate::RosService;
    static HASHES: std::sync::OnceLock<Vec<(String, String)>> = std::sync::OnceLock::new();
    macro_rules! each {
        ($($t:ty),* $(,)?) => { vec![$((<$t>::type_name(), <$t>::type_hash())),*] };
    }
    HASHES.get_or_init(|| {
        use crate::{lifecycle_msgs as lm, mcaa_srv as ms, std_srvs as ss};
        each![
            ms::StartEpisode,
            ms::StopEpisode,
            ms::LoadBundle,
            lm::ChangeState,
            lm::GetState,
            lm::GetAvailableStates,
            lm::GetAvailableTransitions,
            ss::SetBool,
        ]
    })
}

/// The types of the endpoints ros2-client makes for every node (`/rosout`, `/parameter_events`,
/// `/ros_discovery_info` and the six parameter services), which this crate does not define, with
/// the type hashes rosidl gives them in Jazzy (a test holds each to the installed packages' type
/// descriptions).
pub const CLIENT_TYPE_HASHES: &[(&str, &str)] = &[
    (
        "rcl_interfaces/msg/Log",
        "RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac",
    ),
    (
        "rcl_interfaces/msg/ParameterEvent",
        "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204",
    ),
    (
        "rmw_dds_common/msg/ParticipantEntitiesInfo",
        "RIHS01_91a0593bacdcc50ea9bdcf849a938b128412cc1ea821245c663bcd26f83c295e",
    ),
    (
        "rcl_interfaces/srv/GetParameters",
        "RIHS01_bf9803d5c74cf989a5de3e0c2e99444599a627c7ff75f97b8c05b01003675cbc",
    ),
    (
        "rcl_interfaces/srv/GetParameterTypes",
        "RIHS01_da199c878688b3e530bdfe3ca8f74cb9fa0c303101e980a9e8f260e25e1c80ca",
    ),
    (
        "rcl_interfaces/srv/SetParameters",
        "RIHS01_56eed9a67e169f9cb6c1f987bc88f868c14a8fc9f743a263bc734c154015d7e0",
    ),
    (
        "rcl_interfaces/srv/SetParametersAtomically",
        "RIHS01_0e192ef259c07fc3c07a13191d27002222e65e00ccec653ca05e856f79285fcd",
    ),
    (
        "rcl_interfaces/srv/ListParameters",
        "RIHS01_3e6062bfbb27bfb8730d4cef2558221f51a11646d78e7bb30a1e83afac3aad9d",
    ),
    (
        "rcl_interfaces/srv/DescribeParameters",
        "RIHS01_845b484d71eb0673dae682f2e3ba3c4851a65a3dcfb97bddd82c5b57e91e4cff",
    ),
];

/// Every DDS type name an mcaa endpoint may carry (`pkg::msg::dds_::Type_`, and a service's
/// `pkg::srv::dds_::Name_Request_` and `_Response_`), with the type hash ROS 2 announces for it.
pub fn dds_type_hashes() -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = type_hashes()
        .iter()
        .map(|(n, h)| (crate::dds_type_name(n), h.clone()))
        .collect();
    let services = service_type_hashes()
        .iter()
        .map(|(n, h)| (n.as_str(), h.as_str()))
        .chain(CLIENT_TYPE_HASHES.iter().copied());
    for (name, hash) in services {
        if name.contains("/srv/") {
            for part in ["Request", "Response"] {
                let dds = crate::dds_type_name(&format!("{name}_{part}"));
                out.push((dds, hash.to_string()));
            }
        } else {
            out.push((crate::dds_type_name(name), hash.to_string()));
        }
    }
    out
}

/// The type hash of `type_name` (`pkg/msg/Type`), if the crate defines that type.
pub fn type_hash_of(type_name: &str) -> Option<&'static str> {
    type_hashes()
        .iter()
        .find(|(n, _)| *n == type_name)
        .map(|(_, h)| h.as_str())
}

/// `RIHS01_<hex>` of the message `type_name` (`pkg/msg/Type`) with `fields`, whose nested types
/// are among `dependencies`.
pub fn rihs01(type_name: &str, fields: &[Field], dependencies: &[MessageDef]) -> String {
    let mut referenced: Vec<(String, &[Field])> = dependencies
        .iter()
        .map(|d| (long_name(&d.name), d.fields.as_slice()))
        .collect();
    referenced.sort_by(|a, b| a.0.cmp(&b.0));
    referenced.dedup_by(|a, b| a.0 == b.0);
    let mut json = String::from("{\"type_description\": ");
    description(&mut json, type_name, fields);
    json.push_str(", \"referenced_type_descriptions\": [");
    for (k, (name, fields)) in referenced.iter().enumerate() {
        if k > 0 {
            json.push_str(", ");
        }
        description(&mut json, name, fields);
    }
    json.push_str("]}");
    let digest = sha256(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    format!("RIHS01_{hex}")
}

/// `pkg/Type` as `pkg/msg/Type`.
fn long_name(short: &str) -> String {
    match short.split_once('/') {
        Some((pkg, ty)) if !ty.contains('/') => format!("{pkg}/msg/{ty}"),
        _ => short.to_string(),
    }
}

fn description(json: &mut String, type_name: &str, fields: &[Field]) {
    json.push_str("{\"type_name\": \"");
    json.push_str(type_name);
    json.push_str("\", \"fields\": [");
    // rosidl gives a message without fields one, so that every structure has a member.
    let dummy = [Field {
        name: "structure_needs_at_least_one_member",
        ros_type: "uint8".into(),
    }];
    let fields = if fields.is_empty() {
        &dummy[..]
    } else {
        fields
    };
    for (k, f) in fields.iter().enumerate() {
        if k > 0 {
            json.push_str(", ");
        }
        let t = FieldType::parse(&f.ros_type);
        json.push_str(&format!(
            "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": \"{}\"}}}}",
            f.name, t.id, t.capacity, t.string_capacity, t.nested
        ));
    }
    json.push_str("]}");
}

/// A field's type as `type_description_interfaces/FieldType` holds it.
#[derive(Debug, PartialEq, Eq)]
struct FieldType {
    id: u8,
    capacity: u64,
    string_capacity: u64,
    nested: String,
}

impl FieldType {
    /// From a `.msg` type with packages spelled out: `float32`, `string<=8`, `pkg/Type[]`,
    /// `uint8[4]`, `pkg/Type[<=3]`.
    fn parse(ros_type: &str) -> FieldType {
        let (base, array) = match ros_type.find('[') {
            Some(i) => (&ros_type[..i], Some(&ros_type[i + 1..ros_type.len() - 1])),
            None => (ros_type, None),
        };
        let (offset, capacity) = match array {
            None => (0, 0),
            Some("") => (144, 0),
            Some(n) => match n.strip_prefix("<=") {
                Some(b) => (96, b.parse().unwrap_or(0)),
                None => (48, n.parse().unwrap_or(0)),
            },
        };
        let (base, string_capacity) = match base.split_once("<=") {
            Some((b, n)) => (b, n.parse().unwrap_or(0)),
            None => (base, 0),
        };
        let (id, nested) = match base {
            "int8" => (2, ""),
            // `char` is uint8 in ROS 2 .msg files, `byte` an octet.
            "uint8" | "char" => (3, ""),
            "int16" => (4, ""),
            "uint16" => (5, ""),
            "int32" => (6, ""),
            "uint32" => (7, ""),
            "int64" => (8, ""),
            "uint64" => (9, ""),
            "float32" => (10, ""),
            "float64" => (11, ""),
            "bool" => (15, ""),
            "byte" => (16, ""),
            "string" if string_capacity > 0 => (21, ""),
            "string" => (17, ""),
            "wstring" if string_capacity > 0 => (22, ""),
            "wstring" => (18, ""),
            nested => (1, nested),
        };
        FieldType {
            id: id + offset,
            capacity,
            string_capacity,
            nested: if nested.is_empty() {
                String::new()
            } else {
                long_name(nested)
            },
        }
    }
}

/// SHA-256 (FIPS 180-4): the one digest the type hash needs, too small a need for a crate.
pub fn sha256(data: &[u8]) -> [u8; 32] {
    const K: [u32; 64] = [
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
        0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
        0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
        0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
        0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
        0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
        0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
        0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2,
    ];
    let mut h: [u32; 8] = [
        0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab,
        0x5be0cd19,
    ];
    let mut msg = data.to_vec();
    msg.push(0x80);
    while msg.len() % 64 != 56 {
        msg.push(0);
    }
    msg.extend_from_slice(&((data.len() as u64) * 8).to_be_bytes());
    for block in msg.chunks_exact(64) {
        let mut w = [0u32; 64];
        for (i, word) in block.chunks_exact(4).enumerate() {
            w[i] = u32::from_be_bytes([word[0], word[1], word[2], word[3]]);
        }
        for i in 16..64 {
            let s0 = w[i - 15].rotate_right(7) ^ w[i - 15].rotate_right(18) ^ (w[i - 15] >> 3);
            let s1 = w[i - 2].rotate_right(17) ^ w[i - 2].rotate_right(19) ^ (w[i - 2] >> 10);
            w[i] = w[i - 16]
                .wrapping_add(s0)
                .wrapping_add(w[i - 7])
                .wrapping_add(s1);
        }
        let [mut a, mut b, mut c, mut d, mut e, mut f, mut g, mut hh] = h;
        for i in 0..64 {
            let s1 = e.rotate_right(6) ^ e.rotate_right(11) ^ e.rotate_right(25);
            let ch = (e & f) ^ (!e & g);
            let t1 = hh
                .wrapping_add(s1)
                .wrapping_add(ch)
                .wrapping_add(K[i])
                .wrapping_add(w[i]);
            let s0 = a.rotate_right(2) ^ a.rotate_right(13) ^ a.rotate_right(22);
            let maj = (a & b) ^ (a & c) ^ (b & c);
            let t2 = s0.wrapping_add(maj);
            hh = g;
            g = f;
            f = e;
            e = d.wrapping_add(t1);
            d = c;
            c = b;
            b = a;
            a = t1.wrapping_add(t2);
        }
        for (x, y) in h.iter_mut().zip([a, b, c, d, e, f, g, hh]) {
            *x = x.wrapping_add(y);
        }
    }
    let mut out = [0u8; 32];
    for (i, x) in h.iter().enumerate() {
        out[i * 4..i * 4 + 4].copy_from_slice(&x.to_be_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(d: [u8; 32]) -> String {
        d.iter().map(|b| format!("{b:02x}")).collect()
    }

    #[test]
    fn sha256_of_the_fips_examples() {
        assert_eq!(
            hex(sha256(b"")),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        assert_eq!(
            hex(sha256(b"abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            hex(sha256(
                b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"
            )),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"
        );
        // A message of a million bytes: many blocks, and a length that needs its high bits.
        assert_eq!(
            hex(sha256(&vec![b'a'; 1_000_000])),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0"
        );
    }

    #[test]
    fn field_types_as_rosidl_numbers_them() {
        let t = |s: &str| {
            let f = FieldType::parse(s);
            (f.id, f.capacity, f.string_capacity, f.nested)
        };
        assert_eq!(t("float32"), (10, 0, 0, String::new()));
        assert_eq!(t("string"), (17, 0, 0, String::new()));
        assert_eq!(t("string<=8"), (21, 0, 8, String::new()));
        assert_eq!(t("uint8[4]"), (51, 4, 0, String::new()));
        assert_eq!(t("float64[<=3]"), (107, 3, 0, String::new()));
        assert_eq!(
            t("std_msgs/Header"),
            (1, 0, 0, "std_msgs/msg/Header".into())
        );
        assert_eq!(
            t("geometry_msgs/Point[]"),
            (145, 0, 0, "geometry_msgs/msg/Point".into())
        );
        assert_eq!(t("string[]"), (161, 0, 0, String::new()));
    }

    #[test]
    fn std_msgs_string_has_jazzys_hash() {
        // From Jazzy's share/std_msgs/msg/String.json.
        let fields = [Field {
            name: "data",
            ros_type: "string".into(),
        }];
        assert_eq!(
            rihs01("std_msgs/msg/String", &fields, &[]),
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
        );
    }
}
