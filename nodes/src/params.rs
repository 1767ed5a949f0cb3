//! The six `rcl_interfaces` parameter services of a node, served from the node's own loop.
//!
//! ros2-client serves them from a spinner, one a node, and every spinner also reads `/clock` and
//! the graph topic: a team host of 20 agent nodes then had 20 more readers of every `/clock`
//! sample, and spent about a quarter of each lockstep step on them (measured with the lockstep
//! bench). An agent node needs neither sim time nor the graph, so it serves its parameters here,
//! when its loop asks, with the node's own store (its validator, `/parameter_events`).

use crate::topics;
use crate::{Declared, Error};
use ros2_client::parameters::{ParameterValue, raw};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Name, Node, Server, ServiceMapping, ServiceTypeName};

/// The servers, and what `describe_parameters` tells of each parameter.
pub struct ParameterServices {
    get: Server<GetParametersRequest, GetParametersResponse>,
    get_types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    declared: Vec<(String, String, bool)>,
}

fn server<Req, Resp>(node: &mut Node, leaf: &str, ty: &str) -> Result<Server<Req, Resp>, Error>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let name = format!("{}/{leaf}", node.fully_qualified_name());
    let n = Name::parse(&name).map_err(|source| Error::Name {
        name: name.clone(),
        source,
    })?;
    node.create_server::<Req, Resp>(
        ServiceMapping::Enhanced,
        &n,
        &ServiceTypeName::new("rcl_interfaces", ty),
        topics::qos(),
        topics::qos(),
    )
    .map_err(|source| Error::Endpoint {
        topic: name,
        what: "parameter service",
        source,
    })
}

impl ParameterServices {
    /// The six services of `node`, whose `declared` parameters are its store's (a name in
    /// `read_only` is described so).
    pub fn new(
        node: &mut Node,
        declared: &[Declared],
        read_only: &[&str],
    ) -> Result<ParameterServices, Error> {
        Ok(ParameterServices {
            get: server(node, "get_parameters", "GetParameters")?,
            get_types: server(node, "get_parameter_types", "GetParameterTypes")?,
            set: server(node, "set_parameters", "SetParameters")?,
            set_atomically: server(node, "set_parameters_atomically", "SetParametersAtomically")?,
            list: server(node, "list_parameters", "ListParameters")?,
            describe: server(node, "describe_parameters", "DescribeParameters")?,
            declared: declared
                .iter()
                .map(|d| {
                    (
                        d.name.to_string(),
                        d.description.to_string(),
                        read_only.contains(&d.name),
                    )
                })
                .collect(),
        })
    }

    /// Answers every request waiting, from `node`'s store.
    pub fn serve(&self, node: &Node) {
        let value = |name: &str| node.get_parameter(name).unwrap_or(ParameterValue::NotSet);
        for (id, req) in topics::requests(&self.get, "get_parameters") {
            let values = req
                .names
                .iter()
                .map(|n| raw::ParameterValue::from(value(n)))
                .collect();
            topics::respond(
                &self.get,
                "get_parameters",
                id,
                GetParametersResponse { values },
            );
        }
        for (id, req) in topics::requests(&self.get_types, "get_parameter_types") {
            let values = req
                .names
                .iter()
                .map(|n| ParameterValue::to_parameter_type_raw(&value(n)))
                .collect();
            let response = GetParameterTypesResponse { values };
            topics::respond(&self.get_types, "get_parameter_types", id, response);
        }
        for (id, req) in topics::requests(&self.set, "set_parameters") {
            let results = req
                .parameter
                .into_iter()
                .map(|p| raw::SetParametersResult::from(set(node, p)))
                .collect();
            let response = SetParametersResponse { results };
            topics::respond(&self.set, "set_parameters", id, response);
        }
        for (id, req) in topics::requests(&self.set_atomically, "set_parameters_atomically") {
            let result = raw::SetParametersResult::from(set_all(node, req.parameter));
            let response = SetParametersAtomicallyResponse { result };
            topics::respond(
                &self.set_atomically,
                "set_parameters_atomically",
                id,
                response,
            );
        }
        for (id, req) in topics::requests(&self.list, "list_parameters") {
            let result = list(&node.list_parameters(), &req.prefixes, req.depth);
            topics::respond(
                &self.list,
                "list_parameters",
                id,
                ListParametersResponse { result },
            );
        }
        for (id, req) in topics::requests(&self.describe, "describe_parameters") {
            let values = req
                .names
                .iter()
                .map(|n| self.descriptor(n, &value(n)))
                .collect();
            let response = DescribeParametersResponse { values };
            topics::respond(&self.describe, "describe_parameters", id, response);
        }
    }

