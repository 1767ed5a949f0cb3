//! DDS Security as SROS2 sets it up: the environment variables rcl reads, the enclave a process
//! runs in, and the keystore that holds every enclave's credentials.
//!
//! - `ROS_SECURITY_ENABLE=true` turns security on (any other value, or none, leaves it off);
//! - `ROS_SECURITY_STRATEGY=Enforce` refuses to start without the enclave's files; anything
//!   else is `Permissive`: without them the process runs unsecured, with a warning;
//! - `ROS_SECURITY_KEYSTORE` is the keystore's folder;
//! - the enclave is `ROS_SECURITY_ENCLAVE_OVERRIDE`, else `--ros-args --enclave NAME` where a
//!   node takes ROS arguments, else `/`; its files are in `<keystore>/enclaves/<enclave>`.
//!
//! The enclave's six files are rmw's names: `identity_ca.cert.pem`, `cert.pem`, `key.pem`,
//! `permissions_ca.cert.pem`, `governance.p7s` and `permissions.p7s`.
//! [`create_keystore`] and [`create_enclave`] write them as `ros2 security create_keystore`
//! and `create_enclave` lay them out.

use crate::Error;
use std::path::{Path, PathBuf};

/// What a process does when its enclave's files are missing (`ROS_SECURITY_STRATEGY`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// Refuse to start.
    Enforce,
    /// Run unsecured, with a warning (rcl's default).
    Permissive,
}

/// The security a process asked for: its keystore, enclave and strategy.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SecuritySettings {
    pub keystore: PathBuf,
    /// Absolute, as a ROS name: `/`, `/fleet`, `/robots/rover0`.
    pub enclave: String,
    pub strategy: Strategy,
    /// Set by `ROS_SECURITY_ENCLAVE_OVERRIDE`, which a node's `--enclave` does not replace.
    overridden: bool,
}

/// The enclave's files, as the participant reads them.
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

impl SecuritySettings {
    /// The settings from the four variables' values (`None`: unset); `None` when security is
    /// off.
    pub fn from_values(
        enable: Option<&str>,
        strategy: Option<&str>,
        keystore: Option<&str>,
        enclave_override: Option<&str>,
    ) -> Result<Option<SecuritySettings>, Error> {
        // rcl compares exactly: "true" turns it on, "True" does not.
        if enable != Some("true") {
            return Ok(None);
        }
        let strategy = match strategy {
            Some("Enforce") => Strategy::Enforce,
            _ => Strategy::Permissive,
        };
        let keystore = match keystore.filter(|k| !k.is_empty()) {
            Some(k) => PathBuf::from(k),
            None => {
                return Err(Error::Security(
                    "ROS_SECURITY_ENABLE=true needs ROS_SECURITY_KEYSTORE, the keystore's folder \
                     (make one with `mcaa keystore`)"
                        .into(),
                ));
            }
        };
        let overridden = enclave_override.is_some_and(|e| !e.is_empty());
        let enclave = enclave_override
            .filter(|e| !e.is_empty())
            .unwrap_or("/")
            .to_string();
        check_enclave_name(&enclave)?;
        Ok(Some(SecuritySettings {
            keystore,
            enclave,
            strategy,
            overridden,
        }))
    }

    /// From the environment (the variables above).
    pub fn from_env() -> Result<Option<SecuritySettings>, Error> {
        let var = |k: &str| std::env::var(k).ok();
        Self::from_values(
            var("ROS_SECURITY_ENABLE").as_deref(),
            var("ROS_SECURITY_STRATEGY").as_deref(),
            var("ROS_SECURITY_KEYSTORE").as_deref(),
            var("ROS_SECURITY_ENCLAVE_OVERRIDE").as_deref(),
        )
    }

    /// The enclave a node's `--enclave` names, unless `ROS_SECURITY_ENCLAVE_OVERRIDE` set one.
    pub fn in_enclave(mut self, enclave: &str) -> Result<SecuritySettings, Error> {
        check_enclave_name(enclave)?;
        if !self.overridden {
            self.enclave = enclave.to_string();
        }
        Ok(self)
    }

    /// `<keystore>/enclaves/<enclave>`.
    pub fn enclave_dir(&self) -> PathBuf {
        enclave_dir(&self.keystore, &self.enclave)
    }

    /// The enclave's folder when its files are all there; `None` (run unsecured) when they are
    /// not and the strategy is permissive. Enforce refuses, naming what is missing.
    pub fn resolve(&self) -> Result<Option<PathBuf>, Error> {
        let dir = self.enclave_dir();
        let missing: Vec<&str> = ENCLAVE_FILES
            .iter()
            .copied()
            .filter(|f| !dir.join(f).is_file())
            .collect();
        if missing.is_empty() {
            return Ok(Some(dir));
        }
        let what = format!(
            "enclave {:?}: {} lacks {}",
            self.enclave,
            dir.display(),
            missing.join(", ")
        );
        let hint = if self.enclave == "/" {
            "name this process's enclave with ROS_SECURITY_ENCLAVE_OVERRIDE (or --enclave)".into()
        } else {
            format!(
                "make the enclave with `mcaa keystore {} --enclave {}`",
                self.keystore.display(),
                self.enclave
            )
        };
        match self.strategy {
            Strategy::Enforce => Err(Error::Security(format!(
                "{what} (ROS_SECURITY_STRATEGY=Enforce; {hint})"
            ))),
            Strategy::Permissive => {
                tracing::warn!(
                    "{what}: running without DDS security (ROS_SECURITY_STRATEGY is not Enforce)"
                );
                Ok(None)
            }
        }
    }
}

fn check_enclave_name(enclave: &str) -> Result<(), Error> {
    let ok = enclave.starts_with('/')
        && enclave
            .split('/')
            .skip(1)
            .all(|part| part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
        && (enclave == "/" || !enclave.ends_with('/'))
        && !enclave.contains("//");
    if ok {
        Ok(())
    } else {
        Err(Error::Security(format!(
            "enclave {enclave:?}: expected an absolute ROS name such as /fleet or /robots/rover0"
        )))
    }
}

/// `<keystore>/enclaves/<enclave>` (the enclave `/` is the `enclaves` folder itself).
pub fn enclave_dir(keystore: &Path, enclave: &str) -> PathBuf {
    let mut dir = keystore.join("enclaves");
    for part in enclave.split('/').filter(|p| !p.is_empty()) {
        dir.push(part);
    }
    dir
}

#[cfg(feature = "security")]
mod keystore;
#[cfg(feature = "security")]
pub use keystore::{create_enclave, create_keystore};

/// The participant builder with the enclave's plugins on (built-in authentication, access
/// control and cryptography).
#[cfg(feature = "security")]
pub(crate) fn secure(
    builder: rustdds::DomainParticipantBuilder,
    enclave_dir: &Path,
) -> Result<rustdds::DomainParticipantBuilder, Error> {
    // rmw's key.pem is not encrypted, so no password.
    Ok(builder.builtin_security(
        rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
            enclave_dir,
            String::new(),
        ),
    ))
}

/// Without the `security` feature an enclave cannot be used: refused, never ignored.
#[cfg(not(feature = "security"))]
pub(crate) fn secure(
    _builder: rustdds::DomainParticipantBuilder,
    enclave_dir: &Path,
) -> Result<rustdds::DomainParticipantBuilder, Error> {
    Err(Error::Security(format!(
        "enclave {}: this build has no DDS security (build with the `security` feature)",
        enclave_dir.display()
    )))
}
