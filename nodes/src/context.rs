//! The DDS participant every node of a process shares, on the domain and discovery range a
//! ROS 2 Jazzy user sets with the same environment variables.

use crate::Error;
use crate::security::SecuritySettings;
use std::net::{IpAddr, Ipv4Addr};

/// Where discovery reaches, as `ROS_AUTOMATIC_DISCOVERY_RANGE` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// This machine only, over loopback: mcaa's default, so that nothing leaves the machine
    /// unless asked.
    Localhost,
    /// Every network interface (ROS 2 Jazzy's own default, and RustDDS's: `SYSTEM_DEFAULT`);
    /// only when asked for.
    Subnet,
    /// No discovery at all, not even on this machine (`OFF` without static peers): the
    /// participant advertises no locator and announces itself nowhere.
    Off,
}

/// The domain and discovery range of this process, from `ROS_DOMAIN_ID` (default 0) and
/// `ROS_AUTOMATIC_DISCOVERY_RANGE` (default LOCALHOST), and its DDS security (`ROS_SECURITY_*`,
/// [`SecuritySettings`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DdsSettings {
    pub domain_id: u16,
    pub range: DiscoveryRange,
    /// `None`: unsecured.
    pub security: Option<SecuritySettings>,
}

impl DdsSettings {
    pub fn from_env() -> Result<DdsSettings, Error> {
        let settings = Self::from_values(
            std::env::var("ROS_DOMAIN_ID").ok().as_deref(),
            std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .ok()
                .as_deref(),
        )?
        .with_static_peers(std::env::var("ROS_STATIC_PEERS").ok().as_deref())?;
        Ok(DdsSettings {
            security: SecuritySettings::from_env()?,
            ..settings
        })
    }

    /// In the enclave a node's `--ros-args --enclave` names (no change when security is off,
    /// or when `ROS_SECURITY_ENCLAVE_OVERRIDE` names one).
    pub fn in_enclave(self, enclave: Option<&str>) -> Result<DdsSettings, Error> {
        Ok(match (self.security, enclave) {
            (Some(s), Some(e)) => DdsSettings {
                security: Some(s.in_enclave(e)?),
                ..self
            },
            (security, _) => DdsSettings { security, ..self },
        })
    }

    /// `ROS_STATIC_PEERS` (addresses separated by `;`) as Jazzy defines it: peers contacted
    /// whatever the range. RustDDS 0.15 has no unicast initial peers beyond this machine's own
    /// participants, so a peer on this machine (`127.0.0.1`, `localhost`, `::1`) is honoured:
    /// under `OFF` it makes discovery reach this machine, as `LOCALHOST` does. A peer on
    /// another host is refused with the reason, never silently ignored.
    pub fn with_static_peers(self, peers: Option<&str>) -> Result<DdsSettings, Error> {
        let peers: Vec<&str> = peers
            .unwrap_or("")
            .split(';')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .collect();
        if peers.is_empty() {
            return Ok(self);
        }
        let on_this_machine = |p: &str| {
            p.eq_ignore_ascii_case("localhost")
                || p.parse::<IpAddr>().is_ok_and(|a| a.is_loopback())
        };
        if let Some(far) = peers.iter().find(|p| !on_this_machine(p)) {
            return Err(Error::StaticPeer(far.to_string()));
        }
        Ok(match self.range {
            DiscoveryRange::Off => DdsSettings {
                range: DiscoveryRange::Localhost,
                ..self
            },
            _ => self,
        })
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
            Some("OFF") => DiscoveryRange::Off,
            Some(_) => return Err(Error::Range(range.unwrap().to_string())),
        };
        Ok(DdsSettings {
            domain_id,
            range,
            security: None,
        })
    }

    /// A ros2-client context on a participant bound as these settings say: on localhost, to
    /// 127.0.0.1 only (no multicast on any other interface).
    pub fn context(&self) -> Result<ros2_client::Context, Error> {
        announce_type_hashes();
        let mut builder = rustdds::DomainParticipantBuilder::new(self.domain_id);
        match self.range {
            DiscoveryRange::Localhost => {
                builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
            }
            DiscoveryRange::Off => {
                builder = builder
                    .with_only_networks(std::iter::empty::<IpAddr>())
                    .same_host_loopback(false);
            }
            DiscoveryRange::Subnet => {}
        }
        if let Some(security) = &self.security
            && let Some(dir) = security.resolve()?
        {
            builder = crate::security::secure(builder, &dir)?;
            tracing::info!(
                "DDS security on: enclave {} ({})",
                security.enclave,
                dir.display()
            );
        }
        let participant = builder.build().map_err(Error::Participant)?;
        ros2_client::Context::from_domain_participant(participant).map_err(Error::Context)
    }
}

/// The USER_DATA a ROS 2 endpoint of a type announces (REP-2011, as rmw_dds_common encodes it):
/// `typehash=RIHS01_<hex>;`.
pub fn type_hash_user_data(hash: &str) -> Vec<u8> {
    format!("typehash={hash};").into_bytes()
}

/// Every reader and writer of a message type this crate knows announces its Jazzy type hash in
/// its USER_DATA, so that `ros2 topic info -v` shows it (RustDDS's `set_type_user_data`, a
/// patch of the vendored copy). Once per process, before any endpoint.
fn announce_type_hashes() {
    static DONE: std::sync::Once = std::sync::Once::new();
    DONE.call_once(|| {
        for (dds_name, hash) in msgs::type_hash::dds_type_hashes() {
            rustdds::set_type_user_data(&dds_name, type_hash_user_data(&hash));
        }
    });
}
