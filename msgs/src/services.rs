//! The services of the ROS interface: mcaa's own (`msgs/srv/`, the package `mcaa_msgs`) and
//! `lifecycle_msgs`' (a managed agent node serves them), request and response field for field
//! as their `.srv` files define them.
//!
//! An empty request carries the one byte ROS 2 gives every empty structure
//! (`structure_needs_at_least_one_member`), so that its CDR is what rclpy sends.

use crate::Field;

/// A ROS 2 service type: its package and name (`mcaa_msgs/srv/StartEpisode`) and the types of
/// its two halves.
pub trait RosService {
    const PACKAGE: &'static str;
    const NAME: &'static str;
    type Request: ServicePart;
    type Response: ServicePart;

    /// `pkg/srv/Name`.
    fn type_name() -> String {
        format!("{}/srv/{}", Self::PACKAGE, Self::NAME)
    }

    /// REP-2011's type hash of the service, as rosidl computes it: the description of
    /// `pkg/srv/Name` with its request, response and event messages (the event as Jazzy's
    /// service introspection defines it). rmw announces it on both of a service's endpoints.
    fn type_hash() -> String {
        let base = Self::type_name();
        let (req, resp, event) = (
            format!("{base}_Request"),
            format!("{base}_Response"),
            format!("{base}_Event"),
        );
        let field = |name: &'static str, ros_type: &str| Field {
            name,
            ros_type: ros_type.to_string(),
        };
        let def = |name: &str, fields: Vec<Field>| crate::MessageDef {
            name: name.to_string(),
            definition: String::new(),
            fields,
        };
        let mut deps = Self::Request::dependencies();
        deps.extend(Self::Response::dependencies());
        deps.push(def(&req, Self::Request::fields()));
        deps.push(def(&resp, Self::Response::fields()));
        deps.push(def(
            &event,
            vec![
                field("info", "service_msgs/msg/ServiceEventInfo"),
                field("request", &format!("{req}[<=1]")),
                field("response", &format!("{resp}[<=1]")),
            ],
        ));
        deps.push(def(
            "service_msgs/msg/ServiceEventInfo",
            vec![
                field("event_type", "uint8"),
                field("stamp", "builtin_interfaces/msg/Time"),
                field("client_gid", "char[16]"),
                field("sequence_number", "int64"),
            ],
        ));
        deps.push(def(
            "builtin_interfaces/msg/Time",
            vec![field("sec", "int32"), field("nanosec", "uint32")],
        ));
        crate::type_hash::rihs01(
            &base,
            &[
                field("request_message", &req),
                field("response_message", &resp),
                field("event_message", &event),
            ],
            &deps,
        )
    }
}

/// One half of a service: a plain structure on the wire.
pub trait ServicePart:
    serde::Serialize + serde::de::DeserializeOwned + Clone + Default + PartialEq + std::fmt::Debug
{
    /// The fields in wire order, as the `.srv` file lists them.
    fn fields() -> Vec<Field>;
    /// The messages its fields use, recursively, each once.
    fn dependencies() -> Vec<crate::MessageDef>;
}

