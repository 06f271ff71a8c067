//! The daemon against hostile starts (issue 11): a SIGTERM at any moment of the start is a
//! clean stop, and a second daemon on one service root is refused.

use crate::common;

use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{bin, ChildGuard};

/// `sonorient run` on the shipped default config of the test's own, stderr in a file.
fn daemon_command(config: &std::path::Path, log: &std::path::Path) -> std::process::Command {
    let mut c = bin();
    c.args(["--log", "info", "run", "--config"])
        .arg(config)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).expect("the log file"));
    c
}

/// Issue 11 item 4: SIGTERM 0, 5, 20 and 50 ms after the spawn. Before the fix the
/// handlers came after the journal and iceoryx2 were opened and SIGTERM within ~20 ms
/// killed the daemon (rc 143). Now `main` catches the stop signals right after parsing
/// the command line, and a caught SIGTERM is kept and taken once the daemon is up.
///
/// What no code of ours can cover is the time before `main` (the loader, and on a loaded
/// machine the wait for a core): in CI (2 cores, the other test of this file starting a
/// daemon beside it) a 5 ms case once died by SIGTERM. So the test reads the process's
/// caught-signal mask (`SigCgt` in /proc) just before it sends: a SIGTERM sent while it
/// was caught must end in exit 0 and "stopped by SIGTERM" in every round; one sent
/// before it was caught may kill the process in the 0 and 5 ms rounds (reported), never
/// in the 20 and 50 ms ones (the handlers must be up by then: the old order failed here).
#[test]
fn sigterm_at_any_moment_of_the_start_is_a_clean_stop() {
    use std::os::unix::process::ExitStatusExt;
    let dir = common::scratch();
    let (config, _root) = common::default_config_file(dir.path(), "early-term");
    // The binary in the page cache first: a cold first start is the loader's time, not ours.
    let warm = common::sonorient(&["--version"]);
    assert!(
        warm.status.success(),
        "sonorient --version: {:?}",
        warm.status
    );
    let mut before_the_handlers = 0;
    for (round, delay_ms) in [5u64, 20, 50, 0, 5, 20, 50].into_iter().enumerate() {
        let log = dir.path().join(format!("daemon-{round}.log"));
        let spawned = Instant::now();
        let mut daemon = ChildGuard::spawn(&mut daemon_command(&config, &log));
        std::thread::sleep(Duration::from_millis(delay_ms));
        let caught = sigterm_caught(daemon.id());
        daemon.signal("-TERM");
        let status = daemon
            .wait_timeout(Duration::from_secs(20))
            .unwrap_or_else(|| panic!("{delay_ms} ms: no exit 20 s after SIGTERM"));
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let sent_after = spawned.elapsed();
        if !caught {
            assert!(
                delay_ms <= 5,
                "{delay_ms} ms: SIGTERM not yet caught {sent_after:?} after the spawn"
            );
            if status.signal() == Some(15) {
                eprintln!(
                    "{delay_ms} ms: SIGTERM reached the process before main ({sent_after:?})"
                );
                before_the_handlers += 1;
                continue;
            }
        }
        assert!(
            status.success(),
            "SIGTERM {delay_ms} ms after the spawn (caught: {caught}): {status:?}\n{text}"
        );
        assert!(text.contains("stopped by SIGTERM"), "{delay_ms} ms: {text}");
    }
    eprintln!("{before_the_handlers} of 7 rounds sent SIGTERM before main");
}

/// Whether the process `pid` catches SIGTERM now: bit 15 of `SigCgt` in its
/// /proc status (a hexadecimal mask, signal n at bit n - 1).
fn sigterm_caught(pid: u32) -> bool {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("/proc status");
    let mask = status
        .lines()
        .find_map(|line| line.strip_prefix("SigCgt:"))
        .expect("SigCgt in /proc status");
    let mask = u64::from_str_radix(mask.trim(), 16).expect("SigCgt is hexadecimal");
    mask & (1 << (15 - 1)) != 0
}

/// Issue 11 item 12: a second daemon on the same service root with a state dir of its
/// own is refused at start, naming the root (before, both ran and both published); the
/// first runs on and stops cleanly.
#[test]
fn a_second_daemon_on_one_service_root_is_refused() {
    let dir = common::scratch();
    let (config, root) = common::default_config_file(dir.path(), "two-daemons");
    let text = std::fs::read_to_string(&config).unwrap();
    let other_state = dir.path().join("other-state");
    let second_config = dir.path().join("second.toml");
    std::fs::write(
        &second_config,
        text.replace(
            &format!("state_dir = \"{}\"", dir.path().join("state").display()),
            &format!("state_dir = \"{}\"", other_state.display()),
        ),
    )
    .unwrap();
    assert_ne!(std::fs::read_to_string(&second_config).unwrap(), text);
    let first = ChildGuard::spawn_logged(
        dir.path(),
        "first",
        &["run", "--config", config.to_str().unwrap()],
    );
    first.wait_for_event("ingest_ready");
    let second = common::sonorient(&["run", "--config", second_config.to_str().unwrap()]);
    let err = common::stderr(&second);
    assert_eq!(second.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "service_root \"{root}\" is in use by another sonorient daemon"
        )),
        "{err}"
    );
    assert!(
        !other_state.join("pairs.journal").exists(),
        "the second opened its journal"
    );
    let mut first = first;
    let status = first.terminate(Duration::from_secs(20));
    assert!(status.success(), "{status:?}: {}", first.log());
}
