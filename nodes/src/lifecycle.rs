//! The managed-node lifecycle as ROS 2 defines it (the rcl_lifecycle default state machine): the
//! four primary states, the transitions a client asks for, what each leads to, and the
//! transition events. Pure: the agent node calls its callbacks (configure loads the bundle) and
//! serves `lifecycle_msgs`' services with it.
//!
//! ```
//! use nodes::lifecycle::{Lifecycle, LifecycleState, Outcome, Transition};
//!
//! let mut l = Lifecycle::default();
//! assert_eq!(l.state(), LifecycleState::Unconfigured);
//! let t = l.lookup(3, "").unwrap_err(); // activate is not offered before configure
//! assert!(t.contains("unconfigured"));
//! let events = l.apply(Transition::Configure, Outcome::Success, 0);
//! assert_eq!(l.state(), LifecycleState::Inactive);
//! assert_eq!(events[0].goal_state.label, "configuring");
//! assert_eq!(events[1].goal_state.label, "inactive");
//! ```

use msgs::lifecycle_msgs::{
    State, Transition as TransitionMsg, TransitionDescription, TransitionEvent,
};

/// A primary state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LifecycleState {
    #[default]
    Unconfigured,
    Inactive,
    Active,
    Finalized,
}

impl LifecycleState {
    pub const ALL: [LifecycleState; 4] = [
        LifecycleState::Unconfigured,
        LifecycleState::Inactive,
        LifecycleState::Active,
        LifecycleState::Finalized,
    ];

    /// `lifecycle_msgs/State` id.
    pub fn id(self) -> u8 {
        match self {
            LifecycleState::Unconfigured => 1,
            LifecycleState::Inactive => 2,
            LifecycleState::Active => 3,
            LifecycleState::Finalized => 4,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            LifecycleState::Unconfigured => "unconfigured",
            LifecycleState::Inactive => "inactive",
            LifecycleState::Active => "active",
            LifecycleState::Finalized => "finalized",
        }
    }

    pub fn msg(self) -> State {
        State {
            id: self.id(),
            label: self.label().into(),
        }
    }
}

/// A transition a client asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transition {
    Configure,
    Cleanup,
    Activate,
    Deactivate,
    Shutdown,
}

/// What the node's callback made of a transition.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Success,
    /// The callback refused (a bundle that does not load): the node goes back where it was
    /// (configure: unconfigured).
    Failure,
}

impl Transition {
    pub fn label(self) -> &'static str {
        match self {
            Transition::Configure => "configure",
            Transition::Cleanup => "cleanup",
            Transition::Activate => "activate",
            Transition::Deactivate => "deactivate",
            Transition::Shutdown => "shutdown",
        }
    }

    /// Its `lifecycle_msgs/Transition` id from `from` (shutdown has one per primary state).
    pub fn id(self, from: LifecycleState) -> u8 {
        match (self, from) {
            (Transition::Configure, _) => 1,
            (Transition::Cleanup, _) => 2,
            (Transition::Activate, _) => 3,
            (Transition::Deactivate, _) => 4,
            (Transition::Shutdown, LifecycleState::Inactive) => 6,
            (Transition::Shutdown, LifecycleState::Active) => 7,
            (Transition::Shutdown, _) => 5,
        }
    }

    /// The transition state it passes through.
    fn passing(self) -> State {
        let (id, label) = match self {
            Transition::Configure => (10, "configuring"),
            Transition::Cleanup => (11, "cleaningup"),
            Transition::Shutdown => (12, "shuttingdown"),
            Transition::Activate => (13, "activating"),
            Transition::Deactivate => (14, "deactivating"),
        };
        State {
            id,
            label: label.into(),
        }
    }

    /// The callback's transition (`on_configure_success` is 10, its failure 11, ...).
    fn callback(self, outcome: Outcome) -> TransitionMsg {
        let base = match self {
            Transition::Configure => 10,
            Transition::Cleanup => 20,
            Transition::Activate => 30,
            Transition::Deactivate => 40,
            Transition::Shutdown => 50,
        };
        match outcome {
            Outcome::Success => TransitionMsg {
                id: base,
                label: "transition_success".into(),
            },
            Outcome::Failure => TransitionMsg {
                id: base + 1,
                label: "transition_failure".into(),
            },
        }
    }

    /// Where it leads from `from` with `outcome`.
    pub fn goal(self, from: LifecycleState, outcome: Outcome) -> LifecycleState {
        match (self, outcome) {
            (Transition::Configure, Outcome::Success) => LifecycleState::Inactive,
            (Transition::Cleanup, Outcome::Success) => LifecycleState::Unconfigured,
            (Transition::Activate, Outcome::Success) => LifecycleState::Active,
            (Transition::Deactivate, Outcome::Success) => LifecycleState::Inactive,
            (Transition::Shutdown, Outcome::Success) => LifecycleState::Finalized,
            (_, Outcome::Failure) => from,
        }
    }
}

/// The transitions a client may ask for in `state`.
pub fn available(state: LifecycleState) -> &'static [Transition] {
    match state {
        LifecycleState::Unconfigured => &[Transition::Configure, Transition::Shutdown],
        LifecycleState::Inactive => &[
            Transition::Cleanup,
            Transition::Activate,
            Transition::Shutdown,
        ],
        LifecycleState::Active => &[Transition::Deactivate, Transition::Shutdown],
        LifecycleState::Finalized => &[],
    }
}

