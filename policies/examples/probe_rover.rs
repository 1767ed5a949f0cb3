//! How a bundle's rover policies move toward a lone POI: each distinct rover policy is shown a
//! hand-made observation (one POI of a kind at distance d in one of 8 directions, a station 3
//! away to the west, energy 0.7, the own position near the centre, nothing served) and its
//! deterministic action is read. Printed per distance: the mean step length, the mean radius,
//! the mean distance left after the step, and how many of the 8 steps land within 1 (where a
//! capture takes the POI's whole value). A rover that homes shortens its step as d falls; one
//! whose move sits at the squash's bound steps 2 to 2.8 whatever d is.
//!
//! ```sh
//! cargo run --release -p policies --example probe_rover -- runs/loose-s0/team.safetensors [vanilla|timed|low-power]
//! ```

use env_sim::{DENSITY_CHANNELS, Species};
use policies::{Scratch, TeamBundle};

/// The quadrant of an offset, as the simulator assigns it (NE, NW, SW, SE; an axis belongs to
/// the quadrant counter-clockwise of it).
fn quadrant(dx: f32, dy: f32) -> usize {
    if dx > 0.0 && dy >= 0.0 {
        0
    } else if dx <= 0.0 && dy > 0.0 {
        1
    } else if dx < 0.0 && dy <= 0.0 {
        2
    } else {
        3
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: probe_rover BUNDLE [vanilla|timed|low-power]");
        std::process::exit(2);
    };
    // Channels in each quadrant: rovers, drones, comms, vanilla, timed, low-power.
    let (channel, value) = match args.next().as_deref().unwrap_or("vanilla") {
        "vanilla" => (3, 10.0f32),
        "timed" => (4, 20.0),
        "low-power" => (5, 10.0),
        other => {
            eprintln!("unknown POI kind {other}: vanilla, timed or low-power");
            std::process::exit(2);
        }
    };
    let bundle = match TeamBundle::load(std::path::Path::new(&path)) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{path}: {e}");
            std::process::exit(1);
        }
    };
    let mut scratch = Scratch::default();
    let mut shown: Vec<usize> = Vec::new();
    for (p, policy) in bundle.policies.iter().enumerate() {
        if policy.spec.species != Species::Rover
            || shown.iter().any(|&q| bundle.policies[q] == *policy)
        {
            continue;
        }
        shown.push(p);
        let slots = bundle.meta.slots.iter().filter(|s| s.policy == p).count();
        println!("policy {p} ({slots} slots):");
        println!("      d   step  radius  left  within 1");
        for d in [1.5f32, 2.4, 3.5, 5.0, 7.0] {
            let (mut step, mut radius, mut left, mut hits) = (0.0f32, 0.0f32, 0.0f32, 0);
            for k in 0..8 {
                let angle = (k as f32 + 0.3) * std::f32::consts::TAU / 8.0;
                let (dx, dy) = (d * angle.cos(), d * angle.sin());
                let mut obs = vec![0.0f32; policy.spec.obs_dim];
                obs[quadrant(dx, dy) * DENSITY_CHANNELS + channel] = value / d.max(1.0);
                obs[quadrant(-3.0, 0.5) * DENSITY_CHANNELS + 2] = 1.0 / 3.0;
                let sensors = 4 * DENSITY_CHANNELS;
                obs[sensors] = 0.7;
                if policy.spec.obs_dim > sensors + 1 {
                    obs[sensors + 1] = 0.6;
                    obs[sensors + 2] = 0.5;
                }
                let mut input = Vec::new();
                let mut memory = policies::AgentMemory::default();
                policy.spec.push_input(
                    &obs,
                    policies::SlotIndex { index: 0, count: 1 },
                    5,
                    &mut memory,
                    &mut input,
                );
                let mut action = [0.0f32; 3];
                policy.act_batch(&input, &mut action, &mut scratch);
                let after = (dx - action[0]).hypot(dy - action[1]);
                step += action[0].hypot(action[1]) / 8.0;
                radius += action[2] / 8.0;
                left += after / 8.0;
                hits += usize::from(after <= 1.0);
            }
            println!("  {d:>5.1}  {step:>5.2}  {radius:>6.2}  {left:>4.2}  {hits}/8");
        }
    }
}
