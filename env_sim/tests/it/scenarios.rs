//! Scenario files: the presets load, bad files are refused with the field and the reason.

use env_sim::{Scenario, Species};

fn refused(toml: &str) -> env_sim::ScenarioError {
    match Scenario::from_toml(toml, "bad.toml") {
        Ok(_) => panic!("accepted:\n{toml}"),
        Err(e) => e,
    }
}

const POI: &str = "[[pois]]\ncount = 2\nvalue = 10.0\n";

#[test]
fn every_preset_loads_with_the_spec_numbers() {
    for name in ["loose", "tight-3", "tight-5", "tight-7", "adapt", "classic"] {
        let s = Scenario::load(name).unwrap();
        assert_eq!(
            (s.world.width, s.world.height, s.steps),
            (50.0, 50.0, 60),
            "{name}"
        );
        let s0 = s.stage(0).unwrap();
        assert!(s0.poi_count() > 0);
    }
    let loose = Scenario::load("loose").unwrap();
    assert_eq!(loose.poi_count(), 24);
    assert_eq!(
        (loose.team.rovers, loose.team.drones, loose.team.comms),
        (10, 6, 4)
    );
    assert_eq!(loose.obs_dim(Species::Rover), 27);
    assert_eq!(loose.obs_dim(Species::Drone), 903);
    for c in [3, 5, 7] {
        let t = Scenario::load(&format!("tight-{c}")).unwrap();
        assert!(t.pois.iter().all(|g| g.coupling == c));
        assert_eq!((t.team.rovers, t.team.drones, t.team.comms), (12, 4, 4));
    }
    let adapt = Scenario::load("adapt").unwrap();
    assert_eq!(adapt.stage_count(), 3);
    assert_eq!(adapt.stage_length, 30);
    assert!(
        adapt
            .stage(1)
            .unwrap()
            .pois
            .iter()
            .all(|g| g.low_power && g.coupling == 3)
    );
    assert_eq!(adapt.stage(2).unwrap().poi_count(), 24);
    assert!(adapt.stage(3).is_err());
    let classic = Scenario::load("classic").unwrap();
    assert!(!classic.require_comms && classic.rover.unlimited_energy);
    assert_eq!(classic.rover.fixed_radius, Some(5.0));
    assert_eq!(classic.start_energy(Species::Rover), None);
}

#[test]
fn presets_round_trip_through_toml() {
    for name in ["loose", "adapt", "classic"] {
        let s = Scenario::load(name).unwrap();
        let again = Scenario::from_toml(&s.to_toml(), name).unwrap();
        assert_eq!(s, again);
    }
}

#[test]
fn observe_position_false_gives_the_paper_sizes() {
    let s = Scenario::from_toml(
        &format!("name = \"p\"\nobserve_position = false\n{POI}"),
        "p",
    )
    .unwrap();
    assert_eq!(s.obs_dim(Species::Rover), 25);
    assert_eq!(s.obs_dim(Species::Comms), 25);
    assert_eq!(s.obs_dim(Species::Drone), 901);
}

#[test]
fn unknown_field_is_named() {
    let e = refused(&format!("name = \"x\"\nsteps = 60\nspeed = 3\n{POI}"));
    assert!(e.reason().unwrap().contains("unknown field `speed`"), "{e}");
    assert!(e.field().unwrap().contains("speed"), "{e}");
    let e = refused(&format!("name = \"x\"\n[world]\nwidht = 3.0\n{POI}"));
    assert!(e.reason().unwrap().contains("widht"), "{e}");
}

#[test]
fn bad_numbers_are_refused_with_their_field() {
    let cases = [
        (
            format!("name = \"x\"\n[world]\nwidth = -50.0\n{POI}"),
            "world.width",
            "positive",
        ),
        (format!("name = \"x\"\nsteps = 0\n{POI}"), "steps", "1..="),
        (
            format!("name = \"x\"\n[rover]\nstart_energy = 0.0\n{POI}"),
            "rover.start_energy",
            "positive",
        ),
        (
            format!("name = \"x\"\n[rover]\ninitial_radius = 11.0\n{POI}"),
            "rover.initial_radius",
            "[3, 10]",
        ),
        (
            format!("name = \"x\"\n[world]\nstart_square = 60.0\n{POI}"),
            "world.start_square",
            "smaller",
        ),
        (
            "name = \"x\"\n[[pois]]\ncount = 1\nvalue = -1.0\n".into(),
            "pois[0].value",
            "positive",
        ),
        (
            "name = \"x\"\n[[pois]]\ncount = 1\nvalue = 1.0\ncoupling = 0\n".into(),
            "pois[0].coupling",
            "at least 1",
        ),
        (
            "name = \"x\"\n[[pois]]\ncount = 2\nvalue = 1.0\npositions = [[1.0, 1.0]]\n".into(),
            "pois[0].positions",
            "1 positions",
        ),
        (
            "name = \"x\"\n[[pois]]\ncount = 1\nvalue = 1.0\npositions = [[51.0, 1.0]]\n".into(),
            "pois[0].positions[0]",
            "outside",
        ),
        ("name = \"x\"\n".into(), "pois", "no POIs"),
        (
            format!("name = \"x\"\nstart = {{ rovers = [[-1.0, 0.0]] }}\n{POI}"),
            "start.rovers[0]",
            "outside",
        ),
    ];
    for (toml, field, reason) in cases {
        let e = refused(&toml);
        assert_eq!(e.field().unwrap(), field, "{e}");
        assert!(e.reason().unwrap().contains(reason), "{e}");
        assert!(
            e.to_string().contains("bad.toml"),
            "the message names the file: {e}"
        );
    }
}

