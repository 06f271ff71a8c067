//! One daemon per service root (issue 11 item 12): two daemons on one `service_root` with
//! different state dirs would both take the inputs and both publish. The daemon holds an
//! exclusive lock on a file named by the service root in a directory every local user
//! shares (`sonorient-service-locks` in the temporary directory, as iceoryx2 keeps its
//! own files under /tmp), refused at start as the journal lock is. The lock goes with the
//! process, so a killed daemon leaves none behind.

use std::fs::{File, OpenOptions};
use std::path::PathBuf;

/// The directory of the lock files.
pub fn lock_dir() -> PathBuf {
    std::env::temp_dir().join("sonorient-service-locks")
}

/// The lock file of `service_root` (a '/' or '%' in it written as %2F, %25).
pub fn lock_path(service_root: &str) -> PathBuf {
    let name = service_root.replace('%', "%25").replace('/', "%2F");
    lock_dir().join(format!("{name}.lock"))
}

#[derive(Debug, thiserror::Error)]
pub enum ServiceLockError {
    #[error(
        "service_root \"{root}\" is in use by another sonorient daemon ({} is locked: {reason}); \
         one daemon per live.service_root: stop the other or give this one its own root",
        path.display()
    )]
    InUse {
        root: String,
        path: PathBuf,
        reason: String,
    },
    #[error("{}: {action}: {source}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
}

/// The held lock; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct ServiceLock {
    _file: File,
}

/// Takes the lock of `service_root`, or says who holds it.
pub fn acquire(service_root: &str) -> Result<ServiceLock, ServiceLockError> {
    let dir = lock_dir();
    let path = lock_path(service_root);
    let io = |action: &'static str, path: &PathBuf| {
        let path = path.clone();
        move |source| ServiceLockError::Io {
            path,
            action,
            source,
        }
    };
    std::fs::create_dir_all(&dir).map_err(io("creating the lock directory", &dir))?;
    // Shared by every local user, as /tmp is (best effort: another user made it first).
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o1777));
    }
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(io("opening the service root's lock file", &path))?;
    if let Err(e) = file.try_lock() {
        return Err(ServiceLockError::InUse {
            root: service_root.to_string(),
            path,
            reason: e.to_string(),
        });
    }
    Ok(ServiceLock { _file: file })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_and_the_lock_freed_on_drop() {
        let root = format!("sonorient-lock-test/{}", std::process::id());
        let first = acquire(&root).unwrap();
        let err = acquire(&root).unwrap_err().to_string();
        assert!(
            err.contains(&root) && err.contains("another sonorient daemon"),
            "{err}"
        );
        drop(first);
        acquire(&root).unwrap();
        assert!(lock_path(&root)
            .ends_with(format!("sonorient-lock-test%2F{}.lock", std::process::id())));
    }
}
