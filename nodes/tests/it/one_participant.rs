//! Two nodes of one process hear each other, as two rclcpp nodes of one context do: one DDS
//! participant, its writers delivering to its own readers (reliable and best effort) through
//! the participant itself, while a peer on another participant still hears the same writer
//! over loopback UDP.

use crate::common::context;
use msgs::mcaa_msgs::AgentObservation;
use nodes::topics;
use std::time::{Duration, Instant};

/// Takes from `take` until `n` messages came or `patience` ran out; their steps, in order.
fn steps(mut take: impl FnMut() -> Option<u32>, n: usize, patience: Duration) -> Vec<u32> {
    let start = Instant::now();
    let mut got = Vec::new();
    while got.len() < n && start.elapsed() < patience {
        match take() {
            Some(s) => got.push(s),
            None => std::thread::sleep(Duration::from_micros(200)),
        }
    }
    got
}

#[test]
fn nodes_of_one_participant_hear_each_other_and_a_peer_elsewhere_hears_them_too() {
    let lease = crate::domain::lease();
    let ctx = context(lease.id());
    let mut talker = topics::new_node(&ctx, "/", "talker").unwrap();
    let mut local = topics::new_node(&ctx, "/", "local_listener").unwrap();
    let topic = "/robot/observation";
    let writer = topics::publisher::<AgentObservation>(&mut talker, topic).unwrap();
    let reliable = topics::subscription::<AgentObservation>(&mut local, topic).unwrap();
    let best_effort = topics::lockstep_subscription::<AgentObservation>(&mut local, topic).unwrap();
    // The same topic heard from another participant of this machine.
    let elsewhere = context(lease.id());
    let mut remote = topics::new_node(&elsewhere, "/", "remote_listener").unwrap();
    let remote_reader = topics::subscription::<AgentObservation>(&mut remote, topic).unwrap();

    // Matching is local for the first two readers, through discovery over loopback for the
    // third: wait until each side of that pair knows the other, then a little (a volatile
    // sample sent before the writer has matched would be lost to it, and the test with it).
    let start = Instant::now();
    while (remote.publisher_count(topic) == 0 || talker.subscription_count(topic) == 0)
        && start.elapsed() < Duration::from_secs(20)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        remote.publisher_count(topic) > 0,
        "the peer never discovered the writer"
    );
    std::thread::sleep(Duration::from_millis(500));
    let n = 50u32;
    for step in 0..n {
        let msg = AgentObservation {
            step,
            ..Default::default()
        };
        topics::publish(&writer, msg, Duration::from_secs(5)).unwrap();
        // Paced as the lockstep is: a reader's cache keeps its depth, not a burst.
        std::thread::sleep(Duration::from_millis(2));
    }
    let want: Vec<u32> = (0..n).collect();
    fn take(r: &ros2_client::Subscription<AgentObservation>) -> impl FnMut() -> Option<u32> + '_ {
        move || r.take().ok().flatten().map(|(m, _)| m.step)
    }
    let patience = Duration::from_secs(20);
    assert_eq!(
        steps(take(&reliable), n as usize, patience),
        want,
        "reliable, same participant"
    );
    assert_eq!(
        steps(take(&best_effort), n as usize, patience),
        want,
        "best effort, same participant"
    );
    assert_eq!(
        steps(take(&remote_reader), n as usize, patience),
        want,
        "another participant"
    );
}
