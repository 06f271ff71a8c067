//! `sonorient watch` without a daemon (issue 11, item 12: it exited 0 and printed nothing).

use crate::common;

#[test]
fn watch_with_a_timeout_and_no_daemon_says_so_and_fails() {
    let dir = common::scratch();
    let (config, root) = common::default_config_file(dir.path(), "watch-alone");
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
        let o = common::sonorient(&args);
        let err = common::stderr(&o);
        assert!(!o.status.success(), "{args:?}: exit 0");
        assert!(
            err.contains("nothing from a daemon") && err.contains(&root),
            "{err}"
        );
    }
}
