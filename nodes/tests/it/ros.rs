//! What ROS users expect of the nodes, from another participant: agent nodes in their robots'
//! namespaces, their parameters over the parameter services (set from `-p` and refused where
//! read-only), and live pacing.

use crate::common::{context, patient, random_bundle, small_team};
use env_sim::Scenario;
use nodes::{AgentHost, AgentSetup, AgentTimeouts, ParameterValue, RosArgs, SimulatorNode};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Name, ServiceMapping, ServiceTypeName};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

fn ros(line: &str) -> RosArgs {
    let args = line.split_whitespace().map(String::from);
    RosArgs::split(std::iter::once("--ros-args".to_string()).chain(args))
        .unwrap()
        .1
}

/// One call of service `name` of type `rcl_interfaces/TYPE`, resent every half second until
/// answered (a request sent before the match is lost) or 20 s.
fn call<Req, Resp>(node: &mut ros2_client::Node, name: &str, ty: &str, req: Req) -> Resp
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let qos = ros2_client::QosProfile::publisher_default()
        .history(ros2_client::qos::History::KeepLast { depth: 1 });
    let client = node
        .create_client::<Req, Resp>(
            ServiceMapping::Enhanced,
            &Name::parse(name).unwrap(),
            &ServiceTypeName::new("rcl_interfaces", ty),
            qos.clone(),
            qos,
        )
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        let id = client.send_request(req.clone()).unwrap();
        let resend = Instant::now() + Duration::from_millis(500);
        while Instant::now() < resend {
            if let Ok(Some((rid, resp))) = client.receive_response()
                && rid == id
            {
                return resp;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    panic!("no answer from {name}");
}

fn value(v: &raw::ParameterValue) -> ParameterValue {
    v.clone().into()
}

#[test]
fn an_agent_sits_in_its_robots_namespace_and_serves_its_parameters() {
    let scenario = Scenario::load("loose").unwrap();
    let bundle = random_bundle(&scenario, small_team(), 3);
    let lease = crate::domain::lease();
    let setup = AgentSetup {
        ros: ros("-r __ns:=/robot7 -p idle_timeout:=7.5"),
        bundle_path: "team.safetensors".into(),
        timeouts: AgentTimeouts::default(),
        ..AgentSetup::default()
    };
    let mut host =
        AgentHost::with_ros(&context(lease.id()), &bundle, &["rover_1".into()], &setup).unwrap();
    assert_eq!(host.node_names(), vec!["/robot7/mcaa_agent".to_string()]);
    // `-p` set the parameter the run loop reads.
    assert_eq!(
        host.timeouts(AgentTimeouts::default()).idle,
        Duration::from_secs_f64(7.5)
    );
    // The node serves its services from its own loop, as `run` does on every tick.
    let done = Arc::new(AtomicBool::new(false));
    let d = done.clone();
    let serving = std::thread::spawn(move || {
        while !d.load(Ordering::Relaxed) {
            host.serve_requests();
            std::thread::sleep(Duration::from_millis(5));
        }
        host
    });

    let mut probe = nodes::topics::new_node(&context(lease.id()), "/", "param_probe").unwrap();
    let got: GetParametersResponse = call(
        &mut probe,
        "/robot7/mcaa_agent/get_parameters",
        "GetParameters",
        GetParametersRequest {
            names: vec!["slot".into(), "idle_timeout".into(), "bundle".into()],
        },
    );
    let got: Vec<ParameterValue> = got.values.iter().map(value).collect();
    assert_eq!(
        got,
        vec![
            ParameterValue::String("rover_1".into()),
            ParameterValue::Double(7.5),
            ParameterValue::String("team.safetensors".into()),
        ]
    );

    let set = |name: &str, v: ParameterValue| SetParametersRequest {
        parameter: vec![raw::Parameter {
            name: name.into(),
            value: v.into(),
        }],
    };
    let ok: SetParametersResponse = call(
        &mut probe,
        "/robot7/mcaa_agent/set_parameters",
        "SetParameters",
        set("idle_timeout", ParameterValue::Double(3.0)),
    );
    assert!(ok.results[0].successful, "{}", ok.results[0].reason);
    let refused: SetParametersResponse = call(
        &mut probe,
        "/robot7/mcaa_agent/set_parameters",
        "SetParameters",
        set("slot", ParameterValue::String("rover_0".into())),
    );
    assert!(!refused.results[0].successful);
    assert!(refused.results[0].reason.contains("read-only"));
    let wrong_type: SetParametersResponse = call(
        &mut probe,
        "/robot7/mcaa_agent/set_parameters",
        "SetParameters",
        set("idle_timeout", ParameterValue::String("soon".into())),
    );
    assert!(!wrong_type.results[0].successful);
    let undeclared: SetParametersResponse = call(
        &mut probe,
        "/robot7/mcaa_agent/set_parameters",
        "SetParameters",
        set("speed", ParameterValue::Double(1.0)),
    );
    assert!(!undeclared.results[0].successful);
    done.store(true, Ordering::Relaxed);
    let host = serving.join().unwrap();
    assert_eq!(
        host.timeouts(AgentTimeouts::default()).idle,
        Duration::from_secs(3),
        "a set over the service is what the run loop reads"
    );
}

#[test]
fn several_slots_in_one_process_cannot_take_one_namespace() {
    let scenario = Scenario::load("loose").unwrap();
    let bundle = random_bundle(&scenario, small_team(), 3);
    let lease = crate::domain::lease();
    let setup = AgentSetup {
        ros: ros("-r __ns:=/robot7"),
        ..AgentSetup::default()
    };
    let e = AgentHost::with_ros(&context(lease.id()), &bundle, &[], &setup)
        .err()
        .expect("refused");
    assert!(e.to_string().contains("--slot"), "{e}");
}

#[test]
fn a_paced_run_publishes_a_state_every_period() {
    let scenario = Scenario::load("loose").unwrap();
    let team = small_team();
    let bundle = random_bundle(&scenario, team, 4);
    let lease = crate::domain::lease();
    let stop = Arc::new(AtomicBool::new(false));
    let mut host = AgentHost::new(&context(lease.id()), &bundle, &[]).unwrap();
    let s = stop.clone();
    let agents = std::thread::spawn(move || host.run(&s, AgentTimeouts::default()));
    let hz = 40.0;
    let lockstep = patient().with_rate(hz).unwrap();
    let mut sim = SimulatorNode::new(&context(lease.id()), &scenario, team, lockstep).unwrap();
    let mut at = Vec::new();
    for e in 0..2 {
        sim.run_episode(e, &stop, |_| at.push(Instant::now()))
            .unwrap();
    }
    stop.store(true, Ordering::Relaxed);
    agents.join().unwrap().unwrap();
    // The first state waits for discovery; from the second on the period holds, across the
    // episode boundary too.
    let gaps: Vec<f64> = at
        .windows(2)
        .skip(1)
        .map(|w| (w[1] - w[0]).as_secs_f64())
        .collect();
    let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
    let period = 1.0 / hz;
    assert!(
        (mean - period).abs() < 0.05 * period,
        "mean period {mean:.4} s against {period:.4} s"
    );
    // No bound on a single gap: each state goes out when it is due (a period after the last
    // was due), so one the team answered late is followed by one sooner than a period (10.5
    // ms at 40 Hz was seen with the suite's other tests beside it).
    assert!(patient().with_rate(0.0).is_err());
    assert!(patient().with_rate(f64::NAN).is_err());
}
