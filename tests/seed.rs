//! The seed's programs, reproduced against goldens from `tests/reference/seed.py`.

use crate::util::{TempDir, read_trajectory, root, scenario, swarm_ok};

fn max_deviation(name: &str) -> (usize, f64) {
    let dir = TempDir::new(name);
    let out = dir.join("out");
    swarm_ok([
        "run".as_ref(),
        scenario(&format!("{name}.ron")).as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "-q".as_ref(),
    ]);
    let ours = read_trajectory(&out.join("trajectory.csv"));
    let golden = read_trajectory(&root().join("tests/data/seed").join(format!("{name}.csv")));
    assert_eq!(ours.len(), golden.len(), "{name}: row count");
    let mut worst: f64 = 0.0;
    for (a, b) in ours.iter().zip(&golden) {
        assert_eq!((a.step, a.id), (b.step, b.id));
        worst = worst
            .max((a.x - b.x).abs())
            .max((a.y - b.y).abs())
            .max((a.theta - b.theta).abs());
    }
    (ours.len(), worst)
}

#[test]
fn seed_2b_matches_the_reference_to_1e_9() {
    let (rows, worst) = max_deviation("seed_2b");
    assert_eq!(rows, 101);
    assert!(worst <= 1e-9, "largest deviation {worst:e}");
}

#[test]
fn seed_2a_matches_the_reference_to_1e_9() {
    let (rows, worst) = max_deviation("seed_2a");
    assert_eq!(rows, 101);
    assert!(worst <= 1e-9, "largest deviation {worst:e}");
}

#[test]
fn seed_gradient_matches_the_reference_to_1e_12() {
    let (rows, worst) = max_deviation("seed_gradient");
    assert_eq!(rows, 500);
    assert!(worst <= 1e-12, "largest deviation {worst:e}");
}

#[test]
fn point_agent_writes_theta_zero_and_stays_on_the_axis() {
    let dir = TempDir::new("gradient-axis");
    let out = dir.join("out");
    swarm_ok([
        "run".as_ref(),
        scenario("seed_gradient.ron").as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "-q".as_ref(),
    ]);
    let rows = read_trajectory(&out.join("trajectory.csv"));
    assert!(rows.iter().all(|r| r.theta == 0.0 && r.y == 0.0));
    let last = rows.last().unwrap();
    assert!(
        (last.x - 0.5).abs() < 0.05,
        "the agent climbs to the source at 0.5, ended at {}",
        last.x
    );
}
