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
    // `--ros-args ...` is rcl's, the rest clap's.
    let (own, ros) = match nodes::RosArgs::split(std::env::args().skip(1)) {
        Ok(split) => split,
        Err(e) => {
            eprintln!("error: {e}");
            return std::process::ExitCode::FAILURE;
        }
    };
    let program = std::env::args()
        .next()
        .unwrap_or_else(|| "mcaa-agent".into());
    let cli = Cli::parse_from(std::iter::once(program).chain(own));
    match args::run(cli.args, ros) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
