//! `sonorient watch` without a daemon (issue 11, item 12: it exited 0 and printed nothing).

use std::process::Command;

#[test]
fn watch_with_a_timeout_and_no_daemon_says_so_and_fails() {
    let dir = tempfile::tempdir().unwrap();
    let root = format!("sonorient-test-{}-watch-alone", std::process::id());
    let config = dir.path().join("c.toml");
    let text = sonorient::config::DEFAULT_CONFIG_TOML.replace(
        "service_root = \"sonorient\"",
        &format!("service_root = \"{root}\""),
    );
    assert_ne!(text, sonorient::config::DEFAULT_CONFIG_TOML);
    std::fs::write(&config, text).unwrap();
    for json in [false, true] {
        let mut args = vec![
            "watch",
            "--config",
            config.to_str().unwrap(),
            "--timeout",
            "1",
        ];
        if json {
            args.push("--json");
        }
        let o = Command::new(env!("CARGO_BIN_EXE_sonorient"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}: exit 0");
        assert!(
            err.contains("nothing from a daemon") && err.contains(&root),
            "{err}"
        );
    }
}
