//! The standard ROS 2 (Jazzy) messages mcaa puts on the wire, field for field as in their
//! packages (`builtin_interfaces`, `std_msgs`, `rosgraph_msgs`, `geometry_msgs`, `sensor_msgs`,
//! `visualization_msgs`), so that rclpy, RViz, Foxglove and rosbag2 decode them.

pub mod builtin_interfaces {
    use crate::message;

    message! {
        /// A point in time: seconds and nanoseconds (since the start of the simulation, for
        /// mcaa's simulation time).
        "builtin_interfaces", Time, constants [] {
            sec: i32,
            nanosec: u32,
        }
    }

    message! {
        "builtin_interfaces", Duration, constants [] {
            sec: i32,
            nanosec: u32,
        }
    }

    // Plain values, passed around like the integers they are.
    impl Copy for Time {}
    impl Copy for Duration {}

    impl Time {
        /// Whole seconds.
        pub fn from_secs(sec: u32) -> Time {
            Time {
                sec: sec.min(i32::MAX as u32) as i32,
                nanosec: 0,
            }
        }

        /// Nanoseconds since zero; negative times count as zero.
        pub fn as_nanos(&self) -> u64 {
            (self.sec.max(0) as u64) * 1_000_000_000 + self.nanosec as u64
        }
    }
}

pub mod std_msgs {
    use crate::builtin_interfaces::Time;
    use crate::message;

    message! {
        "std_msgs", Header, constants [] {
            stamp: Time,
            frame_id: String,
        }
    }

    message! {
        "std_msgs", Bool, constants [] {
            data: bool,
        }
    }

    message! {
        "std_msgs", ColorRGBA, constants [] {
            r: f32,
            g: f32,
            b: f32,
            a: f32,
        }
    }
}

pub mod rosgraph_msgs {
    use crate::builtin_interfaces::Time;
    use crate::message;

    message! {
        /// `/clock`: the simulation time, so that nodes with `use_sim_time` follow it.
        "rosgraph_msgs", Clock, constants [] {
            clock: Time,
        }
    }
}

pub mod geometry_msgs {
    use crate::message;
    use crate::std_msgs::Header;

    message! {
        "geometry_msgs", Point, constants [] {
            x: f64,
            y: f64,
            z: f64,
        }
    }

    message! {
        "geometry_msgs", Vector3, constants [] {
            x: f64,
            y: f64,
            z: f64,
        }
    }

    message! {
        /// Identity by [`Quaternion::identity`]; the derived default (all zeros) is what ROS's
        /// default-constructed message is not, so markers use `identity`.
        "geometry_msgs", Quaternion, constants [] {
            x: f64,
            y: f64,
            z: f64,
            w: f64,
        }
    }

    message! {
        "geometry_msgs", Pose, constants [] {
            position: Point,
            orientation: Quaternion,
        }
    }

    message! {
        "geometry_msgs", Twist, constants [] {
            linear: Vector3,
            angular: Vector3,
        }
    }

    message! {
        "geometry_msgs", TwistStamped, constants [] {
            header: Header,
            twist: Twist,
        }
    }

    message! {
        /// A point in a frame: what a fleet's detector reports a POI with.
        "geometry_msgs", PointStamped, constants [] {
            header: Header,
            point: Point,
        }
    }

    message! {
        "geometry_msgs", PoseStamped, constants [] {
            header: Header,
            pose: Pose,
        }
    }

    message! {
        "geometry_msgs", PoseWithCovariance, constants [] {
            pose: Pose,
            covariance: Covariance,
        }
    }

    message! {
        "geometry_msgs", TwistWithCovariance, constants [] {
            twist: Twist,
            covariance: Covariance,
        }
    }

    /// A 6 x 6 covariance, row-major (`float64[36]`): a fixed-size array, so no length on the
    /// wire. serde derives arrays only up to 32, so it is written by hand.
    #[derive(Clone, Debug, PartialEq)]
    pub struct Covariance(pub [f64; 36]);

    impl Default for Covariance {
        fn default() -> Self {
            Covariance([0.0; 36])
        }
    }

    impl crate::RosType for Covariance {
        fn ros_type() -> String {
            "float64[36]".into()
        }
    }

    impl serde::Serialize for Covariance {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeTuple;
            let mut t = s.serialize_tuple(36)?;
            for v in &self.0 {
                t.serialize_element(v)?;
            }
            t.end()
        }
    }

    impl<'de> serde::Deserialize<'de> for Covariance {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct Visit;
            impl<'de> serde::de::Visitor<'de> for Visit {
                type Value = Covariance;
                fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                    f.write_str("36 float64")
                }
                fn visit_seq<A: serde::de::SeqAccess<'de>>(
                    self,
                    mut a: A,
                ) -> Result<Covariance, A::Error> {
                    let mut c = [0.0; 36];
                    for (k, v) in c.iter_mut().enumerate() {
                        *v = a
                            .next_element()?
                            .ok_or_else(|| serde::de::Error::invalid_length(k, &self))?;
                    }
                    Ok(Covariance(c))
                }
            }
            d.deserialize_tuple(36, Visit)
        }
    }

    impl Quaternion {
        /// The rotation by `yaw` about z.
        pub fn from_yaw(yaw: f64) -> Quaternion {
            let (s, c) = (yaw / 2.0).sin_cos();
            Quaternion {
                x: 0.0,
                y: 0.0,
                z: s,
                w: c,
            }
        }

        /// The heading (rotation about z) of this orientation; roll and pitch are ignored.
        pub fn yaw(&self) -> f64 {
            let (x, y, z, w) = (self.x, self.y, self.z, self.w);
            (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
        }

        pub fn identity() -> Quaternion {
            Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }
        }
    }
}

