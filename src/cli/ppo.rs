//! `mcaa ppo`: one species' policy trained with PPO alone on its island, on the learner's
//! default reward (`ppo.reward`, the credited increment), and scored on eq. 10's dense reward
//! before and after.

use super::plot::{Series, line_chart};
use anyhow::{Context, Result, bail};
use clap::Args;
use env_sim::{PerSpecies, Scenario, Species};
use indicatif::{ProgressBar, ProgressStyle};
use policies::PolicySpec;
use policies::{Noise, Policy, PpoConfig, PpoTrainer, TeamBundle, evaluate_dense};
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PpoArgs {
    /// A preset or a scenario TOML file.
    #[arg(long)]
    pub scenario: String,
    /// The species to train: rover, drone or comms.
    #[arg(long, value_parser = parse_species)]
    pub species: Species,
    /// PPO updates, one rollout of --envs episodes each.
    #[arg(long, default_value_t = 50)]
    pub updates: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory: curve.csv, curve.png, team.safetensors.
    #[arg(long)]
    pub out: PathBuf,
    /// Environment copies per rollout.
    #[arg(long, default_value_t = PpoConfig::default().envs)]
    pub envs: usize,
    /// Stage of a staged scenario (1-based).
    #[arg(long, default_value_t = 1)]
    pub stage: usize,
}

pub fn parse_species(s: &str) -> Result<Species, String> {
    Species::from_name(s).ok_or_else(|| format!("`{s}` is not a species (rover, drone, comms)"))
}

pub fn run(args: PpoArgs) -> Result<()> {
    let full = Scenario::load(&args.scenario)?;
    if args.stage == 0 {
        bail!("--stage counts from 1");
    }
    let scenario = full.stage(args.stage - 1)?;
    if args.updates == 0 {
        bail!("--updates must be at least 1");
    }
    let cfg = PpoConfig {
        envs: args.envs,
        ..PpoConfig::default()
    };
    let mut ppo = PpoTrainer::new(&scenario, args.species, cfg.clone(), args.seed)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;

    let eval_seed = 1 << 40;
    let before = evaluate_dense(&scenario, ppo.policy(), 8, eval_seed)?;
    let bar = ProgressBar::new(args.updates as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} updates, {elapsed} elapsed, eta {eta} {msg}",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    bar.set_prefix(format!("ppo {} {}", scenario.name, args.species));
    let csv_path = args.out.join("curve.csv");
    let mut csv = std::io::BufWriter::new(std::fs::File::create(&csv_path)?);
    writeln!(
        csv,
        "update,mean_reward_per_step,policy_loss,value_loss,samples,samples_per_second,rollout_seconds,optimise_seconds"
    )?;
    let mut curve = Vec::new();
    for _ in 0..args.updates {
        let s = ppo.update()?;
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            s.update,
            s.mean_reward_per_step,
            s.policy_loss,
            s.value_loss,
            s.samples,
            s.samples_per_second,
            s.rollout_seconds,
            s.optimise_seconds
        )?;
        csv.flush()?;
        curve.push((s.update as f64, s.mean_reward_per_step));
        bar.set_message(format!(
            "reward/step {:.3}, {:.0} samples/s",
            s.mean_reward_per_step, s.samples_per_second
        ));
        bar.inc(1);
    }
    bar.finish();
    let after = evaluate_dense(&scenario, ppo.policy(), 8, eval_seed)?;

    line_chart(
        &args.out.join("curve.png"),
        &format!(
            "PPO on {} {}s: {:?} reward",
            scenario.name, args.species, cfg.reward
        ),
        "update",
        "mean training reward per agent-step",
        &[Series {
            name: "rollout (sampled actions)",
            points: curve,
        }],
    )?;

    // The scenario's default team: the trained species uses the trained policy, each other
    // species one fresh policy.
    let mut noise = Noise::new(args.seed ^ 0xB0DE);
    let trained = ppo.policy().clone();
    let mut policies = vec![trained];
    let mut index = PerSpecies::from_fn(|_| 0usize);
    for s in Species::ALL {
        if s != args.species && scenario.team.count(s) > 0 {
            index[s] = policies.len();
            policies.push(Policy::new(
                PolicySpec::for_scenario(&scenario, s, &cfg.hidden),
                &mut noise,
            ));
        }
    }
    let slots = PerSpecies::from_fn(|s| vec![index[s]; scenario.team.count(s)]);
    let run_id = format!(
        "ppo-{}-{}-seed{}-{}u",
        scenario.name, args.species, args.seed, args.updates
    );
    let bundle = TeamBundle::new(&scenario.name, &run_id, policies, slots)?;
    bundle.save(&args.out.join("team.safetensors"))?;
    println!(
        "mean dense reward per step (deterministic, 8 episodes): untrained {before:.3}, trained {after:.3}"
    );
    println!(
        "wrote {}/curve.csv, curve.png, team.safetensors",
        args.out.display()
    );
    Ok(())
}
