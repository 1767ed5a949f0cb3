//! Helpers of the command-line tests: run the real `mcaa` binary, give each test a scratch folder.

#![allow(dead_code)] // each test file uses its own subset

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs `mcaa ARGS...` to the end and returns what it printed and its status.
pub fn mcaa(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args(args)
        .output()
        .unwrap()
}

/// `mcaa launch --scenario loose --bundle BUNDLE`, for a test to add its flags to.
pub fn launch_loose(bundle: &std::path::Path) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_mcaa"));
    cmd.args(["launch", "--scenario", "loose", "--bundle"])
        .arg(bundle);
    cmd
}

/// An empty folder for one test (named by the test's tag and the process, so tests and
/// concurrent runs never share one).
pub fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mcaa-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
