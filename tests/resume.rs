//! Checkpoints and `swarm resume`: an interrupted or killed run, resumed, ends byte for byte
//! where an uninterrupted run ends.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::util::{TempDir, kill, scenario, spawn, stderr, swarm, swarm_ok, wait_until};

/// The run every test here makes: 1,000 vehicles, trajectory every 10 steps, small frames
/// every 50 steps and a GIF of them.
fn run_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "run",
        scenario("swarm_1k.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "3000",
        "--record-every",
        "10",
        "--frame-every",
        "50",
        "--size",
        "96x96",
        "--gif",
        out.with_extension("gif").to_str().unwrap(),
        "-q",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn size(path: &Path) -> u64 {
    fs::metadata(path).map_or(0, |m| m.len())
}

/// Every output file of a run except its manifest (whose timings differ), by relative path.
fn outputs(out: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = vec![
        (
            PathBuf::from("trajectory.csv"),
            fs::read(out.join("trajectory.csv")).unwrap(),
        ),
        (
            PathBuf::from("scenario.ron"),
            fs::read(out.join("scenario.ron")).unwrap(),
        ),
        (
            PathBuf::from("animation.gif"),
            fs::read(out.with_extension("gif")).unwrap(),
        ),
    ];
    let mut names: Vec<_> = fs::read_dir(out.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    for name in names {
        files.push((
            Path::new("frames").join(&name),
            fs::read(out.join("frames").join(&name)).unwrap(),
        ));
    }
    files
}

fn assert_same(a: &Path, b: &Path) {
    let (fa, fb) = (outputs(a), outputs(b));
    let names = |f: &[(PathBuf, Vec<u8>)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb));
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{} differs after resuming", name.display());
    }
    assert!(fa.len() > 60, "only {} files compared", fa.len());
}

fn manifest(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&fs::read(out.join("run.json")).unwrap()).unwrap()
}

#[test]
fn sigint_then_resume_gives_the_uninterrupted_outputs() {
    let dir = TempDir::new("resume-int");
    let whole = dir.join("whole");
    swarm_ok(run_args(&whole, &[]));

    let cut = dir.join("cut");
    let mut child = spawn(run_args(&cut, &[]));
    wait_until("the run to get going", || {
        size(&cut.join("trajectory.csv")) > 300_000
    });
    kill(&child, "-INT");
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let m = manifest(&cut);
    assert_eq!(m["status"], "interrupted");
    let step = m["step"].as_u64().unwrap();
    assert!(step > 0 && step < 3000, "stopped at step {step}");
    assert!(cut.join("checkpoint.bin").exists());
    assert!(
        !cut.with_extension("gif").exists(),
        "an unfinished run wrote its animation"
    );

    let res = swarm_ok(["resume", cut.to_str().unwrap(), "-q"]);
    assert!(res.status.success());
    assert_eq!(manifest(&cut)["status"], "complete");
    assert!(
        !cut.join("checkpoint.bin").exists(),
        "a complete run keeps no checkpoint"
    );
    assert_same(&whole, &cut);

    // Resuming a complete run says so and succeeds.
    let res = swarm(["resume", cut.to_str().unwrap()]);
    assert_eq!(res.status.code(), Some(0));
    assert!(
        stderr(&res).contains("already complete"),
        "{}",
        stderr(&res)
    );
}

#[test]
fn a_killed_run_resumes_from_an_older_checkpoint() {
    let dir = TempDir::new("resume-kill");
    let whole = dir.join("whole");
    swarm_ok(run_args(&whole, &[]));

    let cut = dir.join("cut");
    let mut child = spawn(run_args(&cut, &["--checkpoint-every", "200"]));
    let checkpoint = cut.join("checkpoint.bin");
    wait_until("a checkpoint", || checkpoint.exists());
    // Let more output pile up after the checkpoint, then kill without warning.
    let at_checkpoint = size(&cut.join("trajectory.csv"));
    wait_until("output past the checkpoint", || {
        size(&cut.join("trajectory.csv")) > at_checkpoint + 200_000
    });
    kill(&child, "-KILL");
    let _ = child.wait();
    assert_eq!(manifest(&cut)["status"], "running");

    swarm_ok(["resume", cut.to_str().unwrap(), "--threads", "1", "-q"]);
    assert_same(&whole, &cut);
}

