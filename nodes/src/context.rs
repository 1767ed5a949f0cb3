//! The DDS participant every node of a process shares, on the domain and discovery range a
//! ROS 2 Jazzy user sets with the same environment variables.

use crate::Error;
use std::net::{IpAddr, Ipv4Addr};

/// Where discovery reaches, as `ROS_AUTOMATIC_DISCOVERY_RANGE` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// This machine only, over loopback: mcaa's default, so that nothing leaves the machine
    /// unless asked.
    Localhost,
    /// Every network interface (ROS 2 Jazzy's own default); only when asked for.
    Subnet,
}

/// The domain and discovery range of this process, from `ROS_DOMAIN_ID` (default 0) and
/// `ROS_AUTOMATIC_DISCOVERY_RANGE` (default LOCALHOST).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DdsSettings {
    pub domain_id: u16,
    pub range: DiscoveryRange,
}

impl DdsSettings {
    pub fn from_env() -> Result<DdsSettings, Error> {
        Self::from_values(
            std::env::var("ROS_DOMAIN_ID").ok().as_deref(),
            std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .ok()
                .as_deref(),
        )
    }

    /// The settings from the two variables' values (`None`: unset).
    pub fn from_values(domain: Option<&str>, range: Option<&str>) -> Result<DdsSettings, Error> {
        let domain_id = match domain.map(str::trim) {
            None | Some("") => 0,
            Some(v) => v
                .parse::<u16>()
                .ok()
                .filter(|&d| d <= 232)
                .ok_or_else(|| Error::DomainId(v.to_string()))?,
        };
        let range = match range.map(|r| r.trim().to_ascii_uppercase()).as_deref() {
            None | Some("") | Some("LOCALHOST") => DiscoveryRange::Localhost,
            Some("SUBNET") | Some("SYSTEM_DEFAULT") => DiscoveryRange::Subnet,
            Some(_) => return Err(Error::Range(range.unwrap().to_string())),
        };
        Ok(DdsSettings { domain_id, range })
    }

    /// A ros2-client context on a participant bound as these settings say: on localhost, to
    /// 127.0.0.1 only (no multicast on any other interface).
    pub fn context(&self) -> Result<ros2_client::Context, Error> {
        let mut builder = rustdds::DomainParticipantBuilder::new(self.domain_id);
        if self.range == DiscoveryRange::Localhost {
            builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let participant = builder.build().map_err(Error::Participant)?;
        ros2_client::Context::from_domain_participant(participant).map_err(Error::Context)
    }
}
