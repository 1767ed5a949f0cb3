//! What every message type knows of itself: its ROS 2 name, its fields in `.msg` order with their
//! ROS types, and its definition text (the `ros2msg` schema that bags carry).

use serde::Serialize;
use serde::de::DeserializeOwned;

/// One field of a message: its name and its ROS type (`float32`, `std_msgs/Header`,
/// `mcaa_msgs/AgentState[]`, ...).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    pub ros_type: String,
}

/// A field's name as ROS spells it: `type`, not Rust's raw `r#type`.
pub fn field_name(rust: &'static str) -> &'static str {
    rust.strip_prefix("r#").unwrap_or(rust)
}

/// A message definition found among a message's dependencies.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MessageDef {
    /// `pkg/Type`.
    pub name: String,
    pub definition: String,
    /// Its fields in wire order, ROS types spelled out ([`RosMessage::fields`]).
    pub fields: Vec<Field>,
}

/// A Rust type with a ROS 2 type: the primitives, `String`, `Vec<T>` (unbounded sequences) and
/// every message.
pub trait RosType {
    /// The type as a `.msg` field names it, packages spelled out.
    fn ros_type() -> String;
    /// Adds the messages this type is or contains to `out`, each once.
    fn collect_messages(_out: &mut Vec<MessageDef>) {}
}

macro_rules! primitive {
    ($($t:ty => $n:literal),* $(,)?) => {
        $(impl RosType for $t {
            fn ros_type() -> String {
                $n.to_string()
            }
        })*
    };
}

primitive! {
    bool => "bool", u8 => "uint8", i8 => "int8", u16 => "uint16", i16 => "int16",
    u32 => "uint32", i32 => "int32", u64 => "uint64", i64 => "int64",
    f32 => "float32", f64 => "float64", String => "string",
}

impl<T: RosType> RosType for Vec<T> {
    fn ros_type() -> String {
        format!("{}[]", T::ros_type())
    }
    fn collect_messages(out: &mut Vec<MessageDef>) {
        T::collect_messages(out)
    }
}

/// A ROS 2 message type.
pub trait RosMessage:
    RosType + Serialize + DeserializeOwned + Clone + Default + PartialEq + std::fmt::Debug
{
    /// The package, e.g. `mcaa_msgs`.
    const PACKAGE: &'static str;
    /// The type within its package, e.g. `EnvState`.
    const NAME: &'static str;
    /// `pkg/msg/Type`, the name `ros2 topic`, rosbag2 and MCAP channels use.
    const TYPE_NAME: &'static str;
    /// The fields in wire order.
    fn fields() -> Vec<Field>;
    /// The definition text: the `.msg` file for mcaa's own messages, the field list (and
    /// constants) for the standard ones.
    fn definition() -> String;
    /// The messages its fields use, recursively, each once.
    fn dependencies() -> Vec<MessageDef>;

    /// The `ros2msg` schema of MCAP and rosbag2: the definition, then each dependency after a
    /// line of 80 `=` and `MSG: pkg/Type`.
    fn schema() -> String {
        let mut s = Self::definition();
        for d in Self::dependencies() {
            if !s.ends_with('\n') {
                s.push('\n');
            }
            s.push_str(&"=".repeat(80));
            s.push_str("\nMSG: ");
            s.push_str(&d.name);
            s.push('\n');
            s.push_str(&d.definition);
        }
        s
    }

    /// The type hash of REP-2011 (`RIHS01_` and 64 hex digits), as Jazzy's rosidl computes it
    /// ([`crate::type_hash`]).
    fn type_hash() -> String {
        crate::type_hash::rihs01(Self::TYPE_NAME, &Self::fields(), &Self::dependencies())
    }

    /// The DDS type name: `pkg::msg::dds_::Type_`.
    fn dds_type_name() -> String {
        dds_type_name(Self::TYPE_NAME)
    }
}

/// The DDS name of ROS type `pkg/msg/Type`: `pkg::msg::dds_::Type_`.
pub fn dds_type_name(type_name: &str) -> String {
    match type_name.rsplit_once('/') {
        Some((path, leaf)) => format!("{}::dds_::{leaf}_", path.replace('/', "::")),
        None => format!("{type_name}_"),
    }
}

/// Declares a message once: the struct (fields in wire order, serde for CDR), its [`RosType`]
/// and [`RosMessage`]. `file "X.msg"` takes the definition from `msgs/msg/X.msg`; `constants
/// [...]` generates it from the fields, after the given constant lines.
#[macro_export]
#[doc(hidden)]
macro_rules! message {
    (
        $(#[$meta:meta])* $pkg:literal, $name:ident, file $file:literal
        { $($(#[$fmeta:meta])* $field:ident : $ty:ty),* $(,)? }
    ) => {
        $crate::message!(@struct $(#[$meta])* $pkg, $name { $($(#[$fmeta])* $field : $ty),* }
            include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/msg/", $file)).to_string());
    };
    (
        $(#[$meta:meta])* $pkg:literal, $name:ident, constants [$($c:literal),* $(,)?]
        { $($(#[$fmeta:meta])* $field:ident : $ty:ty),* $(,)? }
    ) => {
        $crate::message!(@struct $(#[$meta])* $pkg, $name { $($(#[$fmeta])* $field : $ty),* } {
            let mut s = String::new();
            $(s.push_str($c); s.push('\n');)*
            $(s.push_str(&format!(
                "{} {}\n",
                <$ty as $crate::RosType>::ros_type(),
                $crate::message::field_name(stringify!($field)),
            ));)*
            s
        });
    };
    (
        @struct $(#[$meta:meta])* $pkg:literal, $name:ident
        { $($(#[$fmeta:meta])* $field:ident : $ty:ty),* } $definition:expr
    ) => {
        $(#[$meta])*
        #[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
        pub struct $name {
            $($(#[$fmeta])* pub $field: $ty),*
        }

        impl $crate::RosType for $name {
            fn ros_type() -> String {
                concat!($pkg, "/", stringify!($name)).to_string()
            }
            fn collect_messages(out: &mut Vec<$crate::message::MessageDef>) {
                let name = <$name as $crate::RosType>::ros_type();
                if out.iter().any(|d| d.name == name) {
                    return;
                }
                out.push($crate::message::MessageDef {
                    name,
                    definition: <$name as $crate::RosMessage>::definition(),
                    fields: <$name as $crate::RosMessage>::fields(),
                });
                $(<$ty as $crate::RosType>::collect_messages(out);)*
            }
        }

        impl $crate::RosMessage for $name {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = stringify!($name);
            const TYPE_NAME: &'static str = concat!($pkg, "/msg/", stringify!($name));
            fn fields() -> Vec<$crate::Field> {
                vec![$($crate::Field {
                    name: $crate::message::field_name(stringify!($field)),
                    ros_type: <$ty as $crate::RosType>::ros_type(),
                }),*]
            }
            fn definition() -> String {
                $definition
            }
            fn dependencies() -> Vec<$crate::message::MessageDef> {
                let mut out = Vec::new();
                $(<$ty as $crate::RosType>::collect_messages(&mut out);)*
                out
            }
        }

        #[cfg(feature = "dds")]
        impl ros2_client::Message for $name {}
    };
}
