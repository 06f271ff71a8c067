//! The integration tests, one binary: each module spawns the real `sonorient` binary,
//! real iceoryx2 services, gpsd, Chromium or Python as its tests need.
//!
//! One binary rather than one per file: cargo runs test binaries one after another, so a
//! file with one long test held one of CI's two cores idle for its whole length, and each
//! binary was linked on its own. Here every test shares the harness's thread pool.
//! Four files stay apart in `tests/`: `allocation.rs` and `fuzz_readers.rs` each install
//! a counting global allocator for the whole process; `bench_cli.rs` measures the peak
//! resident size of `bench` runs, and `traffic_live.rs` plays a 600 s scene at 20x to a
//! daemon that must keep up: in here, beside the other files' heavy tests, the peak moved
//! by 1.6 MiB and the daemon fell behind and missed a ship (CI, 2 cores).
//!
//! `cargo test --test integration gps_forward::` runs one file's tests (a substring
//! filter: `cli::` also takes `report_cli::`).

#[path = "../common/mod.rs"]
mod common;

mod ais_pyais;
mod browser_harness;
mod cli;
mod coverage_over_run;
mod daemon_hostile;
mod estimate_warnings;
mod evaluate_cli;
mod gps_forward;
mod interface_doc;
mod lag_elevation;
mod live_daemon;
mod live_e2e;
mod live_player;
mod next_leg;
mod output_errors;
mod python_client;
mod record_replay;
mod replay_fix_gate;
mod report_cli;
mod robust_samples;
mod traffic;
mod watch_cli;
mod web_page;
mod wire_header;