#[test]
fn a_default_team_that_can_never_capture_is_refused() {
    let e = refused(
        "name = \"x\"\n[team]\nrovers = 2\ndrones = 1\ncomms = 1\n[[pois]]\ncount = 1\nvalue = 1.0\ncoupling = 3\n",
    );
    assert_eq!(e.field().unwrap(), "pois[0].coupling");
    assert!(
        e.reason()
            .unwrap()
            .contains("larger than the default team's 2 rovers"),
        "{e}"
    );
    let e = refused(&format!(
        "name = \"x\"\n[team]\nrovers = 2\ndrones = 1\ncomms = 0\n{POI}"
    ));
    assert_eq!(e.field().unwrap(), "team.comms");
    // Without the comms requirement the same team is fine.
    Scenario::from_toml(
        &format!(
            "name = \"x\"\nrequire_comms = false\n[team]\nrovers = 2\ndrones = 1\ncomms = 0\n{POI}"
        ),
        "ok",
    )
    .unwrap();
    let e = refused(&format!(
        "name = \"x\"\n[team]\nrovers = 0\ndrones = 3\ncomms = 1\n{POI}"
    ));
    assert_eq!(e.field().unwrap(), "team.rovers");
}

#[test]
fn stages_are_checked_each() {
    let e = refused(
        "name = \"x\"\n[[stages]]\n[[stages.pois]]\ncount = 1\nvalue = 1.0\n[[stages]]\n[[stages.pois]]\ncount = 1\nvalue = 1.0\ncoupling = 99\n",
    );
    assert_eq!(e.field().unwrap(), "stages[1].pois[0].coupling");
    let e = refused(&format!(
        "name = \"x\"\n{POI}[[stages]]\n[[stages.pois]]\ncount = 1\nvalue = 1.0\n"
    ));
    assert_eq!(e.field().unwrap(), "pois");
}

#[test]
fn unknown_names_and_missing_files_are_refused() {
    let e = Scenario::load("no-such-preset").unwrap_err();
    assert!(
        e.reason().unwrap().contains("not a preset") && e.reason().unwrap().contains("loose"),
        "{e}"
    );
    let dir = std::env::temp_dir().join(format!("mcaa-scenario-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("broken.toml");
    std::fs::write(
        &p,
        "name = \"x\"\n[[pois]]\ncount = \"many\"\nvalue = 1.0\n",
    )
    .unwrap();
    let e = Scenario::load(p.to_str().unwrap()).unwrap_err();
    assert!(e.field().unwrap().contains("count"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn refusals_keep_their_cause_and_their_text() {
    use std::error::Error as _;
    // A directory exists but does not read as a file: the I/O error stays the source.
    let dir = std::env::temp_dir().join(format!("mcaa-scenario-dir-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let e = Scenario::load(dir.to_str().unwrap()).unwrap_err();
    assert!(matches!(e, env_sim::Error::Read { .. }), "{e:?}");
    assert_eq!(e.field(), Some("(file)"));
    let io = e
        .source()
        .unwrap()
        .downcast_ref::<std::io::Error>()
        .unwrap();
    assert_eq!(
        e.to_string(),
        format!(
            "scenario `{}`: field `(file)`: cannot read: {io}",
            dir.display()
        )
    );
    std::fs::remove_dir_all(&dir).ok();
    // The parser's error too; the message keeps its short form.
    let e = refused(&format!("name = \"x\"\nspeed = 3\n{POI}"));
    assert!(e.source().is_some(), "{e:?}");
    assert!(
        matches!(&e, env_sim::Error::Toml { source, .. } if source.message().contains("speed")),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        format!(
            "scenario `bad.toml`: field `{}`: {}",
            e.field().unwrap(),
            e.reason().unwrap()
        )
    );
    // Stages asked for that are not there.
    let loose = Scenario::load("loose").unwrap();
    assert_eq!(
        loose.stage(1).unwrap_err().to_string(),
        "scenario `loose`: field `stages`: stage 2 asked for, but the scenario has no stages"
    );
    let adapt = Scenario::load("adapt").unwrap();
    let e = adapt.stage(adapt.stage_count()).unwrap_err();
    assert_eq!(
        e.reason().unwrap(),
        format!(
            "stage {} asked for, but the scenario has {} stages",
            adapt.stage_count() + 1,
            adapt.stage_count()
        )
    );
    // Batch errors carry no field.
    let e = env_sim::EnvBatch::new(&adapt, vec![adapt.team]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenario `adapt` has stages: pick one with Scenario::stage(n) first"
    );
    assert_eq!((e.field(), e.reason()), (None, None));
}
