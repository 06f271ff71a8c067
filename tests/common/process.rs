//! The `sonorient` binary and child processes that never outlive a test.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A command for the binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sonorient"))
}

/// Runs the binary with `args` to its end.
pub fn sonorient(args: &[&str]) -> Output {
    bin()
        .args(args)
        .output()
        .expect("the sonorient binary runs")
}

/// `sonorient replay` of a simulated run's directory (its frames.wav and track.nmea from
/// `start`, RFC 3339), with `extra` arguments (`--json`, `--report DIR`, ...).
pub fn replay_run(run: &Path, start: &str, extra: &[&str]) -> Output {
    let (wav, gps) = (run.join("frames.wav"), run.join("track.nmea"));
    let mut args = vec![
        "replay",
        "--wav",
        wav.to_str().expect("a UTF-8 path"),
        "--start",
        start,
        "--gps",
        gps.to_str().expect("a UTF-8 path"),
    ];
    args.extend_from_slice(extra);
    sonorient(&args)
}

/// A command's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A child process, killed and reaped when dropped, so that a failing test leaves
/// nothing running; optionally with its stderr in a log file.
pub struct ChildGuard {
    child: Option<Child>,
    log: Option<PathBuf>,
}

impl ChildGuard {
    /// Spawns `command` as it is set up.
    pub fn spawn(command: &mut Command) -> ChildGuard {
        let child = command.spawn().expect("the child process starts");
        ChildGuard {
            child: Some(child),
            log: None,
        }
    }

    /// `sonorient --log info ARGS`, stdout discarded, stderr in `dir/{name}-{n}.log`.
    pub fn spawn_logged(dir: &Path, name: &str, args: &[&str]) -> ChildGuard {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let log = dir.join(format!("{name}-{n}.log"));
        let file = std::fs::File::create(&log).expect("the log file is created");
        let child = bin()
            .args(["--log", "info"])
            .args(args)
            .stdout(Stdio::null())
            .stderr(file)
            .spawn()
            .expect("the sonorient binary runs");
        ChildGuard {
            child: Some(child),
            log: Some(log),
        }
    }

    fn child(&mut self) -> &mut Child {
        self.child.as_mut().expect("the child is still held")
    }

    pub fn id(&self) -> u32 {
        self.child.as_ref().expect("the child is still held").id()
    }

    /// The log so far (empty for a child without one).
    pub fn log(&self) -> String {
        self.log
            .as_ref()
            .and_then(|p| std::fs::read_to_string(p).ok())
            .unwrap_or_default()
    }

    /// Waits for `event="{event}"` in the log, at most 30 s.
    pub fn wait_for_event(&self, event: &str) {
        let needle = format!("event=\"{event}\"");
        let start = Instant::now();
        while !self.log().contains(&needle) {
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "no {needle} in 30 s: {}",
                self.log()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Sends `signal` (as `kill` spells it: "-TERM", "-KILL").
    pub fn signal(&self, signal: &str) {
        let ok = Command::new("kill")
            .args([signal, &self.id().to_string()])
            .status()
            .expect("kill runs");
        assert!(ok.success(), "kill {signal} failed");
    }

    /// The exit status, or None when the child runs on after `timeout`.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Some(status) = self.child().try_wait().expect("the child can be waited on") {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    }

    /// Whether the child has exited, without waiting.
    pub fn try_wait(&mut self) -> Option<ExitStatus> {
        self.child().try_wait().expect("the child can be waited on")
    }

    /// SIGTERM, then the exit status, which must come within `limit`.
    pub fn terminate(&mut self, limit: Duration) -> ExitStatus {
        self.signal("-TERM");
        match self.wait_timeout(limit) {
            Some(status) => status,
            None => panic!("no exit {limit:?} after SIGTERM: {}", self.log()),
        }
    }

    /// SIGKILL and reap (what a crash looks like to the others).
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Waits for the exit, at most `limit`; the status and the piped stdout and stderr.
    pub fn finish(mut self, limit: Duration) -> (ExitStatus, String, String) {
        let status = match self.wait_timeout(limit) {
            Some(status) => status,
            None => panic!("the child ran longer than {limit:?}"),
        };
        let (mut out, mut err) = (String::new(), String::new());
        if let Some(mut o) = self.child().stdout.take() {
            o.read_to_string(&mut out).expect("stdout is text");
        }
        if let Some(mut e) = self.child().stderr.take() {
            e.read_to_string(&mut err).expect("stderr is text");
        }
        (status, out, err)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        self.kill();
    }
}

/// The Python of the venv .ci/run sets up (SONORIENT_TEST_PYTHON, default `.venv/bin/python`
/// in the crate) with the iceoryx2 bindings importable, or a failure saying how to make
/// it: a missing Python fails the test, never skips it.
pub fn checked_python() -> PathBuf {
    let python = std::env::var_os("SONORIENT_TEST_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    let setup = "run the venv setup of .ci/run (python3 -m venv .venv && \
                 .venv/bin/pip install -r deploy/python/requirements.txt) or point \
                 SONORIENT_TEST_PYTHON at a python with iceoryx2==0.10.0";
    assert!(
        python.exists(),
        "{} does not exist: {setup}",
        python.display()
    );
    let o = Command::new(&python)
        .args(["-c", "import iceoryx2"])
        .output()
        .unwrap_or_else(|e| panic!("{} does not run ({e}): {setup}", python.display()));
    assert!(
        o.status.success(),
        "{} cannot import iceoryx2 ({}): {setup}",
        python.display(),
        String::from_utf8_lossy(&o.stderr).trim()
    );
    python
}
