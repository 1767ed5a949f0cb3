//! The agent's command line, shared by `mcaa-agent` and `mcaa agent` (the root binary includes
//! this file): one slot of a bundle as an agent node, or every slot (the team host), until the
//! simulator goes away or SIGINT / SIGTERM. After the flags, `--ros-args` takes the ROS command
//! line (`-r __ns:=/robot7`, `-p idle_timeout:=20.0`, `--params-file agent.yaml`), as
//! `launch_ros` passes it.

use anyhow::{Context as _, Result};
use clap::Args;
use nodes::{AgentExit, AgentHost, AgentSetup, AgentTimeouts, DdsSettings, RosArgs};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Args, Debug, Clone)]
pub struct AgentArgs {
    /// The frozen team bundle (safetensors) the policies come from (or the `bundle`
    /// parameter: `--ros-args -p bundle:=team.safetensors`).
    #[arg(long)]
    pub bundle: Option<PathBuf>,
    /// A slot to serve (`rover_3`, `comms_0`, ...); repeat for several; none: every slot of the
    /// bundle, each its own node (the team host).
    #[arg(long)]
    pub slot: Vec<String>,
    /// Seconds to wait for the first observation before giving up.
    #[arg(long, default_value_t = 60.0)]
    pub start_timeout: f64,
    /// Seconds without an observation after which the simulator counts as gone and the agent
    /// exits.
    #[arg(long, default_value_t = 10.0)]
    pub idle_timeout: f64,
    /// Managed (lifecycle) nodes: each starts unconfigured; `configure` loads the bundle (the
    /// `bundle` parameter), `activate` starts the answers, `deactivate` answers with the rest
    /// action, `shutdown` ends the process once every node is finalized. Needs --slot.
    #[arg(long)]
    pub managed: bool,
}

pub fn run(args: AgentArgs, ros: RosArgs) -> Result<()> {
    let timeouts = AgentTimeouts {
        start: Duration::from_secs_f64(args.start_timeout),
        idle: Duration::from_secs_f64(args.idle_timeout),
    };
    let settings = DdsSettings::from_env()?.in_enclave(ros.enclave.as_deref())?;
    let mut host = if args.managed {
        // The bundle is the parameter's, loaded on configure: none may be given yet.
        let setup = AgentSetup {
            ros,
            bundle_path: args
                .bundle
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            timeouts,
            managed: true,
        };
        AgentHost::managed(&settings.context()?, &args.slot, &setup)?
    } else {
        let bundle_path = match &args.bundle {
            Some(p) => p.display().to_string(),
            None => bundle_parameter(&ros, &args.slot, timeouts)?,
        };
        let bundle = policies::TeamBundle::load(bundle_path.as_ref())?;
        let setup = AgentSetup {
            ros,
            bundle_path,
            timeouts,
            managed: false,
        };
        AgentHost::with_ros(&settings.context()?, &bundle, &args.slot, &setup)?
    };
    // The flags, then `-p` and the params files, decide where the timeouts start.
    let timeouts = host.timeouts(timeouts);
    let stop = nodes::stop_on_signals();
    tracing::info!(
        domain = settings.domain_id,
        "serving {} as {} on {:?} discovery",
        host.agent_ids().join(", "),
        host.node_names().join(", "),
        settings.range
    );
    match host.run(&stop, timeouts).context("agent")? {
        AgentExit::Stopped => tracing::info!("stopped"),
        AgentExit::SimulatorGone => tracing::info!("simulator gone: exiting"),
        AgentExit::Shutdown => tracing::info!("shut down through the lifecycle: exiting"),
    }
    Ok(())
}

/// The `bundle` parameter when no `--bundle` is given: read for the first slot's node (or, with
/// no slot, any node: a `/**` rule or `-p`).
fn bundle_parameter(ros: &RosArgs, slots: &[String], timeouts: AgentTimeouts) -> Result<String> {
    let slot = slots.first().map(String::as_str).unwrap_or("");
    let place = ros.place(&format!("/{slot}"), nodes::AGENT_NODE_NAME);
    let values = ros.parameters(&place, &nodes::agent_parameters("", slot, timeouts))?;
    match values.iter().find(|(n, _)| n == "bundle").map(|(_, v)| v) {
        Some(nodes::ParameterValue::String(s)) if !s.is_empty() => Ok(s.clone()),
        _ => anyhow::bail!(
            "no bundle: give --bundle FILE, or the parameter (--ros-args -p bundle:=FILE)"
        ),
    }
}
