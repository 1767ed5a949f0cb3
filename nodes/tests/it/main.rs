//! The nodes over real DDS on loopback, each test on a domain of its own: the lockstep equals
//! the in-process run bit for bit; lost, killed and misbehaving agents; agents that outlive the
//! simulator; the domain and discovery settings; namespaces, parameters and pacing.

mod common;
#[path = "../../../tests/support/domain.rs"]
mod domain;
mod faults;
mod lockstep;
mod one_participant;
mod ros;
mod settings;
