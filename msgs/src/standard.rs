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

    impl Quaternion {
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

pub mod sensor_msgs {
    use crate::message;
    use crate::std_msgs::Header;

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
