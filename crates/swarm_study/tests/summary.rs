//! `sweep collect`'s metrics read a run's trajectory in either format to the same numbers.

use std::path::Path;

use swarm_core::Pose;
use swarm_study::{Metrics, RunDir, TrajectoryFormat, TrajectoryWriter};

#[test]
fn metrics_are_the_same_from_csv_and_npy() {
    let text =
        "(steps: 2, seed: 0, sources: [(position: (x: 1.0, y: 1.0), field: Gaussian(sigma: 1.0))],
                 vehicles: [(kind: \"2a\", pose: (x: 0.5, y: 0.5, theta: 0.0)),
                            (kind: \"2b\", pose: (x: 1.5, y: 1.2, theta: 1.0))])";
    let path = Path::new("two.ron");
    let raw = swarm_scenario::parse_scenario(path, text.as_bytes()).unwrap();
    let scenario = swarm_scenario::validate(path, raw, swarm_scenario::Limits::default()).unwrap();
    let pose = |x: f64, y: f64| Pose {
        position: glam::DVec2::new(x, y),
        heading: 0.0,
    };
    let steps = [
        [pose(0.5, 0.5), pose(1.5, 1.2)],
        [pose(0.6, 0.55), pose(1.4, 1.1)],
        [pose(0.75, 0.6), pose(1.2, 1.05)],
    ];
    let mut got = Vec::new();
    for format in [TrajectoryFormat::Csv, TrajectoryFormat::Npy] {
        let dir = std::env::temp_dir().join(format!(
            "swarm-study-metrics-{format:?}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let run = RunDir::new(&dir);
        let mut writer =
            TrajectoryWriter::create(&run.trajectory_path(format), format, None, 3, 2).unwrap();
        for (step, poses) in steps.iter().enumerate() {
            writer.record(step as u64, poses).unwrap();
        }
        writer.sync().unwrap();
        got.push(Metrics::of_run(&run, &scenario, 0.4).unwrap());
    }
    assert_eq!(got[0], got[1]);
    let m = got[0];
    // The vehicles end 0.4717 and 0.2062 from the light; one of six records is nearer than 0.4.
    let finals =
        (0.25f64.powi(2) + 0.4f64.powi(2)).sqrt() + (0.2f64.powi(2) + 0.05f64.powi(2)).sqrt();
    assert!((m.final_distance - finals / 2.0).abs() < 1e-12, "{m:?}");
    assert!((m.time_near - 1.0 / 6.0).abs() < 1e-12, "{m:?}");
    assert!(
        m.mean_speed > 0.0 && m.mean_distance > m.final_distance,
        "{m:?}"
    );
}
