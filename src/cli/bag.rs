//! `mcaa bag info|eval|render|recover|replay`: what `ros2 bag` does for a bag, and what only
//! mcaa can: re-score the recorded episodes and draw them.

use anyhow::{Context, Result, bail};
use bags::{Bag, eval};
use clap::{Args, Subcommand};
use env_sim::Scenario;
use msgs::mcaa_msgs::EnvState;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct BagArgs {
    #[command(subcommand)]
    pub command: BagCommand,
}

#[derive(Subcommand, Debug)]
pub enum BagCommand {
    /// Topics, types, message counts, duration and size, as `ros2 bag info` prints them.
    Info {
        /// The bag: a rosbag2 directory or its .mcap file.
        bag: PathBuf,
        /// One JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Re-score every recorded episode from `/env/state` with the simulator's capture code and
    /// compare with the recorded scores; exits non-zero on any mismatch.
    Eval {
        bag: PathBuf,
        /// The scenario, for a bag that does not carry one (mcaa's bags do).
        #[arg(long)]
        scenario: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Draw an episode: a PNG of its last state with the trails, or an animated GIF.
    Render {
        bag: PathBuf,
        /// The picture: FILE.png or FILE.gif.
        #[arg(long)]
        out: PathBuf,
        /// Which recorded episode (its number on `/env/state`); the first by default.
        #[arg(long)]
        episode: Option<u32>,
        /// Milliseconds per state in a GIF.
        #[arg(long, default_value_t = 120)]
        frame_ms: u32,
        #[arg(long)]
        scenario: Option<String>,
    },
    /// Rebuild a bag whose recorder was killed from its complete chunks (the damaged file is
    /// kept beside it as `.damaged`).
    Recover { bag: PathBuf },
    /// Publish a bag's messages again over ROS 2 (DDS, localhost unless
    /// ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise), `/clock` with them, paced by simulation
    /// time: one state per second at rate 1.
    Replay {
        bag: PathBuf,
        /// Speed factor.
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Seconds to wait before the first message, so that subscribers discover the player.
        #[arg(long, default_value_t = 1.0)]
        delay: f64,
    },
}

fn open(path: &Path) -> Result<Bag> {
    Ok(Bag::open(path)?)
}

fn scenario(bag: &Bag, name: &Option<String>) -> Result<Scenario> {
    let given = match name {
        Some(n) => Some(Scenario::load(n)?.stage(0)?),
        None => None,
    };
    Ok(eval::scenario_of(bag, given.as_ref())?)
}

fn secs(ns: u64) -> f64 {
    ns as f64 / 1e9
}

fn human_size(bytes: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    format!("{v:.1} {}", units[u])
}

fn info(path: &Path, json: bool) -> Result<()> {
    let bag = open(path)?;
    let (start, end) = bag.log_span();
    let topics = bag.topics();
    if json {
        let v = serde_json::json!({
            "file": bag.path(),
            "size": bag.size(),
            "messages": bag.message_count(),
            "chunks": bag.chunk_count(),
            "start_ns": start,
            "end_ns": end,
            "duration_s": secs(end.saturating_sub(start)),
            "topics": topics.iter().map(|t| serde_json::json!({
                "name": t.name, "type": t.type_name, "count": t.count,
            })).collect::<Vec<_>>(),
            "custom": bag.custom().iter().filter(|(k, _)| *k != "scenario_toml")
                .collect::<std::collections::BTreeMap<_, _>>(),
        });
        println!("{v}");
        return Ok(());
    }
    println!("Files:             {}", bag.path().display());
    println!("Bag size:          {}", human_size(bag.size()));
    println!(
        "Storage id:        mcap (zstd chunks: {})",
        bag.chunk_count()
    );
    println!("Duration:          {:.3}s", secs(end.saturating_sub(start)));
    println!(
        "Start:             {:.3} (ns since epoch {start})",
        secs(start)
    );
    println!("End:               {:.3}", secs(end));
    println!("Messages:          {}", bag.message_count());
    let custom = bag.custom();
    if let (Some(s), Some(p)) = (custom.get("scenario"), custom.get("policy")) {
        let seed = custom.get("seed").map_or("?", |s| s.as_str());
        println!("Recorded:          scenario {s}, {p}, seed {seed}");
    }
    let width = topics.iter().map(|t| t.name.len()).max().unwrap_or(0);
    for (i, t) in topics.iter().enumerate() {
        let head = if i == 0 {
            "Topic information: "
        } else {
            "                   "
        };
        println!(
            "{head}Topic: {:width$} | Type: {} | Count: {} | Serialization Format: cdr",
            t.name, t.type_name, t.count
        );
    }
    Ok(())
}

fn run_eval(path: &Path, name: &Option<String>, json: bool) -> Result<()> {
    let bag = open(path)?;
    let scenario = scenario(&bag, name)?;
    let ev = eval::eval(&bag, &scenario)?;
    if ev.episodes.is_empty() {
        bail!(
            "{}: no /env/state messages, nothing to score",
            path.display()
        );
    }
    if json {
        let v = serde_json::json!({
            "ok": ev.ok(),
            "scenario": ev.scenario,
            "episodes": ev.episodes.iter().map(|e| serde_json::json!({
                "episode": e.episode, "states": e.states, "recorded": e.recorded,
                "recomputed": e.recomputed, "pois_visited": e.pois_visited, "pois": e.pois,
                "status": e.status(), "problems": e.problems,
            })).collect::<Vec<_>>(),
        });
        println!("{v}");
    } else {
        println!("episode  states  recorded   recomputed  POIs visited");
        for e in &ev.episodes {
            let mark = match e.status() {
                "mismatch" => "  MISMATCH",
                "cut" => "  CUT (the recording stopped here)",
                _ => "",
            };
            println!(
                "{:>7}  {:>6}  {:>9.3}  {:>10.3}  {:>2} / {}{mark}",
                e.episode, e.states, e.recorded, e.recomputed, e.pois_visited, e.pois
            );
            for p in &e.problems {
                println!("         {p}");
            }
        }
        // A cut last episode is left out of the mean (unless it is all there is).
        let whole: Vec<_> = ev.episodes.iter().filter(|e| !e.cut).collect();
        let scored = if whole.is_empty() {
            ev.episodes.iter().collect()
        } else {
            whole
        };
        let mean = scored.iter().map(|e| e.recomputed).sum::<f64>() / scored.len() as f64;
        let cut = match ev.episodes.iter().find(|e| e.cut) {
            Some(e) => format!(" (episode {} cut short by the recording's end)", e.episode),
            None => String::new(),
        };
        println!(
            "{} episodes on {}, mean team fitness {mean:.3}: {}{cut}",
            ev.episodes.len(),
            ev.scenario,
            if ev.ok() {
                "every score agrees"
            } else {
                "MISMATCH"
            }
        );
    }
    if !ev.ok() {
        bail!("the recorded scores disagree with the recomputed ones");
    }
    Ok(())
}

fn render(
    path: &Path,
    out: &Path,
    episode: Option<u32>,
    frame_ms: u32,
    name: &Option<String>,
) -> Result<()> {
    let bag = open(path)?;
    let scenario = scenario(&bag, name)?;
    let (episode, states) = render_to(&bag, &scenario, out, episode, frame_ms)?;
    println!("{}: episode {episode}, {states} states", out.display());
    Ok(())
}

/// Draws `episode` of `bag` (its first by default) into `out` (.png or .gif), through a
/// temporary file renamed into place: an interrupted drawing leaves no half picture. Returns the
/// episode drawn and its number of states.
pub(crate) fn render_to(
    bag: &Bag,
    scenario: &Scenario,
    out: &Path,
    episode: Option<u32>,
    frame_ms: u32,
) -> Result<(u32, usize)> {
    let kind = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let gif = match kind.as_deref() {
        Some("png") => false,
        Some("gif") => true,
        _ => bail!("--out must end in .png or .gif, not {}", out.display()),
    };
    let all: Vec<EnvState> = bag.read(msgs::topics::ENV_STATE)?;
    let Some(first) = all.first() else {
        bail!(
            "{}: no /env/state messages, nothing to draw",
            bag.path().display()
        );
    };
    let episode = episode.unwrap_or(first.episode);
    let states = all
        .iter()
        .filter(|s| s.episode == episode)
        .map(msgs::state_from_msg)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow::anyhow!("an unreadable state: {e}"))?;
    if states.is_empty() {
        let mut have: Vec<u32> = all.iter().map(|s| s.episode).collect();
        have.dedup();
        bail!("no episode {episode} in the bag (it has {have:?})");
    }
    let custom = bag.custom();
    // "bundle runs/x/team.safetensors" is drawn as "bundle team.safetensors": the panel is narrow.
    let team = custom
        .get("policy")
        .map_or("recorded team".to_string(), |p| {
            match p.strip_prefix("bundle ") {
                Some(path) => format!(
                    "bundle {}",
                    Path::new(path)
                        .file_name()
                        .map_or(path.into(), |f| f.to_string_lossy())
                ),
                None => p.clone(),
            }
        });
    let title = format!(
        "{} · {team}",
        custom.get("scenario").unwrap_or(&scenario.name)
    );
    let scene = bags::render::Scene {
        width: scenario.world.width,
        height: scenario.world.height,
        title,
        steps: scenario.steps,
    };
    // The image encoder picks the format by extension: keep it on the temporary name.
    let tmp = out.with_extension(if gif { "tmp.gif" } else { "tmp.png" });
    let r = if gif {
        bags::render::render_gif(&states, &scene, &tmp, frame_ms)
    } else {
        bags::render::render_png(&states, &scene, &tmp)
    };
    if let Err(e) = r {
        let _ = std::fs::remove_file(&tmp);
        return Err(e.into());
    }
    std::fs::rename(&tmp, out).with_context(|| format!("cannot write {}", out.display()))?;
    Ok((episode, states.len()))
}

fn recover(path: &Path) -> Result<()> {
    let r = bags::recover(path).with_context(|| format!("cannot recover {}", path.display()))?;
    match &r.stopped_at {
        Some(why) => println!(
            "recovered {} messages from the complete chunks; the rest was unfinished ({why})",
            r.messages
        ),
        None => println!("the bag was complete: rewrote its {} messages", r.messages),
    }
    println!("the damaged file is kept as {}", r.damaged.display());
    Ok(())
}

pub fn run(args: BagArgs) -> Result<()> {
    match args.command {
        BagCommand::Info { bag, json } => info(&bag, json),
        BagCommand::Eval {
            bag,
            scenario,
            json,
        } => run_eval(&bag, &scenario, json),
        BagCommand::Render {
            bag,
            out,
            episode,
            frame_ms,
            scenario,
        } => render(&bag, &out, episode, frame_ms, &scenario),
        BagCommand::Recover { bag } => recover(&bag),
        BagCommand::Replay { bag, rate, delay } => super::replay::run(&bag, rate, delay),
    }
}
