//! The agent's command line, shared by `mcaa-agent` and `mcaa agent` (the root binary includes
//! this file): one slot of a bundle as an agent node, or every slot (the team host), until the
//! simulator goes away or SIGINT / SIGTERM.

use anyhow::{Context as _, Result};
use clap::Args;
use nodes::{AgentExit, AgentHost, AgentTimeouts, DdsSettings};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Args, Debug, Clone)]
pub struct AgentArgs {
    /// The frozen team bundle (safetensors) the policies come from.
    #[arg(long)]
    pub bundle: PathBuf,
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
}

pub fn run(args: AgentArgs) -> Result<()> {
    let bundle = policies::TeamBundle::load(&args.bundle)?;
    let settings = DdsSettings::from_env()?;
    let ctx = settings.context()?;
    let mut host = AgentHost::new(&ctx, &bundle, &args.slot)?;
    let stop = nodes::stop_on_signals();
    tracing::info!(
        domain = settings.domain_id,
        "serving {} on {:?} discovery",
        host.agent_ids().join(", "),
        settings.range
    );
    let timeouts = AgentTimeouts {
        start: Duration::from_secs_f64(args.start_timeout),
        idle: Duration::from_secs_f64(args.idle_timeout),
    };
    match host.run(&stop, timeouts).context("agent")? {
        AgentExit::Stopped => tracing::info!("stopped"),
        AgentExit::SimulatorGone => tracing::info!("simulator gone: exiting"),
    }
    Ok(())
}