/// Declares a service: the request and response structs and the service type.
#[macro_export]
#[doc(hidden)]
macro_rules! service {
    (
        $(#[$meta:meta])* $pkg:literal, $name:ident,
        $req:ident { $($(#[$rmeta:meta])* $rf:ident : $rt:ty),* $(,)? },
        $resp:ident { $($(#[$smeta:meta])* $sf:ident : $st:ty),* $(,)? }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug)]
        pub struct $name;

        impl $crate::services::RosService for $name {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = stringify!($name);
            type Request = $req;
            type Response = $resp;
        }

        $crate::service!(@part $req { $($(#[$rmeta])* $rf : $rt),* });
        $crate::service!(@part $resp { $($(#[$smeta])* $sf : $st),* });
    };
    (@part $part:ident { $($(#[$fmeta:meta])* $field:ident : $ty:ty),* }) => {
        #[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
        pub struct $part {
            $($(#[$fmeta])* pub $field: $ty),*
        }

        impl $crate::services::ServicePart for $part {
            fn fields() -> Vec<$crate::Field> {
                vec![$($crate::Field {
                    name: $crate::message::field_name(stringify!($field)),
                    ros_type: <$ty as $crate::RosType>::ros_type(),
                }),*]
            }

            fn dependencies() -> Vec<$crate::MessageDef> {
                #[allow(unused_mut)]
                let mut out = Vec::new();
                $(<$ty as $crate::RosType>::collect_messages(&mut out);)*
                out
            }
        }

        #[cfg(feature = "dds")]
        impl ros2_client::Message for $part {}
    };
}

/// The field lists of a service, request then response (what the `.srv` tests compare).
pub fn service_fields<S: RosService>() -> (Vec<Field>, Vec<Field>) {
    (S::Request::fields(), S::Response::fields())
}

/// `mcaa_msgs`' services (`msgs/srv/*.srv`).
pub mod mcaa_srv {

    service! {
        /// `/mcaa_sim/start_episode` and `/mcaa_sim/reset_episode`.
        "mcaa_msgs", StartEpisode,
        StartEpisodeRequest { seed: u64, use_seed: bool },
        StartEpisodeResponse { success: bool, message: String, episode: u32, seed: u64 }
    }

    service! {
        /// `/mcaa_sim/stop_episode`.
        "mcaa_msgs", StopEpisode,
        StopEpisodeRequest { structure_needs_at_least_one_member: u8 },
        StopEpisodeResponse { success: bool, message: String, episode: u32, steps: u32 }
    }

    service! {
        /// `<robot>/mcaa_agent/load_bundle`.
        "mcaa_msgs", LoadBundle,
        LoadBundleRequest { path: String },
        LoadBundleResponse { success: bool, message: String }
    }

    /// The `.srv` files' names and field lists, request then response, for the drift test.
    pub fn definitions() -> Vec<(&'static str, Vec<crate::Field>, Vec<crate::Field>)> {
        use crate::services::service_fields;
        let mut out = Vec::new();
        let (q, r) = service_fields::<StartEpisode>();
        out.push(("StartEpisode", q, r));
        let (q, r) = service_fields::<StopEpisode>();
        out.push(("StopEpisode", q, r));
        let (q, r) = service_fields::<LoadBundle>();
        out.push(("LoadBundle", q, r));
        out
    }
}

/// `lifecycle_msgs` as ROS 2 Jazzy defines it: the states and transitions of a managed node,
/// its transition events and the services `ros2 lifecycle` calls.
pub mod lifecycle_msgs {
    use crate::message;

    message! {
        /// A state of the lifecycle: a primary state (1 to 4) or a transition state (10 to 15).
        "lifecycle_msgs", State, constants [
            "uint8 PRIMARY_STATE_UNKNOWN = 0",
            "uint8 PRIMARY_STATE_UNCONFIGURED = 1",
            "uint8 PRIMARY_STATE_INACTIVE = 2",
            "uint8 PRIMARY_STATE_ACTIVE = 3",
            "uint8 PRIMARY_STATE_FINALIZED = 4",
            "uint8 TRANSITION_STATE_CONFIGURING = 10",
            "uint8 TRANSITION_STATE_CLEANINGUP = 11",
            "uint8 TRANSITION_STATE_SHUTTINGDOWN = 12",
            "uint8 TRANSITION_STATE_ACTIVATING = 13",
            "uint8 TRANSITION_STATE_DEACTIVATING = 14",
            "uint8 TRANSITION_STATE_ERRORPROCESSING = 15",
        ] {
            id: u8,
            label: String,
        }
    }

    message! {
        /// A transition: one a client asks for (1 to 8) or one a callback's outcome takes.
        "lifecycle_msgs", Transition, constants [
            "uint8 TRANSITION_CREATE = 0",
            "uint8 TRANSITION_CONFIGURE = 1",
            "uint8 TRANSITION_CLEANUP = 2",
            "uint8 TRANSITION_ACTIVATE = 3",
            "uint8 TRANSITION_DEACTIVATE = 4",
            "uint8 TRANSITION_UNCONFIGURED_SHUTDOWN = 5",
            "uint8 TRANSITION_INACTIVE_SHUTDOWN = 6",
            "uint8 TRANSITION_ACTIVE_SHUTDOWN = 7",
            "uint8 TRANSITION_DESTROY = 8",
            "uint8 TRANSITION_ON_CONFIGURE_SUCCESS = 10",
            "uint8 TRANSITION_ON_CONFIGURE_FAILURE = 11",
            "uint8 TRANSITION_ON_CONFIGURE_ERROR = 12",
            "uint8 TRANSITION_ON_CLEANUP_SUCCESS = 20",
            "uint8 TRANSITION_ON_CLEANUP_FAILURE = 21",
            "uint8 TRANSITION_ON_CLEANUP_ERROR = 22",
            "uint8 TRANSITION_ON_ACTIVATE_SUCCESS = 30",
            "uint8 TRANSITION_ON_ACTIVATE_FAILURE = 31",
            "uint8 TRANSITION_ON_ACTIVATE_ERROR = 32",
            "uint8 TRANSITION_ON_DEACTIVATE_SUCCESS = 40",
            "uint8 TRANSITION_ON_DEACTIVATE_FAILURE = 41",
            "uint8 TRANSITION_ON_DEACTIVATE_ERROR = 42",
            "uint8 TRANSITION_ON_SHUTDOWN_SUCCESS = 50",
            "uint8 TRANSITION_ON_SHUTDOWN_FAILURE = 51",
            "uint8 TRANSITION_ON_SHUTDOWN_ERROR = 52",
            "uint8 TRANSITION_ON_ERROR_SUCCESS = 60",
            "uint8 TRANSITION_ON_ERROR_FAILURE = 61",
            "uint8 TRANSITION_ON_ERROR_ERROR = 62",
            "uint8 TRANSITION_CALLBACK_SUCCESS = 97",
            "uint8 TRANSITION_CALLBACK_FAILURE = 98",
            "uint8 TRANSITION_CALLBACK_ERROR = 99",
        ] {
            id: u8,
            label: String,
        }
    }

    message! {
        "lifecycle_msgs", TransitionDescription, constants [] {
            transition: Transition,
            start_state: State,
            goal_state: State,
        }
    }

    message! {
        /// What a managed node publishes on `~/transition_event` at each change of state.
        "lifecycle_msgs", TransitionEvent, constants [] {
            timestamp: u64,
            transition: Transition,
            start_state: State,
            goal_state: State,
        }
    }

    service! {
        "lifecycle_msgs", ChangeState,
        ChangeStateRequest { transition: Transition },
        ChangeStateResponse { success: bool }
    }

    service! {
        "lifecycle_msgs", GetState,
        GetStateRequest { structure_needs_at_least_one_member: u8 },
        GetStateResponse { current_state: State }
    }

    service! {
        "lifecycle_msgs", GetAvailableStates,
        GetAvailableStatesRequest { structure_needs_at_least_one_member: u8 },
        GetAvailableStatesResponse { available_states: Vec<State> }
    }

    service! {
        "lifecycle_msgs", GetAvailableTransitions,
        GetAvailableTransitionsRequest { structure_needs_at_least_one_member: u8 },
        GetAvailableTransitionsResponse { available_transitions: Vec<TransitionDescription> }
    }
}

/// `std_srvs` as ROS 2 Jazzy defines it: the fleet's emergency stop is a `SetBool`.
pub mod std_srvs {
    service! {
        /// `/fleet/emergency_stop`: `data` true halts every robot, false releases them.
        "std_srvs", SetBool,
        SetBoolRequest { data: bool },
        SetBoolResponse { success: bool, message: String }
    }
}