    fn descriptor(&self, name: &str, value: &ParameterValue) -> raw::ParameterDescriptor {
        let (description, read_only) = self
            .declared
            .iter()
            .find(|(n, _, _)| n == name)
            .map_or(("unknown parameter".to_string(), true), |(_, d, r)| {
                (d.clone(), *r)
            });
        raw::ParameterDescriptor {
            name: name.to_string(),
            r#type: ParameterValue::to_parameter_type_raw(value),
            description,
            additional_constraints: String::new(),
            read_only,
            dynamic_typing: false,
            floating_point_range: Vec::new(),
            integer_range: Vec::new(),
        }
    }
}

/// One set, as the parameter store takes it (declared names only, the node's validator, an
/// integer for a double refused as rclcpp does).
fn set(node: &Node, p: raw::Parameter) -> Result<(), String> {
    let p = ros2_client::parameters::Parameter::from(p);
    if !node.has_parameter(&p.name) {
        return Err(format!("parameter {} is not declared", p.name));
    }
    node.set_parameter(&p.name, p.value)
}

/// All or nothing: each set in turn, and those already made undone when one is refused.
fn set_all(node: &Node, params: Vec<raw::Parameter>) -> Result<(), String> {
    let mut done: Vec<(String, ParameterValue)> = Vec::new();
    for p in params {
        let name = p.name.clone();
        let before = node.get_parameter(&name);
        if let Err(e) = set(node, p) {
            for (n, v) in done.into_iter().rev() {
                let _ = node.set_parameter(&n, v);
            }
            return Err(e);
        }
        done.push((name, before.unwrap_or(ParameterValue::NotSet)));
    }
    Ok(())
}

/// `list_parameters` as rclcpp answers it: with no prefixes, the names with fewer than `depth`
/// dots (0: any); else the names equal to a prefix or under `prefix.` within `depth` more
/// levels; and the namespaces of the names listed.
fn list(names: &[String], prefixes: &[String], depth: u64) -> ListParametersResult {
    let within = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
    let mut result = ListParametersResult {
        names: Vec::new(),
        prefixes: Vec::new(),
    };
    let mut names = names.to_vec();
    names.sort();
    for name in names {
        let all = prefixes.is_empty() && within(&name);
        let under = prefixes.iter().any(|prefix| {
            name == *prefix
                || name
                    .strip_prefix(prefix.as_str())
                    .and_then(|rest| rest.strip_prefix('.'))
                    .is_some_and(within)
        });
        if all || under {
            if let Some((namespace, _)) = name.rsplit_once('.')
                && !result.prefixes.iter().any(|p| p == namespace)
            {
                result.prefixes.push(namespace.to_string());
            }
            result.names.push(name);
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::list;

    #[test]
    fn lists_as_rclcpp_does() {
        let names: Vec<String> = ["idle_timeout", "a.b", "a.b.c", "bundle"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let all = list(&names, &[], 0);
        assert_eq!(all.names, ["a.b", "a.b.c", "bundle", "idle_timeout"]);
        assert_eq!(all.prefixes, ["a", "a.b"]);
        assert_eq!(list(&names, &[], 1).names, ["bundle", "idle_timeout"]);
        assert_eq!(list(&names, &["a".into()], 1).names, ["a.b"]);
        assert_eq!(list(&names, &["a".into()], 0).names, ["a.b", "a.b.c"]);
    }
}
