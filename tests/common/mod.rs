//! Helpers shared by the integration tests (`tests/integration/`, and `tests/allocation.rs`
//! with `mod common;`): the binary and its child processes, the default scenario's run
//! simulated once, scratch directories and configs of a test's own, synthetic acoustic
//! scenes, and the angle error.
//!
//! A binary may use only a part of these, hence the allowances.
#![allow(dead_code, unused_imports)]

pub mod browser;
pub mod default_run;
pub mod http;
pub mod live;
pub mod process;
pub mod scene;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use sonorient::config::Config;

pub use default_run::{default_run, DefaultRun};
pub use process::{bin, checked_python, replay_run, sonorient, stderr, ChildGuard};
pub use scene::{Noise, ToneField};

/// A directory of the test's own, removed when the returned value is dropped.
pub fn scratch() -> tempfile::TempDir {
    tempfile::tempdir().expect("a scratch directory")
}

/// An iceoryx2 service root no other test uses: tests of one binary run in parallel
/// threads (the counter) and binaries may run side by side (the process id).
pub fn service_root(tag: &str) -> String {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    format!(
        "sonorient-test-{tag}-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    )
}

/// `config` on a service root of its own (tagged `tag`) with its state under `dir`.
pub fn isolate(config: &mut Config, dir: &Path, tag: &str) {
    config.live.service_root = service_root(tag);
    config.live.state_dir = dir.join("state");
}

/// The small array of the player and recorder tests: 6 channels, subarray sensor 0 on
/// channel 1, 5 sensors, smoothing rank 2; the rest as the default config.
pub fn small_array(config: &mut Config) {
    config.array.channels = 6;
    config.array.first_channel = 1;
    config.array.sensors = 5;
    config.bearing.smoothing_subarrays = 2;
}

/// Validates `config` and writes it to `dir/config.toml`; the path.
pub fn write_config(dir: &Path, config: &Config) -> PathBuf {
    config.validate("test").expect("the test's config is valid");
    let path = dir.join("config.toml");
    std::fs::write(&path, toml::to_string(config).expect("a config serialises"))
        .expect("the config file is written");
    path
}

/// The shipped default config file as text, with the live services and state moved to a
/// root and directory of the test's own (the text itself, not a re-serialised `Config`,
/// so that the test runs exactly what a user gets).
pub fn default_config_file(dir: &Path, tag: &str) -> (PathBuf, String) {
    let root = service_root(tag);
    let text = sonorient::config::DEFAULT_CONFIG_TOML
        .replace(
            "service_root = \"sonorient\"",
            &format!("service_root = \"{root}\""),
        )
        .replace(
            "state_dir = \"/var/lib/sonorient\"",
            &format!("state_dir = \"{}\"", dir.join("state").display()),
        );
    assert!(
        text.contains(&root),
        "the default config names service_root"
    );
    let path = dir.join("sonorient.toml");
    std::fs::write(&path, text).expect("the config file is written");
    (path, root)
}

/// The magnitude of the difference of two angles in degrees, the short way round.
pub fn angle_error_deg(a: f64, b: f64) -> f64 {
    sonorient::base::angle::diff_deg(a, b).abs()
}

/// The iceoryx2 service `{root}/{leaf}`.
pub fn service_name(root: &str, leaf: &str) -> iceoryx2::prelude::ServiceName {
    iceoryx2::prelude::ServiceName::new(&format!("{root}/{leaf}")).expect("a valid service name")
}
