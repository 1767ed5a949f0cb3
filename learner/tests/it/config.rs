//! Training configs: the spec's defaults, a TOML round trip, and refusals naming the field.

use learner::TrainConfig;

#[test]
fn defaults_are_the_specs() {
    let c = TrainConfig::default();
    assert_eq!(c.islands.population, 16);
    assert_eq!(c.islands.pca_components, 4);
    assert_eq!(
        (c.islands.mutation_prob, c.islands.mutation_sigma),
        (0.1, 0.1)
    );
    assert_eq!(
        (
            c.mainland.teams,
            c.mainland.team_size,
            c.mainland.generations
        ),
        (32, 20, 10)
    );
    assert_eq!(
        (
            c.mainland.elite_fraction,
            c.mainland.tournament,
            c.mainland.eval_episodes
        ),
        (0.2, 3, 3)
    );
    assert_eq!((c.balance.alpha, c.balance.nu), (0.05, 0.01));
    assert_eq!(
        (c.ppo.gamma, c.ppo.gae_lambda, c.ppo.clip, c.ppo.lr),
        (0.99, 0.95, 0.2, 3e-4)
    );
    assert_eq!(
        (c.ppo.epochs, c.ppo.minibatch, c.ppo.max_grad_norm),
        (4, 256, 0.5)
    );
    assert_eq!(c.ppo.hidden, vec![64, 64]);
    // Beyond the paper, measured the better at the headline budget (docs/RESULTS.md): stations
    // read their slot's cell, rovers pass on from what they served, means off the tails; the
    // paper's options take each back.
    assert_eq!(c.ppo.slot_input, [env_sim::Species::Comms]);
    assert_eq!(c.ppo.slot_encoding, policies::SlotEncoding::Offset);
    assert_eq!(c.ppo.memory, [policies::MemoryFeature::Served]);
    assert_eq!(c.ppo.mean_penalty, 0.1);
    let paper = c.clone().with_paper_options();
    assert!(paper.ppo.slot_input.is_empty() && paper.ppo.memory.is_empty());
    assert_eq!(
        (paper.ppo.slot_encoding, paper.ppo.mean_penalty),
        (policies::SlotEncoding::Code, 0.0)
    );
    c.validate().unwrap();
}

#[test]
fn toml_round_trips_and_partial_files_keep_defaults() {
    let c = TrainConfig::default();
    assert_eq!(TrainConfig::from_toml(&c.to_toml(), "x").unwrap(), c);
    let p = TrainConfig::from_toml("[mainland]\ngenerations = 3\n", "p").unwrap();
    assert_eq!(p.mainland.generations, 3);
    assert_eq!(p.islands, c.islands);
    let p = TrainConfig::from_toml(
        "[mainland]\nranking = \"paired\"\n[islands]\ncomms_descriptor = \"place\"\n",
        "p",
    )
    .unwrap();
    assert_eq!(p.mainland.ranking, learner::config::Ranking::Paired);
    assert_eq!(
        p.islands.comms_descriptor,
        learner::config::CommsDescriptor::Place
    );
    // The greedy start (behaviour cloning) is asked for; fresh islands are the default and
    // the paper's.
    use learner::config::IslandStart;
    assert_eq!(c.islands.start, IslandStart::Fresh);
    let g = TrainConfig::from_toml("[islands]\nstart = \"greedy\"\n", "g").unwrap();
    assert_eq!(g.islands.start, IslandStart::Greedy);
    assert_eq!(g.with_paper_options().islands.start, IslandStart::Fresh);
    let e = refused("[islands]\nstart = \"oracle\"\n");
    assert!(e.contains("islands.start") && e.contains("greedy"), "{e}");
    // PPO's noise on the action is the default; before the squash is the paper's.
    use policies::NoiseSpace;
    assert_eq!(c.ppo.noise, NoiseSpace::Action);
    assert_eq!(
        c.clone().with_paper_options().ppo.noise,
        NoiseSpace::PreSquash
    );
    let n = TrainConfig::from_toml("[ppo]\nnoise = \"pre-squash\"\n", "n").unwrap();
    assert_eq!(n.ppo.noise, NoiseSpace::PreSquash);
    let paper =
        TrainConfig::from_toml(include_str!("../../../configs/paper.toml"), "paper").unwrap();
    assert_eq!(paper.ppo.noise, NoiseSpace::PreSquash);
    let e = refused("[ppo]\nnoise = \"post-squash\"\n");
    assert!(e.contains("ppo.noise") && e.contains("action"), "{e}");
    // The export's candidates are kept by validation by default; pooled is asked for.
    use learner::config::Leaders;
    assert_eq!(c.mainland.leaders, Leaders::Validation);
    assert!(c.mainland.export_land);
    assert!(!c.clone().with_paper_options().mainland.export_land);
    let off = TrainConfig::from_toml("[mainland]\nexport_land = false\n", "v").unwrap();
    assert!(!off.mainland.export_land);
    let v = TrainConfig::from_toml("[mainland]\nleaders = \"pooled\"\n", "v").unwrap();
    assert_eq!(v.mainland.leaders, Leaders::Pooled);
    let e = refused("[mainland]\nleaders = \"export\"\n");
    assert!(
        e.contains("mainland.leaders") && e.contains("pooled"),
        "{e}"
    );
    // Mutation perturbs every parameter by default; the scope is asked for by name.
    use policies::operators::MutationScope;
    assert_eq!(c.islands.mutation_scope, MutationScope::All);
    let m = TrainConfig::from_toml("[islands]\nmutation_scope = \"hidden\"\n", "m").unwrap();
    assert_eq!(m.islands.mutation_scope, MutationScope::Hidden);
    let e = refused("[islands]\nmutation_scope = \"head\"\n");
    assert!(
        e.contains("islands.mutation_scope") && e.contains("relative"),
        "{e}"
    );
    // No decay by default; a decay of 1 (every weight zeroed) is refused with its field.
    assert_eq!(c.islands.mutation_decay, 0.0);
    assert_eq!(c.islands.mutation().decay, 0.0);
    let d = TrainConfig::from_toml("[islands]\nmutation_decay = 0.0125\n", "d").unwrap();
    assert_eq!(d.islands.mutation().decay, 0.0125);
    let e = refused("[islands]\nmutation_decay = 1.0\n");
    assert!(e.contains("islands.mutation_decay"), "{e}");
}

