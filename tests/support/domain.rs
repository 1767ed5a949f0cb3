//! DDS domains for tests, leased: [`lease`] takes an exclusive `flock` on
//! `/tmp/mcaa-test-domain-<id>.lock` for a free id in [`FIRST`]..=[`LAST`] and holds it while the
//! [`Domain`] lives, so no two tests of one run, and no two runs (`cargo test` twice, worktrees)
//! on the host, ever share a domain. The kernel drops the lock when the process dies, however
//! it dies. One file, included by both test binaries (`tests/cli`, `nodes/tests/it`).

#![allow(dead_code)] // each test binary uses its own subset

use std::fs::{File, OpenOptions};
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};

/// The range leased (valid ROS domains are 0..=232; the low ones are left to people).
pub const FIRST: u16 = 100;
pub const LAST: u16 = 230;

/// A leased domain: its id is this test's alone until it is dropped.
#[derive(Debug)]
pub struct Domain {
    id: u16,
    _lock: File,
}

impl Domain {
    pub fn id(&self) -> u16 {
        self.id
    }

    /// As `ROS_DOMAIN_ID` wants it.
    pub fn env(&self) -> String {
        self.id.to_string()
    }

    /// A ros2-client context on this domain, on loopback only.
    pub fn context(&self) -> ros2_client::Context {
        nodes::DdsSettings {
            domain_id: self.id,
            range: nodes::DiscoveryRange::Localhost,
            security: None,
        }
        .context()
        .unwrap()
    }
}

/// The lock of `id`, if no one (this process included) holds it.
pub fn try_lock(id: u16) -> Option<File> {
    let path = std::env::temp_dir().join(format!("mcaa-test-domain-{id}.lock"));
    let f = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .unwrap_or_else(|e| panic!("cannot open {}: {e}", path.display()));
    // SAFETY: flock on a descriptor this function owns. The lock belongs to this open file
    // description: a second open of the same file, even in this process, does not get it.
    let r = unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    (r == 0).then_some(f)
}

/// A free domain, waited for (up to 5 minutes) when every one is leased.
pub fn lease() -> Domain {
    let n = LAST - FIRST + 1;
    // Start where this process's id points, so concurrent runs rarely try the same ids first.
    let start = (std::process::id() % n as u32) as u16;
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        for k in 0..n {
            let id = FIRST + (start + k) % n;
            if let Some(lock) = try_lock(id) {
                return Domain { id, _lock: lock };
            }
        }
        assert!(
            Instant::now() < deadline,
            "no free DDS test domain in {FIRST}..={LAST}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}
