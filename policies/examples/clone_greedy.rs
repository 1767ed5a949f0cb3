//! Behaviour cloning of the `greedy` script, one species at a time, and the clones as a team.
//!
//! ```sh
//! cargo run --release -p policies --example clone_greedy -- loose runs/clone.safetensors
//! mcaa simulate --scenario loose --episodes 100 --seed 5000000 --bundle runs/clone.safetensors
//! ```
//!
//! For each species: the demonstrations (one episode of each demonstration team, six times
//! over, as `islands.start = "greedy"` records them), the fit, and the squared error of a fresh
//! network and of the clone on play neither saw (in the squash's units; 0 plays the script).
//! `MCAA_MEMORY=served,clock,last-action` gives the networks those memory features instead of
//! the default's. The bundle holds the scenario's own team, every agent its species' clone.

use env_sim::{PerSpecies, Scenario, Species};
use policies::{
    CloneConfig, Demonstrations, MemoryFeature, Noise, Policy, PpoConfig, TeamBundle,
    demonstration_teams, fit,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "loose".into());
    let out = args.next().unwrap_or_else(|| "clone.safetensors".into());
    let scenario = Scenario::load(&name)?;
    let mut cfg = PpoConfig::default();
    if let Ok(list) = std::env::var("MCAA_MEMORY") {
        cfg.memory = list
            .split(',')
            .map(|x| {
                MemoryFeature::ALL
                    .into_iter()
                    .find(|f| f.name() == x)
                    .ok_or_else(|| format!("MCAA_MEMORY: no memory feature `{x}`"))
            })
            .collect::<Result<_, _>>()?;
    }
    let mut noise = Noise::new(1);
    let mut clones = Vec::new();
    for s in Species::ALL {
        let spec = cfg.new_spec(&scenario, s)?;
        let teams: Vec<_> = (0..6)
            .flat_map(|_| demonstration_teams(&scenario, s))
            .collect();
        let record = |seed| {
            let mut teacher = env_sim::scripted::GreedyTeam::new(&scenario);
            Demonstrations::record(&scenario, &spec, &mut teacher, &teams, seed)
        };
        let (demos, unseen) = (record(3_000_000_000)?, record(3_100_000_000)?);
        let mut clone = Policy::new(spec.clone(), &mut noise);
        let fresh = unseen.error(&clone);
        let curve = fit(&mut clone, &demos, &CloneConfig::default(), &mut noise);
        println!(
            "{s}: {} rows; squared error on unseen play: fresh {fresh:.4}, clone {:.4} (its rows {:.4})",
            demos.len(),
            unseen.error(&clone),
            curve.last().copied().unwrap_or(0.0),
        );
        clones.push(clone);
    }
    let t = &scenario.team;
    let assignment = PerSpecies([vec![0; t.rovers], vec![1; t.drones], vec![2; t.comms]]);
    let bundle = TeamBundle::new(&name, "clones of the greedy script", clones, assignment)?;
    std::fs::write(&out, bundle.to_bytes())?;
    println!("wrote {out}");
    Ok(())
}
