//! `mcaa keystore`: an SROS2 keystore and its enclaves, for a secured fleet or team
//! (`nodes::security`; docs/FLEET.md, *Security*).

use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct KeystoreArgs {
    /// The keystore's folder: made with a new CA when it holds none; an existing one's CA
    /// signs the new enclaves.
    pub dir: PathBuf,
    /// An enclave to make (an absolute name: /mcaa_fleet, /robots/rover0), repeatable.
    #[arg(long = "enclave", value_name = "NAME")]
    pub enclaves: Vec<String>,
    /// Also make the enclaves a fleet file's fleet runs in: `mcaa fleet`'s (/mcaa_fleet),
    /// `mcaa fleet-sim`'s (/mcaa_fleet_sim) and one per robot (/<robot>) for its driver.
    #[arg(long)]
    pub fleet: Option<PathBuf>,
}

pub fn run(args: KeystoreArgs) -> Result<()> {
    let mut enclaves = args.enclaves.clone();
    if let Some(path) = &args.fleet {
        let file = fleet::FleetFile::load(path)?;
        enclaves.push(super::fleet::FLEET_ENCLAVE.into());
        enclaves.push(super::fleet::FLEET_SIM_ENCLAVE.into());
        enclaves.extend(file.robots.iter().map(|r| format!("/{}", r.name)));
    }
    let mut seen = std::collections::HashSet::new();
    enclaves.retain(|e| seen.insert(e.clone()));
    if enclaves.is_empty() && args.dir.join("public").join("ca.cert.pem").is_file() {
        bail!(
            "{} is a keystore already: name the enclaves to add (--enclave, --fleet)",
            args.dir.display()
        );
    }
    let made = nodes::security::create_keystore(&args.dir)
        .with_context(|| format!("keystore {}", args.dir.display()))?;
    println!(
        "{} keystore {}",
        if made { "made" } else { "using" },
        args.dir.display()
    );
    for e in &enclaves {
        let dir = nodes::security::create_enclave(&args.dir, e)?;
        println!("enclave {e}: {}", dir.display());
    }
    println!(
        "run with ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE={}",
        args.dir.display()
    );
    Ok(())
}
