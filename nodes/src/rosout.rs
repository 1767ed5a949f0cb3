//! `/rosout`: what the nodes log (through `tracing`) also goes out as `rcl_interfaces/msg/Log`,
//! under the logger name rcl gives a node (`rover_3.mcaa_agent` for `/rover_3/mcaa_agent`).
//!
//! One `tracing` layer serves every node of the process: a node registers its rosout handle
//! when it is made ([`register`]), and an event goes to the node it names (its `agent` field,
//! as the team host logs), else to the first node registered. Events of the DDS crates
//! themselves are not forwarded (ros2-client logs each rosout sample it sends).

use ros2_client::log::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};
use std::sync::{Mutex, OnceLock};
use tracing::field::{Field, Visit};
use tracing_subscriber::layer::{Context, Layer};

struct Sink {
    /// The agent id the node serves (`agent` field of an event), if any.
    agent: Option<String>,
    logger: String,
    handle: NodeLoggingHandle,
}

fn sinks() -> &'static Mutex<Vec<Sink>> {
    static SINKS: OnceLock<Mutex<Vec<Sink>>> = OnceLock::new();
    SINKS.get_or_init(|| Mutex::new(Vec::new()))
}

/// rcl's logger name of the node `/ns/a/name`: `ns.a.name`.
pub fn logger_name(fully_qualified: &str) -> String {
    fully_qualified.trim_start_matches('/').replace('/', ".")
}

/// Sends this process's logs to `node`'s `/rosout` from now on (and those naming `agent` to
/// it first). A node with rosout off sends nothing.
pub fn register(node: &ros2_client::Node, agent: Option<&str>) {
    sinks()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(Sink {
            agent: agent.map(str::to_string),
            logger: logger_name(&node.fully_qualified_name()),
            handle: node.logging_handle(),
        });
}

/// Stops sending to the node `fully_qualified` (call before the node is dropped).
pub fn unregister(fully_qualified: &str) {
    let logger = logger_name(fully_qualified);
    sinks()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .retain(|k| k.logger != logger);
}

/// The `tracing` layer that forwards events to `/rosout`.
pub struct RosoutLayer;

#[derive(Default)]
struct Fields {
    message: String,
    rest: String,
    agent: Option<String>,
    /// A `log` crate record's own target (`tracing-log` puts it in this field).
    log_target: Option<String>,
}

impl Visit for Fields {
    fn record_str(&mut self, field: &Field, value: &str) {
        match field.name() {
            "agent" => self.agent = Some(value.to_string()),
            "log.target" => {
                self.log_target = Some(value.to_string());
                return;
            }
            name if name.starts_with("log.") => return,
            _ => {}
        }
        self.record_debug(field, &value);
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        match field.name() {
            "message" => self.message = format!("{value:?}"),
            name if name.starts_with("log.") => {}
            name => {
                if name == "agent" && self.agent.is_none() {
                    self.agent = Some(format!("{value:?}").trim_matches('"').to_string());
                }
                self.rest.push_str(&format!(" {name}={value:?}"));
            }
        }
    }
}

impl<S: tracing::Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, event: &tracing::Event<'_>, _ctx: Context<'_, S>) {
        let meta = event.metadata();
        let target = meta.target();
        if target.starts_with("ros2_client") || target.starts_with("rustdds") {
            return;
        }
        let mut f = Fields::default();
        event.record(&mut f);
        if f.log_target
            .as_deref()
            .is_some_and(|t| t.starts_with("ros2_client") || t.starts_with("rustdds"))
        {
            return;
        }
        let sinks = sinks().lock().unwrap_or_else(|e| e.into_inner());
        if sinks.is_empty() {
            return;
        }
        let sink = f
            .agent
            .as_deref()
            .and_then(|a| sinks.iter().find(|s| s.agent.as_deref() == Some(a)))
            .unwrap_or(&sinks[0]);
        let level = match *meta.level() {
            tracing::Level::ERROR => LogLevel::Error,
            tracing::Level::WARN => LogLevel::Warn,
            tracing::Level::INFO => LogLevel::Info,
            _ => LogLevel::Debug,
        };
        sink.handle.rosout_raw(
            ros2_client::builtin_interfaces::Time::now(),
            level,
            &sink.logger,
            &format!("{}{}", f.message, f.rest),
            meta.file().unwrap_or(""),
            target,
            meta.line().unwrap_or(0),
        );
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn logger_names_are_rcls() {
        assert_eq!(
            super::logger_name("/rover_3/mcaa_agent"),
            "rover_3.mcaa_agent"
        );
        assert_eq!(super::logger_name("/mcaa_sim"), "mcaa_sim");
    }
}
