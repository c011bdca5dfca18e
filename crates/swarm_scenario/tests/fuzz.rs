//! Property tests that feed the scenario loader random and mutated RON.
//!
//! The seeds are every file in `scenarios/` and in `fuzz_corpus/`. Each case mutates one of
//! them (bit flips, inserted and deleted bytes, cut-offs, spliced numbers and brackets) and
//! checks that parsing and validation return `Ok` or an error with a message, never a panic;
//! scenarios that validate and are small are also stepped a few times. The number of cases is
//! `SWARM_FUZZ_CASES` (default 20,000 per property), so CI time stays bounded.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use swarm_core::Simulation;
use swarm_scenario::{Limits, Override, apply_overrides, parse_scenario, validate};

fn corpus() -> Vec<(PathBuf, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in [root.join("../../scenarios"), root.join("fuzz_corpus")] {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "ron"))
            .collect();
        entries.sort();
        for p in entries {
            let bytes = std::fs::read(&p).unwrap();
            files.push((p, bytes));
        }
    }
    assert!(
        files.len() >= 8,
        "the corpus has only {} files",
        files.len()
    );
    files
}

fn cases() -> u32 {
    std::env::var("SWARM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000)
}

fn config() -> Config {
    Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    }
}

/// Pieces worth splicing in: numbers at the edges of every type, and structure.
const SPLICES: &[&str] = &[
    "0",
    "-0",
    "-1",
    "-5",
    "1e400",
    "-1e400",
    "NaN",
    "inf",
    "-inf",
    "1e-320",
    "1e300",
    "18446744073709551616",
    "18446744073709551615",
    "99999999999",
    "4294967296",
    "0x10",
    "1_000",
    "\"",
    "\"2a\"",
    "\"\\u{0}\"",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "Some(",
    "None",
    "()",
    "count: 7",
    "pose: (x: 1.0, y: 1.0, theta: 0.0)",
    "((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((",
    "/*",
    "*/",
    "//",
    "\u{feff}",
    "\0",
    "r#\"",
    "'a'",
    "true",
    "Torus",
    "Reflect",
    "Open",
    "SeedJump",
    "Gaussian(sigma: 0.0)",
    "InverseSquare(core: -1.0)",
    "Power(core: 0.0, exponent: 2.0)",
    "Lamp(height: -1.0)",
    "Step(threshold: 1.0, height: 1e309)",
    "motor_limits: (min: 2.0, max: 1.0),",
    "integrator: Arc,",
    "turn: Atan,",
];

#[derive(Clone, Debug)]
enum Mutation {
    Flip { at: usize, bit: u8 },
    Insert { at: usize, byte: u8 },
    Splice { at: usize, piece: usize },
    Delete { at: usize, len: usize },
    Truncate { at: usize },
    Duplicate { at: usize, len: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Mutation::Insert { at, byte }),
        (any::<usize>(), 0..SPLICES.len()).prop_map(|(at, piece)| Mutation::Splice { at, piece }),
        (any::<usize>(), 1usize..40).prop_map(|(at, len)| Mutation::Delete { at, len }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        (any::<usize>(), 1usize..200).prop_map(|(at, len)| Mutation::Duplicate { at, len }),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let n = bytes.len().max(1);
    match *m {
        Mutation::Flip { at, bit } => {
            if !bytes.is_empty() {
                bytes[at % n] ^= 1 << bit;
            }
        }
        Mutation::Insert { at, byte } => bytes.insert(at % (bytes.len() + 1), byte),
        Mutation::Splice { at, piece } => {
            let at = at % (bytes.len() + 1);
            bytes.splice(at..at, SPLICES[piece].bytes());
        }
        Mutation::Delete { at, len } => {
            let at = at % n;
            let end = (at + len).min(bytes.len());
            bytes.drain(at.min(end)..end);
        }
        Mutation::Truncate { at } => bytes.truncate(at % n),
        Mutation::Duplicate { at, len } => {
            let at = at % n;
            let end = (at + len).min(bytes.len());
            let piece: Vec<u8> = bytes[at.min(end)..end].to_vec();
            let at = at.min(bytes.len());
            bytes.splice(at..at, piece);
        }
    }
}

/// Parses and validates `bytes`; small valid scenarios are also stepped. Returns whether the
/// input was accepted.
fn exercise(bytes: &[u8]) -> bool {
    let path = Path::new("fuzz.ron");
    let limits = Limits {
        max_vehicles: 1_000_000,
        available_memory: Some(1 << 30),
    };
    let raw = match parse_scenario(path, bytes) {
        Ok(raw) => raw,
        Err(e) => {
            let message = e.to_string();
            assert!(
                message.contains("fuzz.ron"),
                "an error without the file name: {message}"
            );
            return false;
        }
    };
    match validate(path, raw, limits) {
        Ok(scenario) => {
            if scenario.n_agents <= 2_000 {
                let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());
                sim.run(scenario.steps().min(3));
            }
            true
        }
        Err(e) => {
            // Every refusal says where and what.
            let message = e.to_string();
            assert!(
                message.contains("fuzz.ron"),
                "an error without the file name: {message}"
            );
            false
        }
    }
}

