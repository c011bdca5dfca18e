//! What a careful but hostile user tries: replacing other people's files, two writers on one
//! run, hostile paths and values, links, tampered indexes, signals at awkward moments, and
//! inputs that would take unbounded memory or time. Every test here failed before the fix it
//! names.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use crate::util::{TempDir, kill, scenario, spawn, stderr, swarm, swarm_ok, wait_until};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn refused(out: &Output, needle: &str) {
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected exit 2, got {:?}\n{}",
        out.status,
        stderr(out)
    );
    assert!(
        stderr(out).contains(needle),
        "expected {needle:?} in:\n{}",
        stderr(out)
    );
}

/// A sweep of two tiny runs, written into `dir`.
fn tiny_sweep(dir: &TempDir, name: &str, gains: &str) -> PathBuf {
    dir.write(
        name,
        format!(
            "(base: Inline((steps: 5, seed: 0,
                world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Torus),
                sources: [(position: (x: 1.0, y: 1.0), amplitude: 1.0, field: Gaussian(sigma: 4.0))],
                vehicles: [(kind: \"2b\", count: 3)])),
              parameters: [(path: \"vehicles[0].gain\", values: [{gains}])])"
        ),
    )
}

fn status_of(run: &Path) -> String {
    let m: serde_json::Value =
        serde_json::from_slice(&fs::read(run.join("run.json")).unwrap()).unwrap();
    m["status"].as_str().unwrap_or_default().to_string()
}

/// Starts a run of `swarm_1k` that would take hours, with a checkpoint every 20 steps, and
/// returns once the first checkpoint is on disk.
fn long_run(out: &Path, extra: &[&str]) -> std::process::Child {
    let scen = scenario("swarm_1k.ron");
    let mut args = vec![
        "run",
        s(&scen),
        "--out",
        s(out),
        "--steps",
        "1000000",
        "--record-every",
        "50",
        "--checkpoint-every",
        "20",
        "-q",
    ];
    if extra.is_empty() {
        args.push("--no-frames");
    }
    args.extend_from_slice(extra);
    let child = spawn(&args);
    wait_until("a checkpoint", || out.join("checkpoint.bin").exists());
    child
}

/// [`long_run`] stopped with SIGTERM: an interrupted run directory.
fn interrupted_run(out: &Path, extra: &[&str]) {
    let mut child = long_run(out, extra);
    kill(&child, "-TERM");
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143), "the run did not stop on SIGTERM");
    assert_eq!(status_of(out), "interrupted");
}

#[test]
fn sweep_force_replaces_only_its_own_files() {
    let dir = TempDir::new("hostile-sweep-force");
    let sweep = tiny_sweep(&dir, "a.ron", "1.0, 2.0");
    let other = tiny_sweep(&dir, "b.ron", "3.0, 4.0");
    // A directory of the user's own files is refused, even with --force, and kept whole.
    let p = dir.join("p");
    fs::create_dir_all(&p).unwrap();
    fs::write(p.join("notes.txt"), "x").unwrap();
    let out = swarm(["sweep", s(&sweep), "--out", s(&p), "--force", "-q"]);
    refused(&out, "notes.txt");
    assert_eq!(fs::read_to_string(p.join("notes.txt")).unwrap(), "x");
    assert_eq!(fs::read_dir(&p).unwrap().count(), 1);
    // `--out .` in a folder holding anything else is refused the same way.
    let out = Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(["sweep", s(&sweep), "--out", ".", "--force", "-q"])
        .current_dir(&p)
        .output()
        .unwrap();
    refused(&out, "notes.txt");
    assert_eq!(fs::read_dir(&p).unwrap().count(), 1);

    // A sweep directory is replaced by another sweep with --force...
    let q = dir.join("q");
    swarm_ok(["sweep", s(&sweep), "--out", s(&q), "-q"]);
    swarm_ok(["sweep", s(&other), "--out", s(&q), "--force", "-q"]);
    let index = fs::read_to_string(q.join("sweep.json")).unwrap();
    assert!(
        index.contains("3.0") && !index.contains("\"1.0\""),
        "{index}"
    );
    // ...but not when a file of the user's sits anywhere inside it.
    fs::write(q.join("runs/0/mine.csv"), "keep").unwrap();
    let out = swarm(["sweep", s(&sweep), "--out", s(&q), "--force", "-q"]);
    refused(&out, "mine.csv");
    assert_eq!(
        fs::read_to_string(q.join("runs/0/mine.csv")).unwrap(),
        "keep"
    );
    assert!(
        q.join("runs/1/trajectory.csv").exists(),
        "a refused --force removed files"
    );
}

#[test]
fn run_force_replaces_only_its_own_files_and_all_of_them() {
    let dir = TempDir::new("hostile-run-force");
    let out_dir = dir.join("out");
    fs::create_dir_all(&out_dir).unwrap();
    fs::write(out_dir.join("notes.txt"), "x").unwrap();
    let seed = scenario("seed_2b.ron");
    let out = swarm(["run", s(&seed), "--out", s(&out_dir), "--force", "-q"]);
    refused(&out, "notes.txt");
    assert_eq!(fs::read_dir(&out_dir).unwrap().count(), 1);
    fs::remove_file(out_dir.join("notes.txt")).unwrap();

    // NPY trajectory, frames and a GIF inside the directory, then a plain CSV run over it:
    // nothing of the first run may be left to be mistaken for the second's.
    swarm_ok([
        "run",
        s(&seed),
        "--out",
        s(&out_dir),
        "--steps",
        "4",
        "--size",
        "64x64",
        "--trajectory-format",
        "npy",
        "--gif",
        s(&out_dir.join("anim.gif")),
        "-q",
    ]);
    swarm_ok(["plot", s(&out_dir), "-q"]);
    for f in [
        "trajectory.npy",
        "frames/frames.json",
        "anim.gif",
        "plot.png",
    ] {
        assert!(out_dir.join(f).exists(), "{f} missing after the first run");
    }
    swarm_ok([
        "run",
        s(&seed),
        "--out",
        s(&out_dir),
        "--steps",
        "3",
        "--no-frames",
        "--force",
        "-q",
    ]);
    let mut left: Vec<String> = fs::read_dir(&out_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    left.sort();
    assert_eq!(
        left,
        [".lock", "run.json", "scenario.ron", "trajectory.csv"]
    );
}

#[test]
fn file_outputs_are_replaced_only_with_force_and_never_inputs() {
    let dir = TempDir::new("hostile-files");
    let seed = scenario("seed_2b.ron");
    let copy = dir.write("scen.ron", fs::read(&seed).unwrap());
    let out_dir = dir.join("out");
    let gif = dir.write("anim.gif", "mine");
    let base = [
        "run",
        s(&copy),
        "--out",
        s(&out_dir),
        "--steps",
        "3",
        "--size",
        "64x64",
        "-q",
    ];
    let args = |extra: &[&str]| -> Vec<String> {
        base.iter().chain(extra).map(|a| a.to_string()).collect()
    };
    let with = |extra: &[&str]| swarm(args(extra));
    refused(&with(&["--gif", s(&gif)]), "--force");
    assert_eq!(fs::read_to_string(&gif).unwrap(), "mine");
    assert!(!out_dir.exists(), "a refused run created its directory");
    // The scenario itself is never an output, --force or not.
    let before = fs::read(&copy).unwrap();
    refused(&with(&["--gif", s(&copy), "--force"]), "never replaces");
    assert_eq!(fs::read(&copy).unwrap(), before);
    // With --force the user's file is replaced; a GIF inside a directory the run creates is
    // fine too.
    swarm_ok(args(&["--gif", s(&gif), "--force"]));
    assert_ne!(fs::read(&gif).unwrap(), b"mine");
    let fresh = dir.join("fresh");
    let mut a: Vec<&str> = base.to_vec();
    a[3] = s(&fresh);
    let inside = fresh.join("anim.gif");
    a.extend_from_slice(&["--gif", s(&inside)]);
    swarm_ok(a);
    assert!(inside.exists());

    // plot -o: an existing file needs --force, a run file is never replaced.
    let png = dir.write("plot.png", "mine");
    refused(
        &swarm(["plot", s(&out_dir), "-o", s(&png), "-q"]),
        "--force",
    );
    assert_eq!(fs::read_to_string(&png).unwrap(), "mine");
    let trajectory = out_dir.join("trajectory.csv");
    let before = fs::read(&trajectory).unwrap();
    refused(
        &swarm(["plot", s(&out_dir), "-o", s(&trajectory), "--force", "-q"]),
        "never replaces",
    );
    assert_eq!(fs::read(&trajectory).unwrap(), before);
    swarm_ok(["plot", s(&out_dir), "-o", s(&png), "--force", "-q"]);

    // sweep collect -o / --plot likewise.
    let sweep = tiny_sweep(&dir, "sw.ron", "1.0, 2.0");
    let sd = dir.join("sd");
    swarm_ok(["sweep", s(&sweep), "--out", s(&sd), "-q"]);
    let index = fs::read(sd.join("sweep.json")).unwrap();
    let res = swarm([
        "sweep",
        "collect",
        s(&sd),
        "-o",
        s(&sd.join("sweep.json")),
        "--force",
        "-q",
    ]);
    refused(&res, "never replaces");
    assert_eq!(fs::read(sd.join("sweep.json")).unwrap(), index);
    let res = swarm([
        "sweep",
        "collect",
        s(&sd),
        "--plot",
        s(&sd.join("runs/0/x.png")),
        "-q",
    ]);
    refused(&res, "inside the sweep's runs");
    let mine = dir.write("summary.csv", "mine");
    refused(
        &swarm(["sweep", "collect", s(&sd), "-o", s(&mine), "-q"]),
        "--force",
    );
    // collect's --threads takes 1 to 1024.
    refused(
        &swarm(["sweep", "collect", s(&sd), "--threads", "0", "-q"]),
        "--threads",
    );
    assert_eq!(fs::read_to_string(&mine).unwrap(), "mine");
}

#[test]
fn a_second_writer_is_refused_naming_the_first() {
    let dir = TempDir::new("hostile-lock");
    let out_dir = dir.join("r");
    let mut child = long_run(&out_dir, &[]);
    let pid = child.id().to_string();
    let resume = swarm(["resume", s(&out_dir), "-q"]);
    let again = swarm([
        "run",
        s(&scenario("swarm_1k.ron")),
        "--out",
        s(&out_dir),
        "--force",
        "--no-frames",
        "-q",
    ]);
    kill(&child, "-TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    refused(&resume, &format!("swarm process {pid}"));
    refused(&again, &format!("swarm process {pid}"));
    // Once the writer has gone, the lock is free.
    let mut resumed = spawn(["resume", s(&out_dir), "-q"]);
    wait_until("the resumed run", || status_of(&out_dir) == "running");
    kill(&resumed, "-TERM");
    assert_eq!(resumed.wait().unwrap().code(), Some(143));
    assert_eq!(status_of(&out_dir), "interrupted");
}

#[test]
fn the_job_script_carries_no_injected_command() {
    let dir = TempDir::new("hostile-slurm");
    // A newline in a Slurm value, from the sweep file or a flag, is refused before anything
    // is written.
    let sweep = tiny_sweep(&dir, "a.ron", "1.0");
    let text = fs::read_to_string(&sweep).unwrap();
    let bad = dir.write(
        "bad.ron",
        text.replacen(
            "(base:",
            "(slurm: (partition: \"debug\\ntouch /tmp/pwned\"), base:",
            1,
        ),
    );
    let out = swarm(["sweep", s(&bad), "--out", s(&dir.join("x")), "-q"]);
    refused(&out, "slurm.partition");
    for (flag, value) in [
        ("--partition", "a\nb"),
        ("--time", "10 && rm -rf ~"),
        ("--partition", "a b"),
    ] {
        let out = swarm([
            "sweep",
            s(&sweep),
            "--out",
            s(&dir.join("y")),
            "--slurm",
            flag,
            value,
            "-q",
        ]);
        refused(&out, flag);
        assert!(
            !dir.join("y").exists(),
            "a refused sweep wrote its directory"
        );
    }
}

#[test]
fn a_tampered_sweep_index_cannot_leave_the_sweep() {
    let dir = TempDir::new("hostile-index");
    let sweep = tiny_sweep(&dir, "a.ron", "1.0, 2.0, 3.0");
    let sd = dir.join("sd");
    swarm_ok(["sweep", s(&sweep), "--out", s(&sd), "-q"]);
    let good = fs::read_to_string(sd.join("sweep.json")).unwrap();
    let tasks = fs::read_to_string(sd.join("tasks.jsonl")).unwrap();
    // A task reads its own line of the task index: not sweep.json, not the other runs.
    fs::remove_file(sd.join("sweep.json")).unwrap();
    let lines: Vec<&str> = tasks.lines().collect();
    let garbled = format!(
        "{}\n{}\n{}\n{}\n",
        lines[0],
        lines[1],
        "x".repeat(lines[2].len()),
        lines[3]
    );
    fs::write(sd.join("tasks.jsonl"), &garbled).unwrap();
    fs::remove_dir_all(sd.join("runs/0")).unwrap();
    swarm_ok(["sweep-task", s(&sd), "--index", "0", "-q"]);
    assert_eq!(status_of(&sd.join("runs/0")), "complete");
    refused(
        &swarm(["sweep-task", s(&sd), "--index", "1", "-q"]),
        "run 1",
    );
    // A run sent outside the sweep is refused, and nothing is written there.
    // (Same length, so that the line offsets in tasks.idx still hold.)
    fs::write(
        sd.join("tasks.jsonl"),
        tasks.replace("\"runs/0\"", "\"../x00\""),
    )
    .unwrap();
    refused(
        &swarm(["sweep-task", s(&sd), "--index", "0", "-q"]),
        "runs[0].dir",
    );
    assert!(
        !dir.join("x00").exists(),
        "the task wrote outside the sweep"
    );
    fs::write(sd.join("tasks.jsonl"), &tasks).unwrap();
    // A shortened list of values makes collect refuse, not panic.
    let mut index: serde_json::Value = serde_json::from_str(&good).unwrap();
    index["runs"][1]["values"] = serde_json::json!([]);
    fs::write(sd.join("sweep.json"), index.to_string()).unwrap();
    refused(&swarm(["sweep", "collect", s(&sd), "-q"]), "values");
}

#[test]
fn a_sweep_may_vary_each_field_once() {
    let dir = TempDir::new("hostile-paths");
    for (a, b, why) in [
        ("vehicles[0].gain", "vehicles[0].gain", "repeats"),
        ("world", "world.boundary", "lies inside"),
        ("vehicles[0].pose", "vehicles[0]", "holds"),
    ] {
        let sweep = dir.write(
            "s.ron",
            format!(
                "(base: File(\"{}\"), parameters: [(path: \"{a}\", values: [1.0]), (path: \"{b}\", values: [2.0])])",
                s(&scenario("seed_2b.ron"))
            ),
        );
        refused(
            &swarm(["sweep", s(&sweep), "--out", s(&dir.join("o")), "-q"]),
            why,
        );
    }
}

#[test]
fn drawing_costs_are_bounded_by_the_image() {
    let dir = TempDir::new("hostile-draw");
    let world = |w: &str, h: &str, kinds: &str, kind: &str| {
        format!(
            "(steps: 2, seed: 0, world: (min: (x: 0.0, y: 0.0), max: (x: {w}, y: {h}), boundary: Torus),
              sources: [(position: (x: 0.0, y: 0.0), amplitude: 1.0, field: Gaussian(sigma: 0.1))],
              {kinds} vehicles: [(kind: \"{kind}\", pose: (x: 0.0, y: 0.0, theta: 0.0))],
              render: (width: 640, height: 480, decorations: true))"
        )
    };
    let custom = "kinds: [(name: \"big\", body_diameter: 50.0, sensors: [(position: (x: 25.0, y: 10.0), gain: 10.0), (position: (x: 25.0, y: -10.0), gain: 10.0)], wiring: [[0.0, 1.0], [1.0, 0.0]])],";
    for (name, text) in [
        ("tiny", world("0.001", "0.001", "", "2b")),
        ("thin", world("2.0", "1e-9", "", "2b")),
        ("big", world("2.0", "2.0", custom, "big")),
    ] {
        let path = dir.write(&format!("{name}.ron"), text);
        swarm_ok(["validate", s(&path)]);
        // Within 4 GiB of address space: these frames once asked for 4 to 8 GB, or panicked.
        let out = Command::new("sh")
            .args(["-c", "ulimit -v 4194304 && exec \"$0\" \"$@\""])
            .arg(env!("CARGO_BIN_EXE_swarm"))
            .args(["run", s(&path), "--out", s(&dir.join(name)), "-q"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{name}: {}", stderr(&out));
        assert_eq!(
            fs::read_dir(dir.join(name).join("frames")).unwrap().count(),
            4
        );
    }
}

#[test]
fn an_oversized_mutual_grid_is_refused_with_its_estimate() {
    let dir = TempDir::new("hostile-grid");
    let path = dir.write(
        "g.ron",
        "(steps: 3, seed: 0, world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Reflect),
          sources: [(position: (x: 1.0, y: 1.0), amplitude: 1.0, field: Gaussian(sigma: 4.0))],
          vehicles: [(kind: \"2b\", count: 10, carries: (amplitude: 1.0, field: Gaussian(sigma: 0.01)))],
          mutual: (method: Grid, cell: 0.001))",
    );
    refused(&swarm(["validate", s(&path)]), "kernel taps");
    let exact = dir.write(
        "e.ron",
        fs::read_to_string(&path)
            .unwrap()
            .replace("method: Grid, cell: 0.001", "method: Exact"),
    );
    swarm_ok(["run", s(&exact), "--out", s(&dir.join("e")), "-q"]);
}

#[test]
fn what_swarm_writes_it_reads_back() {
    let dir = TempDir::new("hostile-readback");
    let out_dir = dir.join("o");
    // A line break inside a --set value once split the copy's comment line.
    swarm_ok([
        "run",
        s(&scenario("seed_2b.ron")),
        "--out",
        s(&out_dir),
        "--set",
        "steps=\n5",
        "--no-frames",
        "-q",
    ]);
    let copy = out_dir.join("scenario.ron");
    swarm_ok(["validate", s(&copy)]);
    swarm_ok(["plot", s(&out_dir), "-q"]);
    let again = dir.join("again");
    swarm_ok(["run", s(&copy), "--out", s(&again), "--no-frames", "-q"]);
    assert_eq!(
        fs::read(out_dir.join("trajectory.csv")).unwrap(),
        fs::read(again.join("trajectory.csv")).unwrap()
    );
}

#[test]
fn a_checkpoint_resumes_only_its_own_run_and_trajectory() {
    let dir = TempDir::new("hostile-checkpoint");
    let (a, b) = (dir.join("a"), dir.join("b"));
    interrupted_run(&a, &[]);
    interrupted_run(&b, &[]);
    // Another run's checkpoint, of the same scenario, is refused.
    let b_own = fs::read(b.join("checkpoint.bin")).unwrap();
    fs::copy(a.join("checkpoint.bin"), b.join("checkpoint.bin")).unwrap();
    refused(&swarm(["resume", s(&b), "-q"]), "belongs to run");
    fs::write(b.join("checkpoint.bin"), b_own).unwrap();
    // A change early in the trajectory, before the checkpoint, is noticed.
    let path = a.join("trajectory.csv");
    let mut bytes = fs::read(&path).unwrap();
    let k = bytes.iter().position(|&c| c == b'.').unwrap() + 1;
    bytes[k] = if bytes[k] == b'1' { b'2' } else { b'1' };
    fs::write(&path, &bytes).unwrap();
    refused(
        &swarm(["resume", s(&a), "-q"]),
        "not the ones the checkpoint",
    );
    assert_eq!(
        fs::read(&path).unwrap(),
        bytes,
        "a refused resume changed the trajectory"
    );
}

#[test]
fn links_in_a_run_directory_are_never_written_through() {
    let dir = TempDir::new("hostile-links");
    let victim = dir.write("victim.txt", "precious");
    let r = dir.join("r");
    interrupted_run(&r, &[]);
    // A link where a temporary file goes is replaced, not followed.
    std::os::unix::fs::symlink(&victim, r.join(".run.json.tmp")).unwrap();
    let mut resumed = spawn(["resume", s(&r), "-q"]);
    wait_until("the resumed run", || status_of(&r) == "running");
    kill(&resumed, "-TERM");
    assert_eq!(resumed.wait().unwrap().code(), Some(143));
    assert_eq!(fs::read_to_string(&victim).unwrap(), "precious");
    // A link at the trajectory is refused, and its target left alone.
    fs::remove_file(r.join("trajectory.csv")).unwrap();
    std::os::unix::fs::symlink(&victim, r.join("trajectory.csv")).unwrap();
    refused(&swarm(["resume", s(&r), "-q"]), "symbolic link");
    assert_eq!(fs::read_to_string(&victim).unwrap(), "precious");
    // --force never removes or follows a link either.
    refused(
        &swarm([
            "run",
            s(&scenario("seed_2b.ron")),
            "--out",
            s(&r),
            "--force",
            "-q",
        ]),
        "trajectory.csv",
    );
    assert_eq!(fs::read_to_string(&victim).unwrap(), "precious");
}

#[test]
fn resume_checks_what_it_inherits() {
    let dir = TempDir::new("hostile-inherit");
    let r = dir.join("r");
    let gif_dir = dir.join("anims");
    fs::create_dir_all(&gif_dir).unwrap();
    let gif = gif_dir.join("a.gif");
    interrupted_run(
        &r,
        &["--frame-every", "10", "--size", "48x48", "--gif", s(&gif)],
    );
    // A frame listed before the checkpoint but deleted since.
    let frame = r.join("frames/frame_000001.png");
    let png = fs::read(&frame).unwrap();
    fs::remove_file(&frame).unwrap();
    refused(&swarm(["resume", s(&r), "-q"]), "frame_000001.png");
    fs::write(&frame, png).unwrap();
    // The GIF's directory gone: refused at once, not after the rest of the run.
    fs::remove_dir(&gif_dir).unwrap();
    refused(&swarm(["resume", s(&r), "-q"]), "no longer exists");
    // Special files are refused without reading or waiting on them.
    let ck = r.join("checkpoint.bin");
    let saved = fs::read(&ck).unwrap();
    fs::remove_file(&ck).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &ck).unwrap();
    refused(&swarm(["resume", s(&r), "-q"]), "not a regular file");
    fs::remove_file(&ck).unwrap();
    fs::write(&ck, saved).unwrap();
    let manifest = r.join("run.json");
    fs::remove_file(&manifest).unwrap();
    assert!(
        Command::new("mkfifo")
            .arg(&manifest)
            .status()
            .unwrap()
            .success()
    );
    let started = Instant::now();
    refused(&swarm(["resume", s(&r), "-q"]), "not a regular file");
    // plot needs no run.json, so it plots, without waiting on the FIFO.
    swarm_ok(["plot", s(&r), "-q"]);
    assert!(started.elapsed() < Duration::from_secs(60));
}

#[test]
fn signals_stop_what_is_going_and_leave_it_resumable() {
    let dir = TempDir::new("hostile-signals");
    // SIGTERM to a sweep reaches its runs, which checkpoint; none is left running.
    let sweep = dir.write(
        "long.ron",
        format!(
            "(base: File(\"{}\"), checkpoint_every: 20, record_every: 100,
              parameters: [(path: \"steps\", values: [1000000, 1000001])])",
            s(&scenario("swarm_1k.ron"))
        ),
    );
    let sd = dir.join("sd");
    let mut parent = spawn(["sweep", s(&sweep), "--out", s(&sd), "--jobs", "2", "-q"]);
    wait_until("both runs' checkpoints", || {
        (0..2).all(|k| sd.join(format!("runs/{k}/checkpoint.bin")).exists())
    });
    kill(&parent, "-TERM");
    assert_eq!(parent.wait().unwrap().code(), Some(143));
    for k in 0..2 {
        assert_eq!(
            status_of(&sd.join(format!("runs/{k}"))),
            "interrupted",
            "run {k}"
        );
    }

    // SIGTERM while a large world is still being built ends in a resumable run.
    let big = dir.join("big");
    let mut child = spawn([
        "run",
        s(&scenario("swarm_1k.ron")),
        "--out",
        s(&big),
        "--set",
        "vehicles[0].count=3000000",
        "--steps",
        "1000000",
        "--record-every",
        "1000000",
        "--no-frames",
        "-q",
    ]);
    wait_until("run.json", || big.join("run.json").exists());
    kill(&child, "-TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    assert_eq!(status_of(&big), "interrupted");
    assert!(big.join("checkpoint.bin").exists());

    // SIGINT while the GIF is being assembled stops it, and resume assembles it.
    let g = dir.join("g");
    let gif = dir.join("g.gif");
    let mut child = spawn([
        "run",
        s(&scenario("swarm_1k.ron")),
        "--out",
        s(&g),
        "--steps",
        "400",
        "--frame-every",
        "10",
        "--size",
        "1024x1024",
        "--gif",
        s(&gif),
        "-q",
    ]);
    let tmp = dir.join(".g.gif.tmp");
    wait_until("the GIF being assembled", || tmp.exists());
    kill(&child, "-INT");
    assert_eq!(child.wait().unwrap().code(), Some(130));
    assert_eq!(status_of(&g), "interrupted");
    assert!(!gif.exists() && !tmp.exists(), "a partial GIF was left");
    swarm_ok(["resume", s(&g), "-q"]);
    assert!(gif.exists());
    assert_eq!(status_of(&g), "complete");
}

#[test]
fn messages_say_what_is_wrong_briefly() {
    let dir = TempDir::new("hostile-messages");
    let seed = fs::read_to_string(scenario("seed_2b.ron")).unwrap();
    // A byte-order mark is not an error.
    let bom = dir.write("bom.ron", format!("\u{feff}{seed}"));
    swarm_ok(["validate", s(&bom)]);
    // A huge kind name is cut, and bidirectional controls are escaped.
    let name = format!("\u{202e}{}", "k".repeat(3 << 20));
    let long = dir.write("long.ron", seed.replace("\"2b\"", &format!("\"{name}\"")));
    let out = swarm(["validate", s(&long)]);
    refused(&out, "unknown kind");
    assert!(
        out.stderr.len() < 1000,
        "{} bytes of message",
        out.stderr.len()
    );
    assert!(!stderr(&out).contains('\u{202e}'));
    // A kind name that reads as a bad number gets a hint to quote it.
    let out = swarm([
        "validate",
        s(&scenario("seed_2b.ron")),
        "--set",
        "vehicles[0].kind=2a",
    ]);
    refused(&out, "in quotes");
    // The last line gives the wall time with the simulation's share.
    let out = swarm_ok([
        "run",
        s(&scenario("seed_2b.ron")),
        "--out",
        s(&dir.join("o")),
        "--no-frames",
    ]);
    assert!(
        stderr(&out).contains("of it simulating"),
        "{}",
        stderr(&out)
    );
    // Paths swarm cannot record are refused before anything is written.
    use std::os::unix::ffi::OsStrExt;
    let odd = dir.path().join(std::ffi::OsStr::from_bytes(b"out\xff"));
    let out = swarm([
        std::ffi::OsStr::new("run"),
        scenario("seed_2b.ron").as_os_str(),
        std::ffi::OsStr::new("--out"),
        odd.as_os_str(),
    ]);
    refused(&out, "UTF-8");
    assert!(!odd.exists());
}

#[test]
fn plot_and_collect_read_npy_runs() {
    let dir = TempDir::new("hostile-npy");
    let (c, n) = (dir.join("c"), dir.join("n"));
    let seed = scenario("seed_2b.ron");
    swarm_ok(["run", s(&seed), "--out", s(&c), "--no-frames", "-q"]);
    swarm_ok([
        "run",
        s(&seed),
        "--out",
        s(&n),
        "--no-frames",
        "--trajectory-format",
        "npy",
        "-q",
    ]);
    swarm_ok(["plot", s(&c), "-q"]);
    swarm_ok(["plot", s(&n), "-q"]);
    assert_eq!(
        fs::read(c.join("plot.png")).unwrap(),
        fs::read(n.join("plot.png")).unwrap()
    );
}

#[test]
fn limits_are_checked_before_anything_is_built_or_written() {
    let dir = TempDir::new("hostile-limits");
    let big = dir.join("big");
    // Under an address-space limit, as on a Slurm node, a world too large is refused with
    // the estimate instead of aborting halfway through building it.
    let out = Command::new("sh")
        .args(["-c", "ulimit -v 4194304 && exec \"$0\" \"$@\""])
        .arg(env!("CARGO_BIN_EXE_swarm"))
        .args([
            "run",
            s(&scenario("swarm_1k.ron")),
            "--set",
            "vehicles[0].count=50000000",
            "--steps",
            "1",
            "--no-frames",
            "--out",
            s(&big),
        ])
        .output()
        .unwrap();
    refused(&out, "of memory is available");
    assert!(!big.exists());
    // Outputs that cannot fit on the disk are refused with the estimate.
    let out = swarm([
        "run",
        s(&scenario("seed_2b.ron")),
        "--steps",
        "10000000",
        "--out",
        s(&big),
    ]);
    refused(&out, "--no-space-check");
    assert!(
        stderr(&out).contains("frames of 640x480"),
        "{}",
        stderr(&out)
    );
    assert!(!big.exists());
    // --max-vehicles counts single vehicles too.
    let zoo = scenario("zoo.ron");
    let out = swarm(["validate", s(&zoo)]);
    assert!(out.status.success());
    refused(
        &swarm(["run", s(&zoo), "--max-vehicles", "1", "--out", s(&big)]),
        "more than the limit of 1",
    );
    // A huge --record-ids range is checked against the scenario before it is expanded.
    let started = Instant::now();
    refused(
        &swarm([
            "run",
            s(&scenario("seed_2b.ron")),
            "--record-ids",
            "0-18000000000000000000",
            "--out",
            s(&big),
        ]),
        "does not exist",
    );
    assert!(started.elapsed() < Duration::from_secs(30));
    // A world whose size overflows f64 is refused when loaded, not run with infinities.
    refused(
        &swarm([
            "validate",
            s(&scenario("swarm_1k.ron")),
            "--set",
            "world.min.x=-1e308",
            "--set",
            "world.max.x=1e308",
        ]),
        "overflows",
    );
    // A file that is not a scenario is not echoed.
    let secret = dir.write("secret.txt", "hunter2 = 1\n");
    let sweep = dir.write(
        "s.ron",
        format!("(base: File(\"{}\"), parameters: [])", s(&secret)),
    );
    let out = swarm(["sweep", s(&sweep), "--out", s(&big)]);
    refused(&out, "expected `(`");
    assert!(!stderr(&out).contains("hunter2"), "{}", stderr(&out));
}
