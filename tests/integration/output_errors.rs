//! Issue 11 item 3: output that cannot be written. A reader that went away (`| true`,
//! `| head`) ends the command quietly with status 0: the output was for that reader, and
//! it asked for no more (Rust ignores SIGPIPE, so the status is ours, not 141). A full
//! disk on stdout is an error message on stderr and status 1; a full stderr leaves
//! nowhere to say it, so the status alone (1) tells. Never a panic (101).

use crate::common;

use std::fs::File;
use std::process::{Output, Stdio};

use common::{bin, stderr};

/// A pipe whose reading end is already closed: every write gets EPIPE.
fn closed_pipe() -> Stdio {
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    Stdio::from(writer)
}

fn full() -> Stdio {
    Stdio::from(
        File::options()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full"),
    )
}

fn run(args: &[&str], stdout: Stdio, stderr: Stdio) -> Output {
    bin()
        .args(args)
        .stdout(stdout)
        .stderr(stderr)
        .output()
        .expect("the sonorient binary runs")
}

const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/default.toml");

#[test]
fn validate_into_a_closed_pipe_ends_quietly() {
    let o = run(
        &["validate", "--config", SHIPPED],
        closed_pipe(),
        Stdio::piped(),
    );
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(stderr(&o).is_empty(), "stderr: {}", stderr(&o));
}

#[test]
fn validate_into_a_full_disk_is_an_error_message() {
    let o = run(&["validate", "--config", SHIPPED], full(), Stdio::piped());
    assert_eq!(o.status.code(), Some(1), "stderr: {}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("writing to stdout") && e.contains("No space left"),
        "{e}"
    );
}

#[test]
fn an_error_into_a_full_stderr_is_no_panic() {
    let o = run(
        &["validate", "--config", "/nonexistent/sonorient.toml"],
        Stdio::null(),
        full(),
    );
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn an_error_into_a_closed_stderr_is_no_panic() {
    let o = run(
        &["validate", "--config", "/nonexistent/sonorient.toml"],
        Stdio::null(),
        closed_pipe(),
    );
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn replay_json_into_a_closed_pipe_and_a_full_disk() {
    let default = common::default_run();
    let (wav, gps, start) = (default.wav(), default.nmea(), default.start_utc.as_str());
    let args = [
        "replay",
        "--wav",
        wav.to_str().unwrap(),
        "--start",
        start,
        "--gps",
        gps.to_str().unwrap(),
        "--json",
    ];
    let o = run(&args, closed_pipe(), Stdio::piped());
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let o = run(&args, full(), full());
    assert_eq!(o.status.code(), Some(1));
    let o = run(&args, full(), Stdio::piped());
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("No space left"), "{}", stderr(&o));
}
