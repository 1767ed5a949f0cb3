//! The run's few best teams, the candidates for export (`mainland.leaders`): which validated
//! team is worth scoring on the export episodes, how the few kept are ranked, and which of them
//! is exported.
//!
//! Apart from `mcaa.rs` so that the rule reads, and is tested, without a run: every function
//! here takes the scores as they are and plays no episode.

use crate::config::Leaders;
use crate::mcaa::{BestTeam, LEADERS};

/// Whether a team of validation score `validation` is scored on the export episodes: while
/// fewer than [`LEADERS`] are kept, or when it beats the weakest validation among them.
pub(crate) fn wants(leaders: &[BestTeam], validation: f64) -> bool {
    let worst = leaders
        .iter()
        .map(|l| l.validation)
        .fold(f64::INFINITY, f64::min);
    leaders.len() < LEADERS || validation > worst
}

/// `team`, scored on both sets, joins the leaders; the best [`LEADERS`] by
/// [`BestTeam::rank`] stay, best first (a tie keeps the earlier first).
pub(crate) fn admit(
    leaders: &mut Vec<BestTeam>,
    team: BestTeam,
    rule: Leaders,
    validation_episodes: usize,
    export_episodes: usize,
) {
    leaders.push(team);
    let rank = |t: &BestTeam| t.rank(rule, validation_episodes, export_episodes);
    leaders.sort_by(|a, b| rank(b).total_cmp(&rank(a)));
    leaders.truncate(LEADERS);
}

/// The team to export: under `validation` the leader best on the export episodes (on a tie,
/// the better validated); under `pooled` the first, the best on every held-out episode it
/// played.
pub(crate) fn export_of(leaders: &[BestTeam], rule: Leaders) -> Option<&BestTeam> {
    match rule {
        // `max_by` takes the greater: on a tie of exports, the greater validation.
        Leaders::Validation => leaders.iter().max_by(|a, b| {
            a.export
                .total_cmp(&b.export)
                .then(a.validation.total_cmp(&b.validation))
        }),
        Leaders::Pooled => leaders.first(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mainland::TeamSnapshot;

    fn team(id: f64, validation: f64, export: f64) -> BestTeam {
        BestTeam {
            // The snapshot's fitness names the team; nothing here reads it.
            team: TeamSnapshot {
                fitness: id,
                visited: 0.0,
                policies: Vec::new(),
                slots: Default::default(),
            },
            validation,
            export,
            export_visited: 0.0,
        }
    }

    fn ids(leaders: &[BestTeam]) -> Vec<f64> {
        leaders.iter().map(|l| l.team.fitness).collect()
    }

    /// One run's candidates, in the order they come, 16 validation and 64 export episodes:
    /// team 6 validates at 190 and scores 201 on the export episodes (pooled (16 * 190 + 64 *
    /// 201) / 80 = 198.8); team 1 scores 200 on both; four luckier ones follow, 210 to 213 on
    /// validation and 190 on the export episodes (pooled 194, 194.2, 194.4, 194.6).
    fn run(rule: Leaders) -> Vec<BestTeam> {
        let mut leaders = Vec::new();
        for t in [
            team(6.0, 190.0, 201.0),
            team(1.0, 200.0, 200.0),
            team(2.0, 210.0, 190.0),
            team(3.0, 211.0, 190.0),
            team(4.0, 212.0, 190.0),
            team(5.0, 213.0, 190.0),
        ] {
            assert!(wants(&leaders, t.validation));
            admit(&mut leaders, t, rule, 16, 64);
        }
        leaders
    }

    #[test]
    fn pooled_leaders_keep_the_team_best_on_all_its_episodes() {
        assert_eq!(team(0.0, 210.0, 190.0).rank(Leaders::Pooled, 16, 64), 194.0);
        assert_eq!(
            team(0.0, 210.0, 190.0).rank(Leaders::Validation, 16, 64),
            210.0
        );
        let leaders = run(Leaders::Pooled);
        // 200 and 198.8 against 194.6 at most: teams 1 and 6 stay, teams 2 and 3 go.
        assert_eq!(ids(&leaders), [1.0, 6.0, 5.0, 4.0]);
        // The export is the best on all 80 episodes, not team 6, the best on the 64 alone.
        assert_eq!(
            export_of(&leaders, Leaders::Pooled).unwrap().team.fitness,
            1.0
        );
        // The weakest validation kept is 190: a team validated at 190 is not scored again.
        assert!(!wants(&leaders, 190.0));
        assert!(wants(&leaders, 190.5));
    }

    #[test]
    fn validation_leaders_drop_the_teams_best_on_the_export_episodes() {
        let leaders = run(Leaders::Validation);
        // The four luckiest by validation push teams 1 and 6 out, and the export is one of them.
        assert_eq!(ids(&leaders), [5.0, 4.0, 3.0, 2.0]);
        // Level on the export episodes: the better validated.
        assert_eq!(
            export_of(&leaders, Leaders::Validation)
                .unwrap()
                .team
                .fitness,
            5.0
        );
        assert!(!wants(&leaders, 210.0));
        assert!(export_of(&[], Leaders::Pooled).is_none());
        // Before the luckier ones come, the best on the export episodes is exported.
        let mut early = Vec::new();
        for t in [team(6.0, 190.0, 201.0), team(1.0, 200.0, 200.0)] {
            admit(&mut early, t, Leaders::Validation, 16, 64);
        }
        assert_eq!(ids(&early), [1.0, 6.0]);
        assert_eq!(
            export_of(&early, Leaders::Validation).unwrap().team.fitness,
            6.0
        );
    }
}
