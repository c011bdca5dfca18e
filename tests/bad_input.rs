//! Bad input of every kind: exit code 2 and a message naming the file and place.

use crate::util::{TempDir, scenario, stderr, swarm};

/// Runs `swarm run` on a scenario with `text` and returns stderr, asserting exit code 2.
fn refused(text: impl AsRef<[u8]>, extra: &[&str]) -> String {
    let dir = TempDir::new("bad");
    let path = dir.write("bad.ron", text);
    let out_dir = dir.join("out");
    let mut args = vec![
        "run",
        path.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = swarm(&args);
    let err = stderr(&out);
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected exit 2, stderr:\n{err}"
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        !out_dir.join("trajectory.csv").exists(),
        "nothing may be written for bad input"
    );
    err
}

const GOOD: &str = r#"(
    steps: 10,
    seed: 0,
    sources: [(position: (x: 1.0, y: 1.0), field: Gaussian(sigma: 0.1))],
    vehicles: [(kind: "2b", pose: (x: 0.5, y: 0.5, theta: 0.0))],
)"#;

#[test]
fn the_good_scenario_runs() {
    let dir = TempDir::new("good");
    let path = dir.write("good.ron", GOOD);
    let out = swarm([
        "run",
        path.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
        "-q",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn truncated_ron_names_file_line_and_column() {
    let text = &GOOD[..GOOD.len() / 2];
    let err = refused(text, &[]);
    assert!(err.contains("bad.ron:"), "{err}");
    assert!(
        err.contains(&format!(":{}:", text.lines().count())) || err.contains("Unexpected end"),
        "{err}"
    );
}

#[test]
fn unknown_field_is_rejected_with_its_path() {
    let err = refused(GOOD.replace("theta: 0.0", "theta: 0.0, speed: 3.0"), &[]);
    assert!(err.contains("speed"), "{err}");
    assert!(err.contains("bad.ron:5:"), "{err}");
    assert!(err.contains("vehicles[0].pose"), "{err}");
}

#[test]
fn wrong_type_is_rejected() {
    let err = refused(GOOD.replace("steps: 10", "steps: \"ten\""), &[]);
    assert!(err.contains("bad.ron:2:"), "{err}");
    assert!(err.contains("steps"), "{err}");
}

#[test]
fn nan_and_infinity_are_rejected() {
    let err = refused(GOOD.replace("x: 0.5", "x: NaN"), &[]);
    assert!(
        err.contains("vehicles[0].pose.x") && err.contains("not a finite number"),
        "{err}"
    );
    let err = refused(GOOD.replace("sigma: 0.1", "sigma: inf"), &[]);
    assert!(err.contains("sources[0].field.sigma"), "{err}");
    let err = refused(GOOD, &["--set", "vehicles[0].pose.theta=NaN"]);
    assert!(err.contains("not a finite number"), "{err}");
}

#[test]
fn negative_zero_and_absurd_counts_are_rejected() {
    let group = |count: &str| {
        GOOD.replace(
            "pose: (x: 0.5, y: 0.5, theta: 0.0)",
            &format!("count: {count}"),
        )
    };
    let err = refused(group("-5"), &[]);
    assert!(err.contains("count") || err.contains("u64"), "{err}");
    let err = refused(group("0"), &[]);
    assert!(
        err.contains("vehicles[0].count") && err.contains("at least one"),
        "{err}"
    );
    let err = refused(group("100000000000"), &[]);
    assert!(err.contains("limit"), "{err}");
    let err = refused(group("99999999999999999999999"), &[]);
    assert!(err.contains("bad.ron:"), "{err}");
    // Within the count limit but beyond this machine's memory: refused with the estimate.
    // 5e9 vehicles need about a terabyte, beyond any machine this runs on.
    let err = refused(group("5000000000"), &["--max-vehicles", "10000000000"]);
    assert!(
        err.contains("estimated") && err.contains("available"),
        "{err}"
    );
}

#[test]
fn negative_and_zero_sizes_are_rejected() {
    let err = refused(GOOD.replace("sigma: 0.1", "sigma: -0.1"), &[]);
    assert!(err.contains("must be positive"), "{err}");
    let err = refused(
        GOOD.replace(
            "seed: 0,",
            "seed: 0, world: (min: (x: 0.0, y: 0.0), max: (x: 0.0, y: 2.0)),",
        ),
        &[],
    );
    assert!(err.contains("world"), "{err}");
}

#[test]
fn empty_files_are_rejected() {
    let err = refused("", &[]);
    assert!(err.contains("empty"), "{err}");
    let err = refused("  \n// only a comment\n", &[]);
    assert!(err.contains("empty"), "{err}");
}

#[test]
fn binary_and_invalid_utf8_are_rejected() {
    let err = refused([0x28u8, 0xff, 0xfe, 0x00, 0x12], &[]);
    assert!(err.contains("not UTF-8"), "{err}");
    let err = refused(b"(steps: 1,\0\0\0".as_slice(), &[]);
    assert!(err.contains("binary"), "{err}");
    let png = std::fs::read(crate::util::root().join("tests/data/seed/seed_2a.csv")).unwrap();
    let mut junk = vec![0x89u8, b'P', b'N', b'G'];
    junk.extend_from_slice(&png);
    refused(junk, &[]);
}

#[test]
fn deep_nesting_is_refused_early() {
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    let err = refused(
        GOOD.replace("sources: [", &format!("sources: [{deep}, ")),
        &[],
    );
    assert!(err.contains("bad.ron:"), "{err}");
}

#[test]
fn trailing_garbage_is_rejected() {
    let err = refused(format!("{GOOD} (more)"), &[]);
    assert!(err.contains("bad.ron:"), "{err}");
}

#[test]
fn unknown_kind_and_missing_placement_are_rejected() {
    let err = refused(GOOD.replace("\"2b\"", "\"9z\""), &[]);
    assert!(
        err.contains("vehicles[0].kind") && err.contains("2a"),
        "{err}"
    );
    let err = refused(
        GOOD.replace(", pose: (x: 0.5, y: 0.5, theta: 0.0)", ""),
        &[],
    );
    assert!(err.contains("vehicles[0]"), "{err}");
}

#[test]
fn bad_overrides_are_rejected() {
    for (set, needle) in [
        ("nonsense", "PATH=VALUE"),
        ("vehicles[3].pose.x=1", "vehicles"),
        ("world.nothing=1", "nothing"),
        ("steps=-1", "steps"),
        ("world.boundary=Moebius", "Moebius"),
    ] {
        let err = refused(GOOD, &["--set", set]);
        assert!(err.contains(needle), "--set {set}: {err}");
    }
}

#[test]
fn missing_files_directories_and_fifos_are_rejected() {
    let dir = TempDir::new("paths");
    for target in [dir.join("missing.ron"), dir.path().to_path_buf()] {
        let out = swarm([
            "run",
            target.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    }
    let fifo = dir.join("fifo.ron");
    if std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success())
    {
        let out = swarm(["validate", fifo.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2));
        assert!(stderr(&out).contains("not a regular file"));
    }
}

#[test]
fn bad_flags_exit_2() {
    let out = swarm([
        "run",
        scenario("seed_2b.ron").to_str().unwrap(),
        "--threads",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = swarm([
        "run",
        scenario("seed_2b.ron").to_str().unwrap(),
        "--record-every",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = swarm(["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
    // A SIMD path is refused by name, before anything is written.
    let dir = TempDir::new("simd-flag");
    let out = swarm([
        "run".as_ref(),
        scenario("seed_2b.ron").as_os_str(),
        "--simd".as_ref(),
        "sse9".as_ref(),
        "--out".as_ref(),
        dir.join("out").as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("unknown SIMD path \"sse9\""),
        "{}",
        stderr(&out)
    );
    assert!(!dir.join("out").exists());
}

#[test]
fn a_run_that_overflows_f64_stops_with_a_message() {
    // On an open plane the position itself overflows (the seed's edge rule would snap it
    // back to a finite corner).
    let text = GOOD
        .replace(
            "(position: (x: 1.0, y: 1.0), field: Gaussian(sigma: 0.1))",
            "(position: (x: 1.0, y: 1.0), amplitude: 1e307, field: Gaussian(sigma: 0.1))",
        )
        .replace(
            "seed: 0,",
            "seed: 0, world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Open),",
        );
    assert!(text.contains("1e307"));
    let dir = TempDir::new("diverge");
    let path = dir.write("big.ron", text);
    let out = swarm([
        "run",
        path.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("diverged at step 1") && err.contains("agent 0"),
        "{err}"
    );
    // The manifest says so too, with the reason, and keeps the last complete step.
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("out").join("run.json")).unwrap()).unwrap();
    assert_eq!(manifest["status"], "failed");
    assert_eq!(manifest["step"], 0);
    let reason = manifest["error"].as_str().unwrap();
    assert!(reason.contains("diverged at step 1"), "{reason}");
}

#[test]
fn bad_wiring_is_rejected_with_its_field_path() {
    let kind = |wiring: &str, response: &str, modality: &str| {
        GOOD.replace(
            "vehicles: [(kind: \"2b\", pose: (x: 0.5, y: 0.5, theta: 0.0))],",
            &format!(
                "kinds: [(name: \"mine\", sensors: [(position: (x: 0.03, y: 0.03), gain: 10.0, modality: {modality}), (position: (x: 0.03, y: -0.03), gain: 10.0)], wiring: {wiring}, response: {response})],\n    vehicles: [(kind: \"mine\", pose: (x: 0.5, y: 0.5, theta: 0.0))],"
            ),
        )
    };
    let good = kind("[[0.0, 1.0], [1.0, 0.0]]", "Linear", "Light");
    let dir = TempDir::new("wiring");
    let path = dir.write("mine.ron", &good);
    let out = swarm(["validate", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));

    let err = refused(kind("[[0.0, 1.0]]", "Linear", "Light"), &[]);
    assert!(
        err.contains("kinds[0].wiring") && err.contains("one row per sensor"),
        "{err}"
    );
    let err = refused(
        kind("[[0.0, 1.0, 2.0], [1.0, 0.0]]", "Linear", "Light"),
        &[],
    );
    assert!(
        err.contains("kinds[0].wiring[0]") && err.contains("2 motors"),
        "{err}"
    );
    let err = refused(kind("[[0.0, 1.0], [1.0, 0.0]]", "Quadratic", "Light"), &[]);
    assert!(
        err.contains("Quadratic") && err.contains("kinds[0].response"),
        "{err}"
    );
    let err = refused(
        kind(
            "[[0.0, 1.0], [1.0, 0.0]]",
            "Peaked(center: 1.0, width: 0.0)",
            "Light",
        ),
        &[],
    );
    assert!(err.contains("kinds[0].response.width"), "{err}");
    let err = refused(kind("[[0.0, 1.0], [1.0, 0.0]]", "Linear", "Smell"), &[]);
    assert!(
        err.contains("Smell") && err.contains("kinds[0].sensors[0].modality"),
        "{err}"
    );
    let err = refused(
        GOOD.replace(
            "field: Gaussian(sigma: 0.1))",
            "field: Gaussian(sigma: 0.1), modality: Taste)",
        ),
        &[],
    );
    assert!(
        err.contains("Taste") && err.contains("sources[0].modality"),
        "{err}"
    );
    let err = refused(GOOD.replace("kind: \"2b\"", "kind: \"5c\""), &[]);
    assert!(err.contains("unknown kind") && err.contains("4b"), "{err}");
}
