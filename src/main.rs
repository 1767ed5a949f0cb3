//! `mcaa`: train, evaluate and run teams of asymmetric robots.

use clap::{Parser, Subcommand};
use mcaa::cli;

#[derive(Parser)]
#[command(
    name = "mcaa",
    version,
    about = "Multiagent Coevolution for Asymmetric Agents"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The whole mission in one command: train a team on loose, deploy it as ROS 2 nodes,
    /// record, check and draw its episode, and compare it with the scripted teams.
    Demo(cli::demo::DemoArgs),
    /// Run episodes with a built-in team and report team fitness and POIs visited.
    Simulate(cli::simulate::SimulateArgs),
    /// Train one species' policy with PPO alone on its island, and score it on its dense reward.
    Ppo(cli::ppo::PpoArgs),
    /// Train a team with MCAA: islands, mainland and team balancing, checkpointed every step.
    Train(cli::train::TrainArgs),
    /// The paper's experiments: every method trained on N seeds within a budget, scored on
    /// unseen episodes beside the scripted teams; curves (CSV), figures (PNG), a summary table.
    Experiment(cli::experiment::ExperimentArgs),
    /// Run a bundle's team over ROS 2 (DDS, localhost): the simulator node here, the agents as
    /// processes; report as `simulate` does.
    Launch(cli::launch::LaunchArgs),
    /// The simulator node alone: it plays a bundle's team with agents started elsewhere
    /// (`mcaa agent`, a launch file, robots), and with --serve the episodes its services ask for.
    Sim(cli::launch::SimArgs),
    /// Serve one slot of a bundle (or every slot: the team host) as ROS 2 agent nodes.
    Agent(cli::agent::AgentArgs),
    /// Drive a fleet of robots with a team in wall time: poses (odometry or motion capture) in,
    /// velocity commands out, through the waypoint controller and the safety filter.
    Fleet(cli::fleet::FleetArgs),
    /// Kinematic robots in wall time that publish odometry and take velocity commands (pose
    /// noise, latency, drops, robots that die): a fleet to drive without hardware.
    FleetSim(cli::fleet::FleetSimArgs),
    /// Make an SROS2 keystore and its enclaves (a CA, certificates, signed governance and
    /// permissions) for DDS security: ROS_SECURITY_ENABLE=true, ROS_SECURITY_KEYSTORE=DIR.
    Keystore(cli::keystore::KeystoreArgs),
    /// Record topics from ROS 2 (DDS) to a bag, as `ros2 bag record` does.
    Record(cli::record::RecordArgs),
    /// Bags: info, eval (re-score the episodes), render (PNG / GIF), recover, replay.
    Bag(cli::bag::BagArgs),
}

fn main() {
    // Small networks on two cores: candle's thread pool costs more than it gives (12x slower at
    // batch 1 here). One thread unless the user asks otherwise; set before any pool starts.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: nothing else runs yet, so nothing reads the environment concurrently.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    }
    // `--ros-args ...` is rcl's (the nodes read it), the rest clap's.
    let (own, ros) = match nodes::RosArgs::split(std::env::args().skip(1)) {
        Ok(split) => split,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let program = std::env::args().next().unwrap_or_else(|| "mcaa".into());
    let cli = Cli::parse_from(std::iter::once(program).chain(own));
    nodes::init_logging();
    let takes_ros = matches!(
        cli.command,
        Command::Agent(_) | Command::Launch(_) | Command::Sim(_) | Command::Train(_)
    );
    if !takes_ros && ros != nodes::RosArgs::default() {
        eprintln!(
            "error: --ros-args: only the ROS nodes (`mcaa agent`, `mcaa launch`, `mcaa sim`, `mcaa train --ros`) take them"
        );
        std::process::exit(2);
    }
    let result = match cli.command {
        Command::Demo(args) => cli::demo::run(args),
        Command::Simulate(args) => cli::simulate::run(args),
        Command::Ppo(args) => cli::ppo::run(args),
        Command::Train(args) => cli::train::run(args, ros),
        Command::Experiment(args) => cli::experiment::run(args),
        Command::Launch(args) => cli::launch::run(args, ros),
        Command::Sim(args) => cli::launch::run_sim(args, ros),
        Command::Agent(args) => cli::agent::run(args, ros),
        Command::Fleet(args) => cli::fleet::run_fleet(args),
        Command::FleetSim(args) => cli::fleet::run_fleet_sim(args),
        Command::Keystore(args) => cli::keystore::run(args),
        Command::Record(args) => cli::record::run(args),
        Command::Bag(args) => cli::bag::run(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
