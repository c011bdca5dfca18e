//! The typed errors a front end can match on, and the round trips of what swarm writes.

use std::path::PathBuf;

use swarm_core::Pose;
use swarm_study::{
    DirKind, DirLock, Error, Manifest, RunDir, RunStatus, Settings, Timings, TrajectoryFormat,
    TrajectoryWriter, check_own, read_trajectory,
};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swarm-study-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn manifest() -> Manifest {
    Manifest {
        swarm_version: "0.1.0".into(),
        run_id: "abc".into(),
        scenario_file: "s.ron".into(),
        scenario_sha256: "00".into(),
        settings: Settings {
            steps: 3,
            seed: 1,
            threads: 1,
            record_every: 1,
            overrides: vec![],
            precision: "f64".into(),
            simd: "baseline".into(),
        },
        agents: 2,
        status: RunStatus::Complete,
        frames: None,
        step: 3,
        error: None,
        contacts: None,
        timings: Timings::default(),
    }
}

#[test]
fn a_held_lock_is_refused_with_the_holders_pid() {
    let dir = scratch("lock");
    let _held = DirLock::acquire(&dir, "run directory").unwrap();
    match DirLock::acquire(&dir, "run directory") {
        Err(Error::Locked { pid, .. }) => assert_eq!(pid, Some(std::process::id())),
        other => panic!("expected Locked, got {other:?}"),
    }
}

#[test]
fn a_manifest_round_trips_and_damage_is_named() {
    let dir = scratch("manifest");
    let run = RunDir::new(&dir);
    assert!(matches!(
        run.manifest(),
        Err(Error::NotADir { kind: "run", .. })
    ));
    manifest().write(&dir).unwrap();
    assert!(run.is_complete());
    assert_eq!(run.manifest().unwrap().run_id, "abc");
    std::fs::write(run.manifest_path(), b"{\"status\": 3}").unwrap();
    let err = run.manifest().unwrap_err();
    assert!(matches!(err, Error::Damaged { .. }), "{err:?}");
    assert!(err.to_string().contains("run.json is damaged"), "{err}");
    assert!(!run.is_complete());
    // A directory where run.json should be is not read.
    std::fs::remove_file(run.manifest_path()).unwrap();
    std::fs::create_dir(run.manifest_path()).unwrap();
    match run.manifest() {
        Err(Error::NotADir { source, .. }) => {
            assert!(matches!(*source, Error::NotRegular { .. }), "{source:?}")
        }
        other => panic!("expected NotADir, got {other:?}"),
    }
}

#[test]
fn force_refuses_a_directory_holding_anything_swarm_did_not_write() {
    let dir = scratch("foreign");
    std::fs::write(dir.join("run.json"), b"{}").unwrap();
    check_own(&dir, DirKind::Run, &[], "output directory").unwrap();
    std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
    match check_own(&dir, DirKind::Run, &[], "output directory") {
        Err(Error::Foreign { entries, .. }) => assert_eq!(entries, vec![dir.join("notes.txt")]),
        other => panic!("expected Foreign, got {other:?}"),
    }
}

#[test]
fn both_trajectory_formats_read_back_what_was_written() {
    let poses = [
        Pose {
            position: glam::DVec2::new(0.25, 1.5),
            heading: 0.1,
        },
        Pose {
            position: glam::DVec2::new(1.0 / 3.0, 0.0),
            heading: -2.0,
        },
    ];
    for format in [TrajectoryFormat::Csv, TrajectoryFormat::Npy] {
        let dir = scratch(&format!("{format:?}"));
        let run = RunDir::new(&dir);
        let mut writer =
            TrajectoryWriter::create(&run.trajectory_path(format), format, None, 2, 2).unwrap();
        writer.record(0, &poses).unwrap();
        writer.record(5, &poses).unwrap();
        writer.sync().unwrap();
        let mut rows = Vec::new();
        read_trajectory(&run, 2, |r| rows.push((r.step, r.id, r.position, r.theta))).unwrap();
        let expected: Vec<_> = [0, 5]
            .iter()
            .flat_map(|&s| {
                poses
                    .iter()
                    .enumerate()
                    .map(move |(i, p)| (s, i, p.position, p.heading))
            })
            .collect();
        assert_eq!(rows, expected, "{format:?}");
        // An id beyond the scenario is an error naming the row.
        let err = read_trajectory(&run, 1, |_| {}).unwrap_err();
        assert!(matches!(err, Error::Row { .. }), "{err:?}");
    }
}
