//! One slot of a team bundle (or the whole team) as ROS 2 agent nodes, inference only: the
//! binary a robot runs. `mcaa-agent --bundle team.safetensors --slot rover_3`.

use clap::Parser;

mod args;

#[derive(Parser)]
#[command(
    version,
    about = "mcaa agent node: a bundle's slot answering its observations"
)]
struct Cli {
    #[command(flatten)]
    args: args::AgentArgs,
}

fn main() -> std::process::ExitCode {
    nodes::init_logging();
    match args::run(Cli::parse().args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
