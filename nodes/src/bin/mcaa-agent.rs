//! One slot of a team bundle (or the whole team) as ROS 2 agent nodes, inference only: the
//! binary a robot runs. `mcaa-agent --bundle team.safetensors --slot rover_3`.

use clap::Parser;

#[derive(Parser)]
#[command(
    version,
    about = "mcaa agent node: a bundle's slot answering its observations"
)]
struct Cli {
    #[command(flatten)]
    args: nodes::agent_cli::AgentArgs,
}

fn main() -> std::process::ExitCode {
    nodes::agent_cli::init_logging();
    match nodes::agent_cli::run(Cli::parse().args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