pub mod nav_msgs {
    use crate::geometry_msgs::{PoseWithCovariance, TwistWithCovariance};
    use crate::message;
    use crate::std_msgs::Header;

    message! {
        "nav_msgs", Odometry, constants [] {
            header: Header,
            child_frame_id: String,
            pose: PoseWithCovariance,
            twist: TwistWithCovariance,
        }
    }
}

pub mod sensor_msgs {
    use crate::message;
    use crate::std_msgs::Header;

    message! {
        /// A robot's battery: a fleet reads `percentage` (0 to 1) as the energy its policy sees.
        "sensor_msgs", BatteryState, constants [] {
            header: Header,
            voltage: f32,
            temperature: f32,
            current: f32,
            charge: f32,
            capacity: f32,
            design_capacity: f32,
            percentage: f32,
            power_supply_status: u8,
            power_supply_health: u8,
            power_supply_technology: u8,
            present: bool,
            cell_voltage: Vec<f32>,
            cell_temperature: Vec<f32>,
            location: String,
            serial_number: String,
        }
    }

    message! {
        "sensor_msgs", CompressedImage, constants [] {
            header: Header,
            format: String,
            data: Vec<u8>,
        }
    }
}

pub mod visualization_msgs {
    use crate::builtin_interfaces::Duration;
    use crate::geometry_msgs::{Point, Pose, Vector3};
    use crate::message;
    use crate::sensor_msgs::CompressedImage;
    use crate::std_msgs::{ColorRGBA, Header};

    message! {
        "visualization_msgs", UVCoordinate, constants [] {
            u: f32,
            v: f32,
        }
    }

    message! {
        "visualization_msgs", MeshFile, constants [] {
            filename: String,
            data: Vec<u8>,
        }
    }

    message! {
        /// One RViz / Foxglove marker, as in Jazzy (with the texture and mesh fields).
        "visualization_msgs", Marker, constants [
            "int32 ARROW=0", "int32 CUBE=1", "int32 SPHERE=2", "int32 CYLINDER=3",
            "int32 LINE_STRIP=4", "int32 LINE_LIST=5", "int32 CUBE_LIST=6", "int32 SPHERE_LIST=7",
            "int32 POINTS=8", "int32 TEXT_VIEW_FACING=9", "int32 MESH_RESOURCE=10",
            "int32 TRIANGLE_LIST=11", "int32 ARROW_STRIP=12",
            "int32 ADD=0", "int32 MODIFY=0", "int32 DELETE=2", "int32 DELETEALL=3",
        ] {
            header: Header,
            ns: String,
            id: i32,
            r#type: i32,
            action: i32,
            pose: Pose,
            scale: Vector3,
            color: ColorRGBA,
            lifetime: Duration,
            frame_locked: bool,
            points: Vec<Point>,
            colors: Vec<ColorRGBA>,
            texture_resource: String,
            texture: CompressedImage,
            uv_coordinates: Vec<UVCoordinate>,
            text: String,
            mesh_resource: String,
            mesh_file: MeshFile,
            mesh_use_embedded_materials: bool,
        }
    }

    message! {
        "visualization_msgs", MarkerArray, constants [] {
            markers: Vec<Marker>,
        }
    }

    /// The marker types and actions used.
    pub mod marker {
        pub const CUBE: i32 = 1;
        pub const SPHERE: i32 = 2;
        pub const CYLINDER: i32 = 3;
        pub const LINE_STRIP: i32 = 4;
        pub const TEXT_VIEW_FACING: i32 = 9;
        pub const ADD: i32 = 0;
        pub const DELETEALL: i32 = 3;
    }
}

#[cfg(test)]
mod tests {
    use super::geometry_msgs::{Covariance, Quaternion};
    use super::nav_msgs::Odometry;
    use super::std_msgs::Header;

    #[test]
    fn an_odometry_has_the_cdr_layout_counted_by_hand_and_reads_back() {
        let mut o = Odometry {
            header: Header {
                frame_id: "odom".into(),
                ..Header::default()
            },
            child_frame_id: "base_link".into(),
            ..Odometry::default()
        };
        o.pose.pose.orientation = Quaternion::from_yaw(0.5);
        o.pose.covariance = Covariance(std::array::from_fn(|k| k as f64));
        let bytes = crate::cdr::encode(&o).unwrap();
        // Payload: stamp 8, "odom\0" 4 + 5 = 17, pad to 20, "base_link\0" 4 + 10 = 34, pad to
        // 40 for the f64s, pose 7 x 8 = 96, covariance 36 x 8 (no length: a fixed array) = 384,
        // twist 6 x 8 = 432, covariance 720; and the 4-byte encapsulation header.
        assert_eq!(bytes.len(), 4 + 720);
        assert_eq!(&bytes[4 + 96..4 + 104], &0.0f64.to_le_bytes());
        assert_eq!(&bytes[4 + 104..4 + 112], &1.0f64.to_le_bytes());
        let back: Odometry = crate::cdr::decode(&bytes).unwrap();
        assert_eq!(back, o);
        assert!((back.pose.pose.orientation.yaw() - 0.5).abs() < 1e-12);
    }
}
