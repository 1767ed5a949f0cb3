//! The Python package `mcaa` (python/): PettingZoo's own API test on every preset, a random
//! episode stepped from Python equal to `mcaa simulate`'s dump, and the learner and a bundle
//! driven from Python equal to the Rust paths.
//!
//! The package is the one this build made: the workspace builds `python/` as a cdylib
//! (`lib_mcaa.so` beside the `mcaa` binary), which the tests put beside the package's Python
//! half as `mcaa/_mcaa.abi3.so`, so no second build runs. `pip install ./python` builds the
//! same library through maturin (docs/PYTHON.md).

use crate::common;
use crate::python_peer::venv;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The package's Python dependencies, pinned.
pub const PACKAGES: &[&str] = &["numpy==2.4.6", "pettingzoo==1.28.0", "gymnasium==1.4.0"];

/// The package, as the test binary's build made it, in a fresh directory: its path to put on
/// PYTHONPATH. Assembled once per test process: concurrent tests share the one copy.
pub fn package() -> PathBuf {
    static PACKAGE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    PACKAGE.get_or_init(assemble_package).clone()
}

fn assemble_package() -> PathBuf {
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_mcaa")).parent().unwrap();
    let lib = bin_dir.join("lib_mcaa.so");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("python");
    let built = std::fs::metadata(&lib)
        .and_then(|m| m.modified())
        .unwrap_or_else(|_| {
            panic!(
                "{} is missing: the workspace build makes it (`cargo test --workspace`, or \
             `cargo build -p mcaa-python` with this profile)",
                lib.display()
            )
        });
    // A library older than its sources would test old code: refuse it by name.
    for f in std::fs::read_dir(src.join("src")).unwrap() {
        let f = f.unwrap().path();
        let changed = std::fs::metadata(&f).unwrap().modified().unwrap();
        assert!(
            changed <= built,
            "{} is older than {}: rebuild it (`cargo build -p mcaa-python` with this profile)",
            lib.display(),
            f.display()
        );
    }
    let dir = common::temp_dir("python-pkg");
    let pkg = dir.join("mcaa");
    std::fs::create_dir_all(&pkg).unwrap();
    for f in std::fs::read_dir(src.join("mcaa")).unwrap() {
        let f = f.unwrap().path();
        if f.extension().is_some_and(|e| e == "py") {
            std::fs::copy(&f, pkg.join(f.file_name().unwrap())).unwrap();
        }
    }
    std::fs::copy(&lib, pkg.join("_mcaa.abi3.so")).unwrap();
    dir
}

/// A Python with the package's dependencies and the package on its path.
pub fn python_with_package() -> Command {
    let py = venv("pyenv-mcaa", "python3", PACKAGES);
    let mut c = Command::new(py);
    c.env("PYTHONPATH", package());
    c
}

/// The suite's tiny training config, as a file in `dir`.
fn tiny_config(dir: &Path) -> PathBuf {
    let path = dir.join("tiny.toml");
    std::fs::write(&path, crate::train::TINY).unwrap();
    path
}

