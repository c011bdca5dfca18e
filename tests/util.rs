//! Helpers: loading scenarios, temporary directories and running the `swarm` binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scenario file of the repository.
pub fn scenario(name: &str) -> PathBuf {
    root().join("scenarios").join(name)
}

/// Parses and validates scenario `text` as if read from a file `name`, panicking on error.
pub fn scenario_from_text(name: &str, text: &str) -> swarm_scenario::Scenario {
    let path = Path::new(name);
    let raw = swarm_scenario::parse_scenario(path, text.as_bytes()).unwrap();
    swarm_scenario::validate(path, raw, swarm_scenario::Limits::default()).unwrap()
}

/// Parses and validates `scenarios/<name>.ron`, panicking on error.
pub fn load_scenario(name: &str) -> swarm_scenario::Scenario {
    let path = scenario(&format!("{name}.ron"));
    scenario_from_text(
        path.to_str().unwrap(),
        &std::fs::read_to_string(&path).unwrap(),
    )
}

/// A fresh temporary directory, removed when dropped.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("swarm-test-{}-{tag}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    pub fn join(&self, p: &str) -> PathBuf {
        self.0.join(p)
    }

    /// Writes `text` to a file in the directory and returns its path.
    pub fn write(&self, name: &str, text: impl AsRef<[u8]>) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `swarm` with `args` and returns its output.
pub fn swarm<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(args)
        .output()
        .expect("cannot start swarm")
}

/// Runs `swarm` and asserts it succeeded.
pub fn swarm_ok<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let out = swarm(args);
    assert!(
        out.status.success(),
        "swarm failed with {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Starts `swarm` with `args` in the background, stdout discarded and stderr piped.
pub fn spawn<I, S>(args: I) -> std::process::Child
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("cannot start swarm")
}

/// Polls `ok` until it holds, failing after two minutes with `what`.
pub fn wait_until(what: &str, mut ok: impl FnMut() -> bool) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !ok() {
        assert!(
            std::time::Instant::now() < deadline,
            "timed out waiting for {what}"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Sends `signal` (as `kill` spells it, e.g. `-TERM`) to `child`.
pub fn kill(child: &std::process::Child, signal: &str) {
    let ok = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {signal} failed");
}

/// Stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// One trajectory row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub step: u64,
    pub id: u64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// Reads a trajectory CSV with the header `step,id,x,y,theta`.
pub fn read_trajectory(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("step,id,x,y,theta"),
        "header of {}",
        path.display()
    );
    lines
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), 5, "row {line:?}");
            Row {
                step: f[0].parse().unwrap(),
                id: f[1].parse().unwrap(),
                x: f[2].parse().unwrap(),
                y: f[3].parse().unwrap(),
                theta: f[4].parse().unwrap(),
            }
        })
        .collect()
}