fn refused(text: &str) -> String {
    TrainConfig::from_toml(text, "bad.toml")
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_configs_are_refused_with_the_field_and_the_reason() {
    let e = refused("[islands]\nlambda = -1.0\n");
    assert!(
        e.contains("bad.toml") && e.contains("islands.lambda") && e.contains("non-negative"),
        "{e}"
    );
    let e = refused("[mainland]\nelite_fraction = 1.0\n");
    assert!(
        e.contains("mainland.elite_fraction") && e.contains("(0, 1)"),
        "{e}"
    );
    let e = refused("[mainland]\nteams = 1\n");
    assert!(
        e.contains("mainland.teams") && e.contains("at least 2"),
        "{e}"
    );
    let e = refused("[ppo]\nclip = 2.0\n");
    assert!(e.contains("ppo.clip"), "{e}");
    let e = refused("[islands]\npopulaton = 3\n");
    assert!(
        e.contains("islands.populaton") && e.contains("unknown field"),
        "{e}"
    );
    let e = refused("[balance]\nalpha = \"fast\"\n");
    assert!(e.contains("balance.alpha"), "{e}");
    let e = refused("[ppo]\nslot_input = [\"station\"]\n");
    assert!(e.contains("ppo.slot_input"), "{e}");
    let ok = TrainConfig::from_toml("[ppo]\nslot_input = [\"comms\"]\n", "ok.toml").unwrap();
    assert_eq!(ok.ppo.slot_input, [env_sim::Species::Comms]);
    assert!(ok.with_paper_options().ppo.slot_input.is_empty());
    let e = refused("[ppo]\nmemory = [\"clock\", \"poi-map\"]\n");
    assert!(e.contains("ppo.memory") && e.contains("poi-map"), "{e}");
    let ok = TrainConfig::from_toml("[ppo]\nmemory = [\"trail\", \"clock\"]\n", "ok.toml").unwrap();
    use policies::MemoryFeature::{Clock, Trail};
    assert_eq!(ok.ppo.memory, [Trail, Clock]);
    assert!(ok.clone().with_paper_options().ppo.memory.is_empty());
    // Without the own position the agents dead-reckon it: the trail, and the default's
    // `served`, train there too.
    let mut blind = env_sim::Scenario::load("loose").unwrap();
    blind.observe_position = false;
    assert!(learner::Mcaa::new(&blind, ok.clone(), 1, 1).is_ok());
    let timed = TrainConfig::from_toml("[ppo]\ncritic_time = true\n", "ok.toml").unwrap();
    assert!(timed.ppo.critic_time);
    assert!(!timed.with_paper_options().ppo.critic_time);
    let reference = TrainConfig::from_toml("[ppo]\nbackend = \"candle\"\n", "ok.toml").unwrap();
    assert_eq!(reference.ppo.backend, policies::Backend::Candle);
    assert_eq!(TrainConfig::default().ppo.backend, policies::Backend::Fused);
    let e = refused("[ppo]\nbackend = \"torch\"\n");
    assert!(e.contains("ppo.backend"), "{e}");
    let e = refused("[mainland]\nranking = \"best\"\n");
    assert!(
        e.contains("mainland.ranking") && e.contains("paired"),
        "{e}"
    );
    let e = refused("[islands]\npopulation = 20\nmax_archive = 10\n");
    assert!(e.contains("islands.max_archive"), "{e}");
}

#[test]
fn the_shipped_configs_load() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            TrainConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 3, "configs/ holds the adapt and loose configs");
    assert_eq!(
        TrainConfig::load(&dir.join("paper.toml")).unwrap(),
        TrainConfig::paper(),
        "configs/paper.toml is the paper's configuration"
    );
    for (file, cfg) in [
        ("merl.toml", TrainConfig::default().with_merl()),
        ("malthusian.toml", TrainConfig::default().with_malthusian()),
        ("icm.toml", TrainConfig::default().with_icm()),
    ] {
        assert_eq!(
            TrainConfig::load(&dir.join(file)).unwrap(),
            cfg,
            "configs/{file}"
        );
    }
}
