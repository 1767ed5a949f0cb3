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

/// An empty folder for one call (named by the test's tag, the process and a count of calls,
/// so neither two tests, nor two calls of one helper from concurrent tests, nor concurrent runs
/// ever share one).
pub fn temp_dir(tag: &str) -> PathBuf {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("mcaa-cli-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