#[test]
fn mutated_scenarios_never_panic() {
    let corpus = corpus();
    let mut runner = TestRunner::new(config());
    let accepted = std::cell::Cell::new(0u32);
    let strategy = (0..corpus.len(), proptest::collection::vec(mutation(), 1..6));
    runner
        .run(&strategy, |(file, mutations)| {
            let mut bytes = corpus[file].1.clone();
            for m in &mutations {
                apply(&mut bytes, m);
            }
            if exercise(&bytes) {
                accepted.set(accepted.get() + 1);
            }
            Ok(())
        })
        .unwrap();
    // Some mutations leave a valid scenario, so the stepping half is exercised too.
    assert!(accepted.get() > 0, "no mutated scenario was valid");
    eprintln!(
        "{} mutated scenarios tried, {} valid",
        cases(),
        accepted.get()
    );
}

#[test]
fn the_unmutated_corpus_is_what_it_says() {
    // Files named `bad_*` are refused; every other seed is a valid scenario.
    for (path, bytes) in corpus() {
        let bad = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("bad_"));
        assert_eq!(exercise(&bytes), !bad, "{}", path.display());
    }
}

#[test]
fn random_bytes_and_token_soup_never_panic() {
    let mut runner = TestRunner::new(config());
    runner
        .run(&proptest::collection::vec(any::<u8>(), 0..300), |bytes| {
            exercise(&bytes);
            Ok(())
        })
        .unwrap();
    let soup = proptest::collection::vec(0..SPLICES.len(), 0..60);
    runner
        .run(&soup, |pieces| {
            let text: Vec<&str> = pieces.iter().map(|&k| SPLICES[k]).collect();
            exercise(text.join(" ").as_bytes());
            Ok(())
        })
        .unwrap();
}

#[test]
fn random_overrides_never_panic() {
    let (_, base) = corpus()
        .into_iter()
        .find(|(p, _)| p.ends_with("seed_2b.ron"))
        .unwrap();
    let raw = parse_scenario(Path::new("seed_2b.ron"), &base).unwrap();
    let paths = [
        "steps",
        "seed",
        "vehicles[0].pose.x",
        "vehicles[9]",
        "vehicles[0]",
        "sources[0].field",
        "world",
        "world.boundary",
        "render.width",
        "vehicles[0].count",
        "vehicles[-1].pose",
        "a.b.c",
        "",
        "vehicles[18446744073709551616]",
    ];
    let mut runner = TestRunner::new(config());
    let strategy = (0..paths.len(), 0..SPLICES.len(), 0..SPLICES.len());
    runner
        .run(&strategy, |(p, a, b)| {
            let spec = format!("{}={}{}", paths[p], SPLICES[a], SPLICES[b]);
            if let Ok(o) = Override::parse(&spec)
                && let Ok(changed) = apply_overrides(&raw, &[o])
            {
                let limits = Limits {
                    max_vehicles: 1_000_000,
                    available_memory: Some(1 << 30),
                };
                if let Ok(s) = validate(Path::new("x.ron"), changed, limits)
                    && s.n_agents <= 2_000
                {
                    Simulation::new(s.config.clone(), s.initial_state()).run(2);
                }
            }
            Ok(())
        })
        .unwrap();
}
