//! `swarm run` and `swarm validate`: outputs, settings, directories and determinism.

use std::fs;

use crate::util::{TempDir, read_trajectory, root, scenario, stderr, swarm, swarm_ok};

fn run_json(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(dir.join("run.json")).unwrap()).unwrap()
}

#[test]
fn every_scenario_is_byte_identical_with_one_and_two_threads() {
    let mut checked = 0;
    for entry in fs::read_dir(root().join("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        let dir = TempDir::new("threads");
        let mut outputs = Vec::new();
        for threads in ["1", "2"] {
            let out = dir.join(threads);
            swarm_ok([
                "run".as_ref(),
                path.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
                "--threads".as_ref(),
                threads.as_ref(),
                "--record-every".as_ref(),
                "10".as_ref(),
                "-q".as_ref(),
            ]);
            assert_eq!(
                run_json(&out)["settings"]["threads"],
                threads.parse::<u64>().unwrap()
            );
            let mut bytes = vec![fs::read(out.join("trajectory.csv")).unwrap()];
            // Scenarios with a render section write frames by default; they must match too.
            if let Ok(entries) = fs::read_dir(out.join("frames")) {
                let mut names: Vec<_> = entries.map(|e| e.unwrap().file_name()).collect();
                names.sort();
                for name in names {
                    bytes.push(name.to_string_lossy().as_bytes().to_vec());
                    bytes.push(fs::read(out.join("frames").join(name)).unwrap());
                }
            }
            outputs.push(bytes);
        }
        assert!(
            outputs[0] == outputs[1],
            "{} differs between 1 and 2 threads",
            path.display()
        );
        if path.file_stem().is_some_and(|s| s == "seed_2b") {
            assert!(outputs[0].len() > 10, "seed_2b wrote no frames");
        }
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} scenarios found");
}

#[test]
fn large_swarm_uses_the_parallel_path_and_still_matches_serial() {
    // 40,000 vehicles are above the parallel threshold, so 2 threads really split the work.
    const { assert!(40_000 >= swarm_core::PARALLEL_THRESHOLD) };
    let dir = TempDir::new("par");
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.join(threads);
        swarm_ok([
            "run",
            scenario("swarm_100k.ron").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            threads,
            "--steps",
            "20",
            "--record-every",
            "20",
            "-q",
            "--set",
            "vehicles[0].count=24000",
            "--set",
            "vehicles[1].count=16000",
        ]);
        outputs.push(fs::read(out.join("trajectory.csv")).unwrap());
    }
    assert_eq!(outputs[0], outputs[1]);
}

