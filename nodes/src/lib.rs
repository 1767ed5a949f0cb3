//! The ROS 2 nodes of mcaa, on ros2-client and rustdds: the simulator ([`SimulatorNode`],
//! `env_sim` behind the topics of the ROS interface, in lockstep), agents ([`AgentHost`], one
//! slot of a bundle or the whole team, each slot its own node), and the learner's progress
//! publisher ([`ProgressPublisher`]).
//!
//! Nodes live on a DDS participant ([`DdsSettings::context`]), on `ROS_DOMAIN_ID` and, unless
//! `ROS_AUTOMATIC_DISCOVERY_RANGE` asks for more, on localhost only; with `ROS_SECURITY_ENABLE`
//! under DDS Security in an SROS2 enclave ([`security`]). Nodes of one process may share a
//! participant (the vendored RustDDS delivers between its own readers and writers) or take one
//! each.
//!
//! ```no_run
//! use nodes::{AgentHost, AgentTimeouts, DdsSettings, Lockstep, SimulatorNode};
//! use std::sync::{Arc, atomic::AtomicBool};
//!
//! let settings = DdsSettings::from_env().unwrap();
//! let bundle = policies::TeamBundle::load("team.safetensors".as_ref()).unwrap();
//! let scenario = env_sim::Scenario::load("loose").unwrap();
//! let stop = Arc::new(AtomicBool::new(false));
//! // The team, every slot its own node, on a thread of its own...
//! let mut host = AgentHost::new(&settings.context().unwrap(), &bundle, &[]).unwrap();
//! let s = stop.clone();
//! std::thread::spawn(move || host.run(&s, AgentTimeouts::default()));
//! // ...and the simulator, in lockstep with them.
//! let ctx = settings.context().unwrap();
//! let mut sim = SimulatorNode::new(&ctx, &scenario, bundle.team(), Lockstep::default()).unwrap();
//! let score = sim.run_episode(7, &stop, |_| {}).unwrap();
//! println!("team fitness {}", score.team_fitness);
//! ```

mod agent;
mod context;
mod error;
pub mod lifecycle;
pub mod params;
mod progress;
mod ros_args;
pub mod rosout;
pub mod security;
mod sim;
pub mod topics;
pub mod transport;

pub use agent::{
    AGENT_NODE_NAME, AgentExit, AgentHost, AgentSetup, AgentTimeouts, agent_parameters, rest_action,
};
pub use context::{DdsSettings, DiscoveryRange};
pub use error::Error;
/// `/env/markers`, built in `msgs` (bags draw them too).
pub use msgs::markers;
pub use progress::{LEARNER_NODE_NAME, ProgressPublisher, learner_parameters};
pub use ros_args::{Declared, NodePlace, Remap, RosArgs};
/// A parameter's value, as the parameter services carry it.
pub use ros2_client::parameters::ParameterValue;
pub use sim::{
    Lockstep, PublishedState, Refusal, SIM_NODE_NAME, SimulatorNode, check_action, sim_parameters,
};

/// Logs to stderr, filtered by `RUST_LOG` (default `info`, with the DDS layers (`rustdds`,
/// `ros2_client`) quiet: their chatter at info level drowns what a user reads), and to the
/// `/rosout` of the nodes made since ([`rosout`]).
pub fn init_logging() {
    use tracing_subscriber::layer::SubscriberExt as _;
    use tracing_subscriber::util::SubscriberInitExt as _;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new("info,rustdds=off,ros2_client=error")
    });
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr))
        .with(rosout::RosoutLayer)
        .try_init();
}

/// The process's flag set on SIGINT or SIGTERM, for loops that stop cleanly: the same flag for
/// every caller (a process has one handler), installed on the first call.
pub fn stop_on_signals() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    static STOP: std::sync::OnceLock<std::sync::Arc<std::sync::atomic::AtomicBool>> =
        std::sync::OnceLock::new();
    STOP.get_or_init(|| {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let s = stop.clone();
        if let Err(e) =
            ctrlc::set_handler(move || s.store(true, std::sync::atomic::Ordering::Relaxed))
        {
            tracing::warn!("cannot catch SIGINT / SIGTERM: {e}");
        }
        stop
    })
    .clone()
}