/// A description as `get_available_transitions` gives it: the transition, its start state and
/// the transition state it goes to.
fn describe(from: LifecycleState, t: Transition) -> TransitionDescription {
    TransitionDescription {
        transition: TransitionMsg {
            id: t.id(from),
            label: t.label().into(),
        },
        start_state: from.msg(),
        goal_state: t.passing(),
    }
}

/// One node's lifecycle.
#[derive(Clone, Debug, Default)]
pub struct Lifecycle {
    state: LifecycleState,
}

impl Lifecycle {
    pub fn state(&self) -> LifecycleState {
        self.state
    }

    /// What `get_available_transitions` answers now.
    pub fn available_transitions(&self) -> Vec<TransitionDescription> {
        available(self.state)
            .iter()
            .map(|&t| describe(self.state, t))
            .collect()
    }

    /// Every transition of the graph (`get_transition_graph`).
    pub fn transition_graph() -> Vec<TransitionDescription> {
        LifecycleState::ALL
            .iter()
            .flat_map(|&s| available(s).iter().map(move |&t| describe(s, t)))
            .collect()
    }

    /// Every state (`get_available_states`), primary and transition states.
    pub fn all_states() -> Vec<State> {
        let mut out: Vec<State> = vec![State {
            id: 0,
            label: "unknown".into(),
        }];
        out.extend(LifecycleState::ALL.iter().map(|s| s.msg()));
        for t in [
            Transition::Configure,
            Transition::Cleanup,
            Transition::Shutdown,
            Transition::Activate,
            Transition::Deactivate,
        ] {
            out.push(t.passing());
        }
        out.push(State {
            id: 15,
            label: "errorprocessing".into(),
        });
        out
    }

    /// The transition a `change_state` request names, as rcl reads it: by id, or by label when
    /// the id is 0; refused (with the reason) when the state does not offer it.
    pub fn lookup(&self, id: u8, label: &str) -> Result<Transition, String> {
        let offered = available(self.state);
        let found = if id == 0 && !label.is_empty() {
            offered.iter().find(|t| t.label() == label)
        } else {
            offered.iter().find(|t| t.id(self.state) == id)
        };
        found.copied().ok_or_else(|| {
            let what = if id == 0 {
                format!("transition {label:?}")
            } else {
                format!("transition {id}")
            };
            format!(
                "{what} is not offered in state {}; offered: {}",
                self.state.label(),
                offered
                    .iter()
                    .map(|t| format!("{} ({})", t.label(), t.id(self.state)))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
    }

    /// Takes `t` with the callback's `outcome`: the node's new state and the two transition
    /// events (into the transition state, then out of it), stamped `timestamp` (nanoseconds).
    pub fn apply(
        &mut self,
        t: Transition,
        outcome: Outcome,
        timestamp: u64,
    ) -> [TransitionEvent; 2] {
        let from = self.state;
        let goal = t.goal(from, outcome);
        self.state = goal;
        [
            TransitionEvent {
                timestamp,
                transition: TransitionMsg {
                    id: t.id(from),
                    label: t.label().into(),
                },
                start_state: from.msg(),
                goal_state: t.passing(),
            },
            TransitionEvent {
                timestamp,
                transition: t.callback(outcome),
                start_state: t.passing(),
                goal_state: goal.msg(),
            },
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_machine_by_hand() {
        let mut l = Lifecycle::default();
        // configure fails: back to unconfigured, through configuring, with on_configure_failure.
        let e = l.apply(Transition::Configure, Outcome::Failure, 7);
        assert_eq!(l.state(), LifecycleState::Unconfigured);
        assert_eq!((e[0].transition.id, e[0].goal_state.id), (1, 10));
        assert_eq!((e[1].transition.id, e[1].goal_state.id), (11, 1));
        assert_eq!(e[1].timestamp, 7);
        l.apply(Transition::Configure, Outcome::Success, 0);
        assert_eq!(l.lookup(3, "").unwrap(), Transition::Activate);
        assert_eq!(l.lookup(0, "activate").unwrap(), Transition::Activate);
        assert_eq!(l.lookup(6, "").unwrap(), Transition::Shutdown);
        assert!(l.lookup(7, "").is_err(), "active_shutdown from inactive");
        assert!(l.lookup(4, "").unwrap_err().contains("activate (3)"));
        let e = l.apply(Transition::Activate, Outcome::Success, 0);
        assert_eq!(l.state(), LifecycleState::Active);
        assert_eq!(e[1].transition.id, 30);
        assert_eq!(e[1].transition.label, "transition_success");
        let ids: Vec<u8> = l
            .available_transitions()
            .iter()
            .map(|d| d.transition.id)
            .collect();
        assert_eq!(ids, [4, 7]);
        l.apply(Transition::Deactivate, Outcome::Success, 0);
        assert_eq!(l.state(), LifecycleState::Inactive);
        l.apply(Transition::Shutdown, Outcome::Success, 0);
        assert_eq!(l.state(), LifecycleState::Finalized);
        assert!(l.available_transitions().is_empty());
    }

    #[test]
    fn the_graph_and_the_states() {
        // 2 from unconfigured, 3 from inactive, 2 from active.
        assert_eq!(Lifecycle::transition_graph().len(), 7);
        let ids: Vec<u8> = Lifecycle::all_states().iter().map(|s| s.id).collect();
        assert_eq!(ids, [0, 1, 2, 3, 4, 10, 11, 12, 13, 14, 15]);
    }
}