#[test]
fn damaged_or_mismatched_checkpoints_are_refused() {
    let dir = TempDir::new("resume-bad");
    let cut = dir.join("cut");
    let mut child = spawn(run_args(&cut, &[]));
    wait_until("the run to get going", || {
        size(&cut.join("trajectory.csv")) > 100_000
    });
    kill(&child, "-TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    let checkpoint = cut.join("checkpoint.bin");
    let good = fs::read(&checkpoint).unwrap();

    let mut bad = good.clone();
    let k = bad.len() / 2;
    bad[k] ^= 1;
    fs::write(&checkpoint, &bad).unwrap();
    let res = swarm(["resume", cut.to_str().unwrap()]);
    assert_eq!(res.status.code(), Some(2));
    assert!(stderr(&res).contains("damaged"), "{}", stderr(&res));

    fs::write(&checkpoint, &good[..good.len() - 7]).unwrap();
    let res = swarm(["resume", cut.to_str().unwrap()]);
    assert_eq!(res.status.code(), Some(2));
    assert!(stderr(&res).contains("damaged"), "{}", stderr(&res));

    fs::write(&checkpoint, &good).unwrap();
    let scenario_copy = cut.join("scenario.ron");
    let original = fs::read(&scenario_copy).unwrap();
    fs::write(
        &scenario_copy,
        [original.as_slice(), b"\n// edited\n"].concat(),
    )
    .unwrap();
    let res = swarm(["resume", cut.to_str().unwrap()]);
    assert_eq!(res.status.code(), Some(2));
    assert!(
        stderr(&res).contains("does not match the checkpoint"),
        "{}",
        stderr(&res)
    );

    // Restored, it resumes.
    fs::write(&scenario_copy, &original).unwrap();
    swarm_ok(["resume", cut.to_str().unwrap(), "-q"]);

    // Not a run directory at all.
    let res = swarm(["resume", dir.path().to_str().unwrap()]);
    assert_eq!(res.status.code(), Some(2));
}

#[test]
fn a_full_disk_stops_the_run_and_leaves_a_usable_checkpoint() {
    // A 600 KiB file system; where mounting is not allowed this test has nothing to check.
    let dir = TempDir::new("resume-full");
    let small = dir.join("small");
    fs::create_dir_all(&small).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=600k", "tmpfs"])
        .arg(&small)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("cannot mount a small tmpfs here: skipping the disk-full test");
        return;
    }
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _guard = Unmount(small.clone());

    let args = |out: &Path| {
        vec![
            "run".to_string(),
            scenario("swarm_1k.ron").to_str().unwrap().to_string(),
            "--out".to_string(),
            out.to_str().unwrap().to_string(),
            "--steps".to_string(),
            "400".to_string(),
            "--no-frames".to_string(),
            "--record-every".to_string(),
            "10".to_string(),
            "--checkpoint-every".to_string(),
            "20".to_string(),
            // The estimate would refuse this run up front; this test is of the disk filling.
            "--no-space-check".to_string(),
            "-q".to_string(),
        ]
    };
    let full = small.join("run");
    let res = swarm(args(&full));
    assert_eq!(res.status.code(), Some(2), "{}", stderr(&res));
    assert!(stderr(&res).contains("No space left"), "{}", stderr(&res));

    // The last complete checkpoint resumes, once the directory has room.
    let moved = dir.join("moved");
    let copy = Command::new("cp")
        .arg("-r")
        .arg(&full)
        .arg(&moved)
        .status()
        .unwrap();
    assert!(copy.success());
    let step = crate::resume::checkpoint_step(&moved);
    assert!(step >= 20, "checkpoint at step {step}");
    swarm_ok(["resume", moved.to_str().unwrap(), "-q"]);
    let whole = dir.join("whole");
    swarm_ok(args(&whole));
    assert!(
        fs::read(whole.join("trajectory.csv")).unwrap()
            == fs::read(moved.join("trajectory.csv")).unwrap(),
        "the resumed trajectory differs"
    );
}

/// The step `run.json` says outputs are complete to.
fn checkpoint_step(dir: &Path) -> u64 {
    manifest(dir)["step"].as_u64().unwrap()
}

/// An NPY run resumes to the same bytes as one never interrupted, as a CSV run does.
#[test]
fn an_npy_run_resumes_to_the_same_bytes() {
    let dir = TempDir::new("resume-npy");
    let npy = ["--trajectory-format", "npy", "--checkpoint-every", "20"];
    let cut = dir.join("cut");
    let mut child = spawn(run_args(&cut, &npy));
    wait_until("a checkpoint", || cut.join("checkpoint.bin").exists());
    kill(&child, "-TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    assert!(
        checkpoint_step(&cut) < 3000,
        "the run finished before the signal"
    );
    swarm_ok(["resume", cut.to_str().unwrap(), "-q"]);
    let whole = dir.join("whole");
    swarm_ok(run_args(&whole, &npy));
    assert!(
        fs::read(cut.join("trajectory.npy")).unwrap()
            == fs::read(whole.join("trajectory.npy")).unwrap(),
        "the resumed NPY trajectory differs"
    );
    swarm_ok(["plot", cut.to_str().unwrap(), "-q"]);
}

/// A run whose kinds delay their readings resumes to the same bytes: the readings' history
/// is part of the checkpoint.
#[test]
fn a_run_with_delayed_readings_resumes_to_the_same_bytes() {
    let dir = TempDir::new("resume-delay");
    let args = |out: &Path| -> Vec<String> {
        [
            "run",
            scenario("vehicles_as_data.ron").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--set",
            "steps=100000",
            "--record-every",
            "500",
            "--checkpoint-every",
            "1000",
            "--no-frames",
            "-q",
        ]
        .map(String::from)
        .to_vec()
    };
    let cut = dir.join("cut");
    let child = spawn(args(&cut));
    wait_until("a checkpoint", || cut.join("checkpoint.bin").exists());
    kill(&child, "-TERM");
    let mut child = child;
    assert_eq!(child.wait().unwrap().code(), Some(143));
    let stopped = checkpoint_step(&cut);
    assert!(stopped < 100_000, "the run finished before the signal");
    swarm_ok(["resume", cut.to_str().unwrap(), "-q"]);
    let whole = dir.join("whole");
    swarm_ok(args(&whole));
    assert!(
        fs::read(cut.join("trajectory.csv")).unwrap()
            == fs::read(whole.join("trajectory.csv")).unwrap(),
        "the resumed trajectory differs (stopped at step {stopped})"
    );
}
