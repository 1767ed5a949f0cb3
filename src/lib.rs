//! mcaa's command line as a library: the `mcaa` binary's commands ([`cli`]), and
//! [`experiment`], which runs `mcaa experiment` in this process as the binary does (the Python
//! package's Ray workers run their shards through it).
//!
//! ```
//! // Bad input is refused before any work, with clap's message.
//! let e = mcaa::experiment(&["loose".into(), "--seeds".into(), "0".into(), "--out".into(),
//!     "/nonexistent/x".into(), "--iterations".into(), "1".into()]).unwrap_err();
//! assert!(e.to_string().contains("--seeds must be at least 1"), "{e}");
//! ```

pub mod cli;

/// `mcaa experiment ARGS...` (the arguments after `experiment`), run here: the same parsing,
/// checks, runs and files as the command.
pub fn experiment(args: &[String]) -> anyhow::Result<()> {
    use clap::Parser;
    #[derive(Parser)]
    #[command(name = "mcaa experiment")]
    struct Experiment {
        #[command(flatten)]
        args: cli::experiment::ExperimentArgs,
    }
    let parsed = Experiment::try_parse_from(
        std::iter::once("mcaa experiment".to_string()).chain(args.iter().cloned()),
    )?;
    cli::experiment::run(parsed.args)
}