#[test]
fn run_writes_manifest_copy_and_trajectory() {
    let dir = TempDir::new("outputs");
    let out = dir.join("out");
    swarm_ok([
        "run",
        scenario("seed_2b.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    let manifest = run_json(&out);
    assert_eq!(manifest["status"], "complete");
    assert_eq!(manifest["settings"]["steps"], 100);
    assert_eq!(manifest["settings"]["seed"], 0);
    assert_eq!(manifest["settings"]["record_every"], 1);
    assert_eq!(manifest["swarm_version"], env!("CARGO_PKG_VERSION"));
    let copy = fs::read(out.join("scenario.ron")).unwrap();
    assert_eq!(copy, fs::read(scenario("seed_2b.ron")).unwrap());
    let sha = manifest["scenario_sha256"].as_str().unwrap();
    assert_eq!(sha.len(), 64);
    let rows = read_trajectory(&out.join("trajectory.csv"));
    assert_eq!(rows.len(), 101);
    assert_eq!((rows[0].x, rows[0].y, rows[0].theta), (0.5, 0.5, 0.0));
}

#[test]
fn record_every_keeps_step_zero_and_the_last_step() {
    let dir = TempDir::new("record");
    let out = dir.join("out");
    swarm_ok([
        "run",
        scenario("seed_2b.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "25",
        "--record-every",
        "10",
        "-q",
    ]);
    let steps: Vec<u64> = read_trajectory(&out.join("trajectory.csv"))
        .iter()
        .map(|r| r.step)
        .collect();
    assert_eq!(steps, vec![0, 10, 20, 25]);
}

#[test]
fn set_overrides_a_field_and_the_copy_reproduces_the_run() {
    let dir = TempDir::new("set");
    let out = dir.join("out");
    swarm_ok([
        "run",
        scenario("seed_2b.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "vehicles[0].pose.x=0.7",
        "--set",
        "world.boundary=Torus",
        "--steps",
        "30",
        "-q",
    ]);
    let rows = read_trajectory(&out.join("trajectory.csv"));
    assert_eq!(rows[0].x, 0.7);
    assert_eq!(rows.len(), 31);
    let manifest = run_json(&out);
    assert_eq!(manifest["settings"]["steps"], 30);
    assert_eq!(
        manifest["settings"]["overrides"][0],
        "vehicles[0].pose.x=0.7"
    );
    // Running the copy without overrides gives the same trajectory.
    let again = dir.join("again");
    swarm_ok([
        "run",
        out.join("scenario.ron").to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(
        fs::read(out.join("trajectory.csv")).unwrap(),
        fs::read(again.join("trajectory.csv")).unwrap()
    );
}

#[test]
fn a_directory_with_results_is_refused_without_force() {
    let dir = TempDir::new("force");
    let out = dir.join("out");
    let args = |force: bool| {
        let mut a = vec![
            "run".to_string(),
            scenario("seed_2b.ron").display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "-q".into(),
        ];
        if force {
            a.push("--force".into());
        }
        a
    };
    swarm_ok(args(false));
    let before = fs::read(out.join("trajectory.csv")).unwrap();
    let refused = swarm(args(false));
    assert_eq!(refused.status.code(), Some(2));
    assert!(stderr(&refused).contains("--force"), "{}", stderr(&refused));
    assert_eq!(
        fs::read(out.join("trajectory.csv")).unwrap(),
        before,
        "nothing was touched"
    );
    swarm_ok(args(true));
    // An existing empty directory is accepted.
    let empty = dir.join("empty");
    fs::create_dir(&empty).unwrap();
    swarm_ok([
        "run",
        scenario("seed_2a.ron").to_str().unwrap(),
        "--out",
        empty.to_str().unwrap(),
        "-q",
    ]);
}

#[test]
fn validate_accepts_every_scenario() {
    for entry in fs::read_dir(root().join("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        let out = swarm_ok(["validate".as_ref(), path.as_os_str()]);
        assert!(String::from_utf8_lossy(&out.stdout).contains("ok"));
    }
}

#[test]
fn version_and_completions_work() {
    let out = swarm_ok(["--version"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains(env!("CARGO_PKG_VERSION")));
    let out = swarm_ok(["completions", "bash"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("swarm"));
}

/// Starts a long run, sends `signal` once the trajectory has rows past step 0, and returns
/// the exit code and the output directory's manifest and trajectory.
fn interrupt_with(signal: &str) -> (Option<i32>, serde_json::Value, String) {
    use std::process::{Command, Stdio};
    let dir = TempDir::new("signal");
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args([
            "run",
            scenario("swarm_1k.ron").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args([
            "--steps",
            "100000000",
            "--record-every",
            "10",
            "--no-space-check",
            "-q",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let trajectory = out.join("trajectory.csv");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while std::fs::metadata(&trajectory).map_or(0, |m| m.len()) < 200_000 {
        assert!(
            std::time::Instant::now() < deadline,
            "the run wrote nothing within 60 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let code = child.wait().unwrap().code();
    (
        code,
        run_json(&out),
        std::fs::read_to_string(&trajectory).unwrap(),
    )
}

#[test]
fn sigint_and_sigterm_stop_cleanly_with_their_exit_codes() {
    for (signal, expected) in [("-INT", 130), ("-TERM", 143)] {
        let (code, manifest, trajectory) = interrupt_with(signal);
        assert_eq!(code, Some(expected), "{signal}");
        assert_eq!(manifest["status"], "interrupted");
        let step = manifest["step"].as_u64().unwrap();
        assert!(step > 0 && step < 100_000_000);
        // Every recorded step up to the stop is complete: 1,000 rows each, last line whole.
        assert!(trajectory.ends_with('\n'));
        let rows: Vec<&str> = trajectory.lines().skip(1).collect();
        assert_eq!(rows.len() % 1000, 0, "{} rows", rows.len());
        let last_step: u64 = rows
            .last()
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(last_step, step / 10 * 10);
    }
}

/// Reads an NPY file of little-endian float64 as (shape, values).
fn read_npy(path: &std::path::Path) -> (Vec<usize>, Vec<f64>) {
    let bytes = fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!(
        (10 + header_len) % 64,
        0,
        "the header is padded to 64 bytes"
    );
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(
        header.contains("'descr': '<f8'") && header.contains("'fortran_order': False"),
        "{header}"
    );
    let shape_text = header
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    let shape: Vec<usize> = shape_text
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().unwrap())
        .collect();
    let values: Vec<f64> = bytes[10 + header_len..]
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(
        values.len(),
        shape.iter().product::<usize>(),
        "the data fills the shape"
    );
    (shape, values)
}

#[test]
fn npy_trajectories_and_recorded_subsets_hold_the_same_numbers() {
    let dir = TempDir::new("npy");
    let path = scenario("swarm_1k.ron");
    let run = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--steps",
            "25",
            "--record-every",
            "10",
            "--no-frames",
            "-q",
        ];
        args.extend(extra);
        swarm_ok(args);
    };
    let csv_dir = dir.join("csv");
    run(&csv_dir, &[]);
    let npy_dir = dir.join("npy");
    run(
        &npy_dir,
        &[
            "--trajectory-format",
            "npy",
            "--record-ids",
            "3,7,100-102,7",
        ],
    );
    assert!(!npy_dir.join("trajectory.csv").exists());
    let (shape, values) = read_npy(&npy_dir.join("trajectory.npy"));
    // Steps 0, 10, 20 and 25; five distinct vehicles; step, id, x, y, theta.
    assert_eq!(shape, vec![4, 5, 5]);
    let rows = read_trajectory(&csv_dir.join("trajectory.csv"));
    for rec in values.chunks(5) {
        let (step, id) = (rec[0] as u64, rec[1] as u64);
        assert!([3, 7, 100, 101, 102].contains(&id));
        let row = rows.iter().find(|r| r.step == step && r.id == id).unwrap();
        assert_eq!(
            [rec[2], rec[3], rec[4]],
            [row.x, row.y, row.theta],
            "step {step} id {id}"
        );
    }
    let res = swarm([
        "run",
        path.to_str().unwrap(),
        "--out",
        dir.join("bad").to_str().unwrap(),
        "--record-ids",
        "999,1000",
    ]);
    assert_eq!(res.status.code(), Some(2));
    assert!(
        stderr(&res).contains("vehicle 1000 does not exist"),
        "{}",
        stderr(&res)
    );
    let res = swarm([
        "run",
        path.to_str().unwrap(),
        "--out",
        dir.join("bad").to_str().unwrap(),
        "--record-ids",
        "5-2",
    ]);
    assert_eq!(res.status.code(), Some(2));
}

#[test]
fn bench_writes_its_csv_and_plot() {
    let dir = TempDir::new("bench");
    let csv = dir.join("bench.csv");
    let plot = dir.join("bench.png");
    swarm_ok([
        "bench",
        "--agents",
        "200,2000",
        "--sources",
        "1,4",
        "--threads",
        "1,2",
        "--precision",
        "f64,f32",
        "--steps",
        "3",
        "--repeats",
        "1",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
        "-q",
    ]);
    let text = fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "precision,agents,sources,threads,steps,seconds_per_step,agent_steps_per_s,bytes_per_agent"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2 * 2 * 2 * 2, "one row per configuration");
    let precisions: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(precisions.iter().filter(|p| **p == "f32").count(), 8);
    for r in &rows {
        let (agents, sps, rate): (f64, f64, f64) = (
            r[1].parse().unwrap(),
            r[5].parse().unwrap(),
            r[6].parse().unwrap(),
        );
        assert!(
            sps > 0.0 && (rate - agents / sps).abs() < 1e-3 * rate,
            "{r:?}"
        );
    }
    assert!(fs::read(&plot).unwrap().starts_with(b"\x89PNG"));
    for bad in [["--precision", "f16"], ["--simd", "neon"]] {
        let res = swarm(["bench", "--agents", "10", bad[0], bad[1]]);
        assert_eq!(res.status.code(), Some(2));
        assert!(stderr(&res).contains(bad[1]), "{}", stderr(&res));
    }
}

/// `swarm bench --scenario` times a scenario file's own model (here the chase, with carried
/// sources) over the thread counts, and refuses a bad file or a clash with --agents.
/// `swarm bench --scenario --overlap` notes the deepest overlaps at the start, over the first
/// 2 steps and over as many more steps after the timed ones; `--overlap` has no meaning beside `--render` or without
/// `--scenario`.
#[test]
fn bench_measures_overlaps_after_the_timed_steps() {
    let arena = crate::util::scenario("arena.ron");
    let out = swarm_ok([
        "bench".as_ref(),
        "--scenario".as_ref(),
        arena.as_os_str(),
        "--threads".as_ref(),
        "1".as_ref(),
        "--steps".as_ref(),
        "3".as_ref(),
        "--repeats".as_ref(),
        "1".as_ref(),
        "--overlap".as_ref(),
    ]);
    let err = String::from_utf8(out.stderr).unwrap();
    let note = err
        .split("deepest overlaps at the start, after each of the first 2 steps and after each of 3 more steps: ")
        .nth(1)
        .unwrap_or_else(|| panic!("{err}"));
    let number = |after: &str| -> f64 {
        note.split(after)
            .next()
            .unwrap()
            .rsplit(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let vehicles = number(" D between vehicles");
    let obstacles = number(" D into obstacles");
    assert!((0.0..0.01).contains(&vehicles), "{note}");
    assert!((0.0..1e-9).contains(&obstacles), "{note}");
    assert!(note.contains("at most 0 centres inside"), "{note}");
    let res = swarm([
        "bench".as_ref(),
        "--render".as_ref(),
        arena.as_os_str(),
        "--overlap".as_ref(),
    ]);
    assert_eq!(res.status.code(), Some(2), "{}", stderr(&res));
    for flags in [
        &["--overlap"][..],
        &["--agents", "100", "--overlap"],
        &["--agents", "100", "--set", "steps=3"],
    ] {
        let res = swarm(["bench"].iter().chain(flags));
        assert_eq!(res.status.code(), Some(2), "{flags:?}: {}", stderr(&res));
        assert!(stderr(&res).contains("--scenario"), "{}", stderr(&res));
    }
}

#[test]
fn bench_times_a_scenario_file() {
    let dir = TempDir::new("bench-scenario");
    let csv = dir.join("bench.csv");
    let chase = crate::util::scenario("chase.ron");
    swarm_ok([
        "bench".as_ref(),
        "--scenario".as_ref(),
        chase.as_os_str(),
        "--threads".as_ref(),
        "1,2".as_ref(),
        "--steps".as_ref(),
        "3".as_ref(),
        "--repeats".as_ref(),
        "1".as_ref(),
        "--csv".as_ref(),
        csv.as_os_str(),
        "-q".as_ref(),
    ]);
    let scenario = crate::util::load_scenario("chase");
    let text = fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2, "{text}");
    for (r, threads) in rows.iter().zip(["1", "2"]) {
        assert_eq!(r[0], "f64");
        assert_eq!(r[1], scenario.n_agents.to_string());
        assert_eq!(r[2], scenario.config.sources.0.len().to_string());
        assert_eq!(r[3], threads);
        assert!(r[5].parse::<f64>().unwrap() > 0.0, "{r:?}");
    }
    // Overrides apply as in `swarm run`.
    let out = swarm_ok([
        "bench".as_ref(),
        "--scenario".as_ref(),
        chase.as_os_str(),
        "--set".as_ref(),
        "precision=F32".as_ref(),
        "--threads".as_ref(),
        "1".as_ref(),
        "--steps".as_ref(),
        "2".as_ref(),
        "--repeats".as_ref(),
        "1".as_ref(),
        "-q".as_ref(),
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.lines().nth(1).unwrap().starts_with("f32,"), "{text}");
    let bad = dir.write("bad.ron", "(steps: 1,");
    let res = swarm(["bench".as_ref(), "--scenario".as_ref(), bad.as_os_str()]);
    assert_eq!(res.status.code(), Some(2));
    assert!(stderr(&res).contains("bad.ron"), "{}", stderr(&res));
    let res = swarm([
        "bench".as_ref(),
        "--scenario".as_ref(),
        chase.as_os_str(),
        "--agents".as_ref(),
        "10".as_ref(),
    ]);
    assert_eq!(res.status.code(), Some(2));
}
