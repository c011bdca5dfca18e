//! `swarm sweep`: a seeds × gains study locally and on a real single-node Slurm, resubmission
//! after failures, and `swarm sweep collect`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::util::{TempDir, root, stderr, swarm, swarm_ok};

fn study() -> PathBuf {
    root()
        .join("scenarios")
        .join("sweeps")
        .join("aggression_gain.ron")
}

const N_RUNS: usize = 20;

fn sweep_json(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&fs::read(dir.join("sweep.json")).unwrap()).unwrap()
}

/// The files every run wrote, except run.json (whose timings differ), by path.
fn run_outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for i in 0..N_RUNS {
        for name in ["scenario.ron", "trajectory.csv"] {
            let path = dir.join("runs").join(i.to_string()).join(name);
            let bytes = fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            out.push((format!("runs/{i}/{name}"), bytes));
        }
    }
    out
}

fn assert_same_outputs(a: &Path, b: &Path) {
    for ((name, x), (_, y)) in run_outputs(a).iter().zip(run_outputs(b)) {
        assert!(
            *x == y,
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

fn run_sweep(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "sweep".to_string(),
        study().display().to_string(),
        "--out".into(),
        out.display().to_string(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    swarm(&args)
}

#[test]
fn a_local_sweep_writes_every_run_and_is_reproducible() {
    let dir = TempDir::new("sweep-local");
    let a = dir.join("a");
    let res = run_sweep(&a, &["-q"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let index = sweep_json(&a);
    let runs = index["runs"].as_array().unwrap();
    assert_eq!(runs.len(), N_RUNS);
    assert_eq!(index["parameters"], serde_json::json!(["vehicles[0].gain"]));
    let mut seeds = std::collections::HashSet::new();
    for (i, r) in runs.iter().enumerate() {
        assert_eq!(r["index"], i);
        assert_eq!(r["dir"], format!("runs/{i}"));
        assert_eq!(r["replicate"], i % 4);
        seeds.insert(r["seed"].as_u64().unwrap());
        let run_dir = a.join("runs").join(i.to_string());
        let manifest: serde_json::Value =
            serde_json::from_slice(&fs::read(run_dir.join("run.json")).unwrap()).unwrap();
        assert_eq!(manifest["status"], "complete");
        assert_eq!(manifest["settings"]["seed"], r["seed"]);
        // The run's scenario is the base with its gain and seed, and runs on its own.
        let text = fs::read_to_string(run_dir.join("scenario.ron")).unwrap();
        assert!(
            text.contains(&format!("gain: {:?}", r["values"][0].as_f64().unwrap())),
            "{text}"
        );
    }
    assert_eq!(seeds.len(), N_RUNS, "every run has its own seed");
    // Replicates differ; the same sweep into another directory gives the same bytes.
    let traj =
        |i: usize| fs::read(a.join("runs").join(i.to_string()).join("trajectory.csv")).unwrap();
    assert!(traj(0) != traj(1));
    let b = dir.join("b");
    swarm_ok([
        "sweep",
        study().to_str().unwrap(),
        "--out",
        b.to_str().unwrap(),
        "--jobs",
        "1",
        "-q",
    ]);
    assert_same_outputs(&a, &b);
}

#[test]
fn resubmitting_finishes_only_what_is_missing() {
    let dir = TempDir::new("sweep-resubmit");
    let a = dir.join("a");
    assert!(run_sweep(&a, &["-q"]).status.success());
    let original = run_outputs(&a);
    // Lose run 3, break run 5 half way (no checkpoint), and remember when the rest were written.
    fs::remove_dir_all(a.join("runs/3")).unwrap();
    let five = a.join("runs/5");
    let manifest = fs::read_to_string(five.join("run.json"))
        .unwrap()
        .replace("\"complete\"", "\"running\"");
    fs::write(five.join("run.json"), manifest).unwrap();
    let t = fs::read(five.join("trajectory.csv")).unwrap();
    fs::write(five.join("trajectory.csv"), &t[..t.len() / 3]).unwrap();
    let mtime = |i: usize| {
        fs::metadata(a.join(format!("runs/{i}/trajectory.csv")))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before: Vec<_> = (0..N_RUNS)
        .filter(|i| *i != 3 && *i != 5)
        .map(|i| (i, mtime(i)))
        .collect();

    // Collecting now names what is missing.
    let res = swarm(["sweep", "collect", a.to_str().unwrap()]);
    assert_eq!(res.status.code(), Some(2));
    assert!(stderr(&res).contains("3,5"), "{}", stderr(&res));

    let res = run_sweep(&a, &[]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert!(
        stderr(&res).contains("18 of 20 runs are complete"),
        "{}",
        stderr(&res)
    );
    for (i, t) in before {
        assert_eq!(mtime(i), t, "run {i} was recomputed");
    }
    assert!(
        original == run_outputs(&a),
        "the finished sweep differs from the first"
    );

    // A different sweep in the same directory is refused without --force.
    let other = dir.write(
        "other.ron",
        fs::read_to_string(study())
            .unwrap()
            .replace("replicates: 4", "replicates: 2"),
    );
    let res = swarm([
        "sweep",
        other.to_str().unwrap(),
        "--out",
        a.to_str().unwrap(),
    ]);
    assert_eq!(res.status.code(), Some(2));
    assert!(stderr(&res).contains("different sweep"), "{}", stderr(&res));
}

#[test]
fn collect_writes_the_summary_and_the_plot() {
    let dir = TempDir::new("sweep-collect");
    let a = dir.join("a");
    assert!(run_sweep(&a, &["-q"]).status.success());
    swarm_ok([
        "sweep",
        "collect",
        a.to_str().unwrap(),
        "--metric",
        "final_distance",
        "-q",
    ]);
    let csv = fs::read_to_string(a.join("summary.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "index,replicate,seed,vehicles[0].gain,final_distance,mean_distance,mean_speed,time_near,wall_contacts,vehicle_contacts"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), N_RUNS);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], i as f64);
        assert_eq!(row[3], [2.5, 5.0, 10.0, 20.0, 40.0][i / 4]);
        assert!(
            row[4] > 0.0 && row[4] < 1.5 && row[5] > 0.0 && row[5] < 1.5,
            "{row:?}"
        );
        assert!(row[6] > 0.0 && (0.0..=1.0).contains(&row[7]), "{row:?}");
    }
    // Speed grows with the gain: the wheels are driven by gain × reading.
    let speed = |g: usize| rows[g * 4..g * 4 + 4].iter().map(|r| r[6]).sum::<f64>();
    assert!(
        speed(4) > 2.0 * speed(0),
        "speed at gain 40 {} vs 2.5 {}",
        speed(4),
        speed(0)
    );
    let png = fs::read(a.join("summary.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));

    let res = swarm([
        "sweep",
        "collect",
        a.to_str().unwrap(),
        "--metric",
        "happiness",
    ]);
    assert_eq!(res.status.code(), Some(2));
    assert!(stderr(&res).contains("unknown metric"), "{}", stderr(&res));
    let res = swarm(["sweep", "collect", dir.path().to_str().unwrap()]);
    assert_eq!(res.status.code(), Some(2));
    assert!(
        stderr(&res).contains("not a sweep directory"),
        "{}",
        stderr(&res)
    );
}

/// `wall_contacts` and `vehicle_contacts` in the summary are each run's contact sums from its
/// `run.json`, and they grow with the crowd.
#[test]
fn collect_counts_wall_and_vehicle_contacts() {
    let dir = TempDir::new("sweep-contacts");
    let sweep = dir.write(
        "walls.ron",
        r#"(
        base: Inline((steps: 150, seed: 4,
            world: (min: (x: 0.0, y: 0.0), max: (x: 1.0, y: 1.0), boundary: Walls),
            sources: [(position: (x: 0.5, y: 0.5), field: Gaussian(sigma: 0.3))],
            obstacles: [Circle(center: (x: 0.5, y: 0.5), radius: 0.1)],
            vehicles: [(kind: "2a", count: 10, region: (min: (x: 0.05, y: 0.05), max: (x: 0.95, y: 0.95)))],
            contacts: (iterations: 4))),
        seed: 2,
        replicates: 1,
        parameters: [(path: "vehicles[0].count", values: [4, 40])],
    )"#,
    );
    let out = dir.join("out");
    swarm_ok([
        "sweep".as_ref(),
        sweep.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "-q".as_ref(),
    ]);
    swarm_ok(["sweep", "collect", out.to_str().unwrap(), "-q"]);
    let csv = fs::read_to_string(out.join("summary.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (walls, pairs) = (col("wall_contacts"), col("vehicle_contacts"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    let mut sums = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let manifest: serde_json::Value = serde_json::from_slice(
            &fs::read(out.join("runs").join(i.to_string()).join("run.json")).unwrap(),
        )
        .unwrap();
        let c = &manifest["contacts"];
        assert_eq!(row[walls], c["obstacle"].to_string(), "run {i}");
        assert_eq!(row[pairs], c["vehicle_pairs"].to_string(), "run {i}");
        sums.push((
            row[walls].parse::<u64>().unwrap(),
            row[pairs].parse::<u64>().unwrap(),
        ));
    }
    // Fear vehicles flee the light into the walls, and forty of them crowd each other.
    assert!(sums[1].0 > sums[0].0 && sums[0].0 > 0, "{sums:?}");
    assert!(sums[1].1 > sums[0].1, "{sums:?}");
}

fn slurm_available() -> bool {
    std::env::var_os("SLURM_CONF").is_some()
        && Command::new("sinfo")
            .arg("-h")
            .output()
            .is_ok_and(|o| o.status.success())
}

#[test]
fn the_same_sweep_on_slurm_gives_the_same_bytes() {
    if !slurm_available() {
        assert!(
            std::env::var_os("SWARM_REQUIRE_SLURM").is_none(),
            "SWARM_REQUIRE_SLURM is set but no Slurm answers (SLURM_CONF, sinfo)"
        );
        eprintln!("no Slurm here (set SLURM_CONF, see .ci/slurm.sh): skipping the Slurm half");
        return;
    }
    let dir = TempDir::new("sweep-slurm");
    let local = dir.join("local");
    assert!(run_sweep(&local, &["-q"]).status.success());
    // A directory name a shell would split or expand: the job script quotes it, and the log
    // path goes to sbatch as an argument.
    let on_slurm = dir.join("on slurm, it's $(touch pwned)");
    let res = run_sweep(&on_slurm, &["--slurm", "--wait", "--throttle", "8"]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert!(on_slurm.join("logs").join("0.log").exists(), "no task log");
    assert!(!dir.path().join("pwned").exists() && !Path::new("pwned").exists());
    assert!(stderr(&res).contains("Slurm array job"), "{}", stderr(&res));
    // The files the tasks wrote, not the job states, are what is checked.
    assert_same_outputs(&local, &on_slurm);
    let script = fs::read_to_string(on_slurm.join("sweep.sbatch")).unwrap();
    assert!(
        script.contains("sweep-task")
            && script.contains("SLURM_ARRAY_TASK_ID")
            && script.contains("--partition=debug")
    );
    swarm_ok(["sweep", "collect", local.to_str().unwrap(), "-q"]);
    swarm_ok(["sweep", "collect", on_slurm.to_str().unwrap(), "-q"]);
    assert_eq!(
        fs::read(local.join("summary.csv")).unwrap(),
        fs::read(on_slurm.join("summary.csv")).unwrap()
    );

    // Resubmitting a complete sweep submits nothing.
    let res = run_sweep(&on_slurm, &["--slurm", "--wait"]);
    assert!(res.status.success());
    assert!(stderr(&res).contains("all 20 runs"), "{}", stderr(&res));
}

#[test]
fn slurm_without_sbatch_and_bad_sweeps_exit_2() {
    let dir = TempDir::new("sweep-bad");
    let empty = dir.join("empty-path");
    fs::create_dir_all(&empty).unwrap();
    let res = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args([
            "sweep",
            study().to_str().unwrap(),
            "--out",
            dir.join("x").to_str().unwrap(),
            "--slurm",
        ])
        .env("PATH", &empty)
        .output()
        .unwrap();
    assert_eq!(res.status.code(), Some(2));
    assert!(stderr(&res).contains("sbatch"), "{}", stderr(&res));
    assert!(
        !dir.join("x").exists(),
        "a refused sweep wrote its directory"
    );

    let bad = dir.write(
        "bad.ron",
        fs::read_to_string(study())
            .unwrap()
            .replace("replicates: 4", "replicates: 4, colour: 1"),
    );
    let res = swarm([
        "sweep",
        bad.to_str().unwrap(),
        "--out",
        dir.join("y").to_str().unwrap(),
    ]);
    assert_eq!(res.status.code(), Some(2));
    assert!(
        stderr(&res).contains("bad.ron:") && stderr(&res).contains("colour"),
        "{}",
        stderr(&res)
    );
    let bad = dir.write(
        "bad2.ron",
        fs::read_to_string(study())
            .unwrap()
            .replace("\"vehicles[0].gain\"", "\"vehicles[0].gian\""),
    );
    let res = swarm([
        "sweep",
        bad.to_str().unwrap(),
        "--out",
        dir.join("z").to_str().unwrap(),
    ]);
    assert_eq!(res.status.code(), Some(2));
    assert!(stderr(&res).contains("gian"), "{}", stderr(&res));
    let res = swarm(["sweep-task", dir.path().to_str().unwrap(), "--index", "0"]);
    assert_eq!(res.status.code(), Some(2));
}