fn script(name: &str) -> String {
    format!("{}/tests/python/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn run(mut c: Command) -> String {
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn pettingzoo_parallel_api_test_passes_on_every_preset_and_stage() {
    let mut c = python_with_package();
    c.arg(script("mcaa_api_test.py"));
    let out = run(c);
    // Six presets, adapt in its three stages.
    let passed: Vec<&str> = out.lines().filter(|l| l.ends_with(" passed")).collect();
    assert_eq!(passed.len(), 8, "{out}");
    for p in [
        "loose", "tight-3", "tight-5", "tight-7", "adapt 3", "classic",
    ] {
        assert!(
            passed.iter().any(|l| l.starts_with(p)),
            "{p} missing: {out}"
        );
    }
}

#[test]
fn a_random_episode_from_python_equals_simulate_on_the_same_seed() {
    let dir = common::temp_dir("python-random");
    for (scenario, stage, seed) in [("loose", 1, 77), ("tight-3", 1, 5000001), ("adapt", 2, 9)] {
        let dump = dir.join(format!("{scenario}-{stage}.jsonl"));
        let (stage_text, seed_text) = (stage.to_string(), seed.to_string());
        // simulate's random team on the episode: its report, every state written to `dump`.
        let mut args = vec!["simulate", "--scenario", scenario, "--stage", &stage_text];
        args.extend([
            "--policy",
            "random",
            "--episodes",
            "1",
            "--seed",
            &seed_text,
            "--json",
        ]);
        args.extend(["--dump", dump.to_str().unwrap()]);
        let out = common::mcaa(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let mut c = python_with_package();
        c.arg(script("mcaa_random_episode.py"))
            .args([scenario, &stage_text, &seed_text])
            .arg(&dump);
        let line = run(c);
        let v: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
        // Every state of the episode, T = 60 steps; random rovers run dry.
        assert_eq!(v["states"], 61, "{line}");
        assert!(v["terminated"].as_u64().unwrap() > 0, "{line}");
        assert_eq!(
            v["team_fitness"], report["team_fitness"]["mean"],
            "{scenario}"
        );
    }
}

#[test]
fn the_learner_and_a_bundle_from_python_equal_the_rust_paths() {
    let dir = common::temp_dir("python-learner");
    let mut c = python_with_package();
    c.arg(script("mcaa_bundle_learner.py"))
        .arg(env!("CARGO_BIN_EXE_mcaa"))
        .arg(&dir)
        .arg(tiny_config(&dir))
        .env("RAYON_NUM_THREADS", "1");
    let line = run(c);
    let v: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    // Every active agent's action on every state compared: at least the first state's.
    assert!(v["actions_compared"].as_u64().unwrap() >= 10, "{line}");
    assert_eq!(v["states"], 61, "{line}");
}

/// Ray from PyPI, pinned, beside the package's dependencies.
const RAY: &[&str] = &["numpy==2.4.6", "ray==2.61.0"];

/// Runs `tests/python/SCRIPT ARGS...` in the Ray venv with the package, which must succeed: the
/// JSON line it printed last, as text and parsed.
fn on_ray(name: &str, args: &[&std::ffi::OsStr]) -> (String, serde_json::Value) {
    let py = venv("pyenv-mcaa-ray", "python3", RAY);
    let out = Command::new(py)
        .env("PYTHONPATH", package())
        .env("RAY_USAGE_STATS_ENABLED", "0")
        .env("RAYON_NUM_THREADS", "1")
        .arg(script(name))
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout.lines().last().unwrap_or_default().to_string();
    let v = serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line}"));
    (line, v)
}

#[test]
fn the_learner_on_ray_equals_the_threaded_run_with_a_worker_killed_too() {
    let dir = common::temp_dir("python-ray");
    let config = tiny_config(&dir);
    let (line, v) = on_ray("mcaa_ray.py", &[dir.as_os_str(), config.as_os_str()]);
    assert!(v["killed_worker_pid"].as_u64().unwrap() > 0, "{line}");
    // Work went through Ray: candidates and team slices, and their bytes.
    assert!(v["items_per_step"].as_f64().unwrap() >= 5.0, "{line}");
    assert!(v["bytes_per_step"].as_f64().unwrap() > 1e5, "{line}");
    // What Ray listens on is named in docs/SCALE.md; on this machine's loopback setup, a
    // socket bound beyond loopback must be one the doc names.
    let named =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/SCALE.md")).unwrap();
    for s in v["ray_listening"].as_array().unwrap() {
        let addr = s["address"].as_str().unwrap();
        let process = s["process"].as_str().unwrap();
        let loopback = ["127.", "[::1]", "[::ffff:127."]
            .iter()
            .any(|p| addr.starts_with(p));
        assert!(
            loopback || named.contains(&format!("`{process}`")),
            "Ray's {process} listens on {addr}, beyond loopback, and docs/SCALE.md does not name it"
        );
    }
}

/// `mcaa.ray.experiment`: a whole experiment (mcaa and merl-mu, two seeds) dealt to three Ray
/// tasks, each in a worker's own scratch directory, equals the command run in one process: the
/// same summary byte for byte, the same scores run by run. A worker of another version refuses a
/// shard and a work item by name.
#[test]
fn an_experiment_on_ray_equals_the_command_in_one_process() {
    let dir = common::temp_dir("python-ray-experiment");
    let config = tiny_config(&dir);
    let args = [
        "loose",
        "--seeds",
        "2",
        "--iterations",
        "1",
        "--methods",
        "mcaa,merl-mu",
        "--episodes",
        "4",
        "--threads",
        "1",
    ];
    let whole = dir.join("whole");
    let o = common::mcaa(
        &[
            &["experiment"][..],
            &args,
            &[
                "--config",
                config.to_str().unwrap(),
                "--out",
                whole.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let ray_dir = dir.join("ray");
    let mut script_args = vec![
        ray_dir.as_os_str(),
        config.as_os_str(),
        std::ffi::OsStr::new("3"),
    ];
    script_args.extend(args.iter().map(std::ffi::OsStr::new));
    let (line, v) = on_ray("mcaa_ray_experiment.py", &script_args);
    let on_ray = ray_dir;
    let read =
        |p: PathBuf| std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert_eq!(
        read(on_ray.join("summary.md")),
        read(whole.join("summary.md"))
    );
    for run in ["mcaa-s0", "mcaa-s1", "merl-mu-s0", "merl-mu-s1"] {
        let eval = |root: &Path| {
            let mut e: serde_json::Value =
                serde_json::from_str(&read(root.join("loose").join(run).join("eval.json")))
                    .unwrap();
            // The one field no seed fixes: the run's wall-clock time.
            e.as_object_mut().unwrap().remove("seconds");
            e
        };
        assert_eq!(eval(&on_ray), eval(&whole), "{run}");
    }
    let ours = v["version"].as_str().unwrap();
    for refusal in v["refusals"].as_array().unwrap() {
        let r = refusal
            .as_str()
            .unwrap_or_else(|| panic!("another version's work was run: {line}"));
        assert!(r.contains("0.0.1+work0") && r.contains(ours), "{r}");
    }
}
