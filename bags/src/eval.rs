//! [`eval`]: each recorded episode re-scored from its `/env/state` messages alone, with the
//! simulator's own capture code ([`env_sim::EnvState::poi_scores`]), and compared with what the
//! recording says (every POI's `best_score` on every state, and `team_fitness`).

use crate::error::BagError;
use crate::reader::Bag;
use env_sim::Scenario;
use msgs::mcaa_msgs::EnvState;

/// One episode's check.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeCheck {
    pub episode: u32,
    pub states: usize,
    /// `team_fitness` of the last recorded state.
    pub recorded: f64,
    /// The sum over POIs of the best recomputed score.
    pub recomputed: f64,
    pub pois_visited: usize,
    pub pois: usize,
    /// What disagrees, first ones first (empty when the episode checks out).
    pub problems: Vec<String>,
    /// The bag's last episode, cut short (a killed recorder, then `recover`): its states are
    /// a clean start of an episode whose scores agree, only its end is missing. Not a problem.
    pub cut: bool,
}

impl EpisodeCheck {
    /// "ok", "cut" or "mismatch".
    pub fn status(&self) -> &'static str {
        match (self.problems.is_empty(), self.cut) {
            (false, _) => "mismatch",
            (true, true) => "cut",
            (true, false) => "ok",
        }
    }
}

/// Every episode of a bag, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    pub scenario: String,
    pub episodes: Vec<EpisodeCheck>,
}

impl Evaluation {
    pub fn ok(&self) -> bool {
        !self.episodes.is_empty() && self.episodes.iter().all(|e| e.problems.is_empty())
    }
}

/// The scenario a bag was recorded on, from its metadata; `fallback` when it has none.
pub fn scenario_of(bag: &Bag, fallback: Option<&Scenario>) -> Result<Scenario, BagError> {
    match (bag.custom().get("scenario_toml"), fallback) {
        (_, Some(s)) => Ok(s.clone()),
        (Some(text), None) => {
            Scenario::from_toml(text, "the bag's scenario").map_err(|source| BagError::Scenario {
                path: bag.path().into(),
                source,
            })
        }
        (None, None) => Err(BagError::Corrupt(
            bag.path().into(),
            "no scenario in the bag's metadata; name one with --scenario".into(),
        )),
    }
}

const MAX_PROBLEMS: usize = 10;

struct Running {
    check: EpisodeCheck,
    best: Vec<f32>,
    last_step: Option<u32>,
}

impl Running {
    fn new(episode: u32) -> Running {
        Running {
            check: EpisodeCheck {
                episode,
                states: 0,
                recorded: 0.0,
                recomputed: 0.0,
                pois_visited: 0,
                pois: 0,
                problems: Vec::new(),
                cut: false,
            },
            best: Vec::new(),
            last_step: None,
        }
    }

    fn problem(&mut self, p: String) {
        if self.check.problems.len() < MAX_PROBLEMS {
            self.check.problems.push(p);
        }
    }

    fn add(&mut self, msg: &EnvState, scenario: &Scenario) {
        let state = match msgs::state_from_msg(msg) {
            Ok(s) => s,
            Err(e) => return self.problem(format!("step {}: unreadable state: {e}", msg.step)),
        };
        if self.check.states == 0 {
            self.best = vec![0.0; state.pois.len()];
            self.check.pois = state.pois.len();
            if state.step != 0 {
                self.problem(format!("starts at step {}, not 0", state.step));
            }
        } else if state.pois.len() != self.best.len() {
            return self.problem(format!("step {}: the POIs changed", state.step));
        }
        if let Some(last) = self.last_step
            && state.step != last + 1
        {
            self.problem(format!(
                "states missing: step {} follows step {last}",
                state.step
            ));
        }
        self.last_step = Some(state.step);
        self.check.states += 1;
        let scores = state.poi_scores(scenario.require_comms);
        for (k, (p, s)) in state.pois.iter().zip(scores).enumerate() {
            self.best[k] = self.best[k].max(s);
            if p.best_score.to_bits() != self.best[k].to_bits() {
                self.problem(format!(
                    "step {}: POI {k} recorded best score {}, recomputed {}",
                    state.step, p.best_score, self.best[k]
                ));
            }
        }
        let sum: f64 = self.best.iter().map(|&b| b as f64).sum();
        if state.team_fitness != sum {
            self.problem(format!(
                "step {}: recorded team fitness {}, recomputed {sum}",
                state.step, state.team_fitness
            ));
        }
        self.check.recorded = state.team_fitness;
        self.check.recomputed = sum;
        self.check.pois_visited = self.best.iter().filter(|&&b| b > 0.0).count();
    }

    /// `last`: the bag's last episode, which may be cut (its end only missing) without fault.
    fn finish(mut self, steps: u32, last: bool) -> EpisodeCheck {
        if self.last_step != Some(steps) {
            if last && self.check.problems.is_empty() {
                self.check.cut = true;
            } else {
                let at = self.last_step.map_or("none".into(), |s| s.to_string());
                self.problem(format!("ends at step {at}, not {steps}: incomplete"));
            }
        }
        self.check
    }
}

/// Checks every episode recorded on `/env/state`.
pub fn eval(bag: &Bag, scenario: &Scenario) -> Result<Evaluation, BagError> {
    let states: Vec<EnvState> = bag.read(msgs::topics::ENV_STATE)?;
    let mut episodes = Vec::new();
    let mut current: Option<Running> = None;
    for msg in &states {
        if current
            .as_ref()
            .is_some_and(|r| r.check.episode != msg.episode)
        {
            episodes.push(current.take().unwrap().finish(scenario.steps, false));
        }
        current
            .get_or_insert_with(|| Running::new(msg.episode))
            .add(msg, scenario);
    }
    if let Some(r) = current {
        episodes.push(r.finish(scenario.steps, true));
    }
    Ok(Evaluation {
        scenario: scenario.name.clone(),
        episodes,
    })
}
