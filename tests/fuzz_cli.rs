//! A growing fuzz target for the command line itself: every scenario of `scenarios/`, its
//! numbers replaced by values at the edges (tiny and huge worlds, bodies, gains, counts),
//! run through `swarm run` with frames. Each case must end in exit 0 with a complete run, or
//! exit 2 with a one-line error, within a minute: never a panic, an abort or a hang.
//!
//! `SWARM_CLI_FUZZ_CASES` sets the number of cases (200 by default, which CI runs);
//! `SWARM_CLI_FUZZ_SEED` picks another sequence, so a long run on demand,
//! `SWARM_CLI_FUZZ_CASES=1000000 SWARM_CLI_FUZZ_SEED=7 cargo test --release fuzz_cli`,
//! explores new ground. A failing case prints its seed, its index and the mutated text.

use std::fs;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::util::{TempDir, root};

/// Values that have broken simulators: zero, signs, the edges of f64, and sizes that make
/// drawing or gridding expensive.
const EDGES: &[&str] = &[
    "0",
    "0.0",
    "-0.0",
    "-1.0",
    "1e-9",
    "1e-300",
    "5e-324",
    "0.001",
    "50.0",
    "1e6",
    "1e15",
    "1e300",
    "-1e300",
    "1.7976931348623157e308",
    "3",
    "100000",
    "4294967296",
];

/// Structural pieces spliced in now and then, so that errors are exercised too.
const PIECES: &[&str] = &[
    "(",
    ")",
    ",",
    "count: 3",
    "render: (width: 8192, height: 1)",
    "boundary: Open",
    "mutual: (method: Grid, cell: 1e-6)",
    "carries: (field: Gaussian(sigma: 1e-9))",
    "noise: (sensor: 1e300, motor: 1e300)",
];

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Byte ranges of the numeric literals in `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut k = 0;
    while k < b.len() {
        let starts = b[k].is_ascii_digit()
            && (k == 0 || !(b[k - 1].is_ascii_alphanumeric() || b[k - 1] == b'_'));
        if starts {
            let start = if k > 0 && b[k - 1] == b'-' { k - 1 } else { k };
            let mut end = k;
            while end < b.len() && (b[end].is_ascii_alphanumeric() || b"._+-".contains(&b[end])) {
                end += 1;
            }
            out.push((start, end));
            k = end;
        } else {
            k += 1;
        }
    }
    out
}

/// A seed scenario with its groups cut to a few thousand vehicles, so that a case is quick.
fn capped(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find("count: ") {
        out.push_str(&rest[..at + 7]);
        rest = &rest[at + 7..];
        let digits = rest
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(rest.len());
        let n: u64 = rest[..digits].parse().unwrap_or(1);
        out.push_str(&n.min(2000).to_string());
        rest = &rest[digits..];
    }
    out.push_str(rest);
    out
}

fn mutate(rng: &mut Rng, seed: &str) -> String {
    let mut text = seed.to_string();
    for _ in 0..1 + rng.below(3) {
        let spans = numbers(&text);
        if spans.is_empty() {
            break;
        }
        let (a, b) = spans[rng.below(spans.len())];
        text.replace_range(a..b, EDGES[rng.below(EDGES.len())]);
    }
    if rng.below(5) == 0 {
        let mut at = rng.below(text.len() + 1);
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        text.insert_str(at, PIECES[rng.below(PIECES.len())]);
    }
    text
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
fn mutated_scenarios_run_or_fail_cleanly_through_the_cli() {
    let cases = env_u64("SWARM_CLI_FUZZ_CASES", 200);
    let seed = env_u64("SWARM_CLI_FUZZ_SEED", 1);
    let mut seeds: Vec<(String, String)> = fs::read_dir(root().join("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, capped(&fs::read_to_string(&p).unwrap()))
        })
        .collect();
    seeds.sort();
    let dir = TempDir::new("fuzz-cli");
    let mut rng = Rng(seed);
    let (mut ran, mut refused) = (0u64, 0u64);
    for case in 0..cases {
        let (name, text) = &seeds[rng.below(seeds.len())];
        let mutated = mutate(&mut rng, text);
        let file = dir.write("case.ron", &mutated);
        let out_dir = dir.join("out");
        let _ = fs::remove_dir_all(&out_dir);
        let report = |why: &str| -> ! {
            panic!(
                "case {case} (SWARM_CLI_FUZZ_SEED={seed}), from {name}: {why}\n--- scenario ---\n{mutated}"
            )
        };
        let (code, stderr) = run_bounded(&file, &out_dir, Duration::from_secs(60))
            .unwrap_or_else(|| report("no exit within 60 s"));
        match code {
            Some(0) => {
                let manifest: serde_json::Value =
                    serde_json::from_slice(&fs::read(out_dir.join("run.json")).unwrap()).unwrap();
                if manifest["status"] != "complete" {
                    report(&format!("exit 0 but run.json says {}", manifest["status"]));
                }
                let frames = fs::read_dir(out_dir.join("frames")).map_or(0, |d| d.count());
                if frames != 5 {
                    report(&format!(
                        "exit 0 with {frames} entries in frames/, not 4 frames and frames.json"
                    ));
                }
                ran += 1;
            }
            Some(2) => {
                if !stderr.starts_with("error: ") || stderr.len() > 4096 {
                    report(&format!("exit 2 with the message {stderr:?}"));
                }
                refused += 1;
            }
            other => report(&format!("exit {other:?}: {stderr}")),
        }
    }
    eprintln!("{cases} mutated scenarios through `swarm run`: {ran} ran, {refused} refused");
    assert!(
        ran > 0 && refused > 0,
        "{ran} ran and {refused} refused: the mutations miss one side"
    );
}

/// Runs one case with frames, killing it after `limit`; the exit code and stderr, or `None`
/// on a timeout.
fn run_bounded(file: &Path, out_dir: &Path, limit: Duration) -> Option<(Option<i32>, String)> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(out_dir)
        .args([
            "--steps",
            "3",
            "--frame-every",
            "1",
            "--size",
            "96x64",
            "--threads",
            "1",
        ])
        .args(["--max-vehicles", "50000", "-q"])
        .arg("--frames")
        .arg(out_dir.join("frames"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        use std::io::Read;
        let mut text = String::new();
        let _ = pipe.read_to_string(&mut text);
        text
    });
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return Some((status.code(), reader.join().unwrap()));
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}
