//! The two precisions and the SIMD paths: f32 against f64 within the documented bounds, and
//! `swarm run` in either precision and on every path.

use swarm_core::{Boundary, Pose, Precision, SimdPath, Simulation};
use swarm_scenario::population::vehicle_world;

use crate::util::{TempDir, load_scenario, scenario, swarm_ok};

/// The largest coordinate or heading difference between two pose lists; on a torus of side
/// `period` coordinates are compared across the seam.
pub fn deviation(a: &[Pose], b: &[Pose], period: Option<f64>) -> f64 {
    let d = |u: f64, v: f64| {
        let e = (u - v).abs();
        period.map_or(e, |p| e.min(p - e))
    };
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            d(p.position.x, q.position.x)
                .max(d(p.position.y, q.position.y))
                .max((p.heading - q.heading).abs())
        })
        .fold(0.0, f64::max)
}

/// Per-vehicle deviations of f32 from f64 on 2,000 random 2a/2b vehicles among `sources`
/// lights on a torus: (largest one-step error over 100 steps, each step started from the same
/// f32-exact state in both precisions; the deviation of every vehicle after 100 steps).
fn f32_errors(sources: u32) -> (f64, Vec<f64>) {
    let (config, state) = vehicle_world(2_000, sources, Boundary::Torus, Precision::F64);
    let mut c32 = config.clone();
    c32.precision = Precision::F32;
    let mut wide = Simulation::new(config.clone(), state.clone());
    let mut narrow = Simulation::new(c32, state);
    assert_eq!(narrow.precision(), Precision::F32);
    let mut one_step: f64 = 0.0;
    for _ in 0..100 {
        let mut reference = Simulation::new(config.clone(), narrow.snapshot());
        reference.tick();
        wide.tick();
        narrow.tick();
        one_step = one_step.max(deviation(&narrow.poses(), &reference.poses(), Some(2.0)));
    }
    let (a, b) = (narrow.poses(), wide.poses());
    let mut each: Vec<f64> = (0..a.len())
        .map(|i| deviation(&a[i..=i], &b[i..=i], Some(2.0)))
        .collect();
    each.sort_by(f64::total_cmp);
    (one_step, each)
}

/// The bounds the README documents (README "f32 against f64"), measured by this test.
#[test]
fn f32_tracks_f64_within_the_documented_bounds() {
    // One step: a few f32 ulps of the largest coordinate or heading (headings reach tens of
    // radians); after 100 steps the median vehicle and the 90th percentile.
    for (sources, median_bound, p90_bound) in [(1, 1.5e-5, 1.2e-4), (16, 5e-6, 5e-5)] {
        let (one, each) = f32_errors(sources);
        let (median, p90) = (each[each.len() / 2], each[each.len() * 9 / 10]);
        eprintln!(
            "{sources} sources: one step {one:e}; after 100 steps median {median:e}, 90th percentile {p90:e}"
        );
        assert!(one <= 1e-5, "{sources} sources: one step {one:e}");
        assert!(
            median <= median_bound,
            "{sources} sources: median {median:e}"
        );
        assert!(
            p90 <= p90_bound,
            "{sources} sources: 90th percentile {p90:e}"
        );
    }
    // The seed's single vehicles over their 100 steps, in which a difference grows about
    // 1e5-fold.
    for (name, bound) in [("seed_2a", 6e-3), ("seed_2b", 6e-5)] {
        let s = load_scenario(name);
        let mut c32 = s.config.clone();
        c32.precision = Precision::F32;
        let mut wide = Simulation::new(s.config.clone(), s.initial_state());
        let mut narrow = Simulation::new(c32, s.initial_state());
        let mut worst: f64 = 0.0;
        for _ in 0..100 {
            wide.tick();
            narrow.tick();
            worst = worst.max(deviation(&narrow.poses(), &wide.poses(), None));
        }
        eprintln!("{name}: f32 against f64 over 100 steps {worst:e}");
        assert!(worst <= bound, "{name}: {worst:e}");
    }
}

/// On an x86-64 CI machine a SIMD comparison with one path would compare a run with itself;
/// `SWARM_ALLOW_ONE_SIMD_PATH=1` accepts a CPU that really has only the baseline.
pub fn simd_paths() -> Vec<SimdPath> {
    let paths = SimdPath::supported();
    if cfg!(target_arch = "x86_64") && std::env::var_os("SWARM_ALLOW_ONE_SIMD_PATH").is_none() {
        assert!(
            paths.len() >= 2,
            "this CPU runs only {paths:?}; set SWARM_ALLOW_ONE_SIMD_PATH=1 to accept that"
        );
    }
    paths
}

/// `swarm run --simd P` for every path this CPU runs: the same trajectory bytes, and
/// `run.json` names the path and the precision.
#[test]
fn run_records_its_path_and_every_path_writes_the_same_trajectory() {
    let dir = TempDir::new("simd");
    let mut first: Option<Vec<u8>> = None;
    for path in simd_paths() {
        let out = dir.join(path.name());
        swarm_ok([
            "run".as_ref(),
            scenario("swarm_1k.ron").as_os_str(),
            "--steps".as_ref(),
            "50".as_ref(),
            "--simd".as_ref(),
            path.name().as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
            "-q".as_ref(),
        ]);
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
        let settings = &manifest["settings"];
        assert_eq!(settings["simd"], path.name());
        assert_eq!(settings["precision"], "f64");
        let bytes = std::fs::read(out.join("trajectory.csv")).unwrap();
        match &first {
            None => first = Some(bytes),
            Some(b) => assert!(b == &bytes, "{path:?} wrote a different trajectory"),
        }
    }
}

/// A scenario selects f32, and every feature runs in it: noise, moving and switching sources,
/// point agents and carried sources.
#[test]
fn a_scenario_selects_f32_and_every_feature_runs_in_it() {
    let dir = TempDir::new("f32");
    for (name, extra) in [
        ("seed_2b", "seed=0"),
        ("zoo", "steps=200"),
        ("moving_light", "steps=200"),
        ("chase", "steps=100"),
        ("kind_2a", "noise=(sensor: 0.01, motor: 0.01)"),
    ] {
        let out = dir.join(name);
        swarm_ok([
            "run".as_ref(),
            scenario(&format!("{name}.ron")).as_os_str(),
            "--set".as_ref(),
            "precision=F32".as_ref(),
            "--set".as_ref(),
            extra.as_ref(),
            "--no-frames".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
            "-q".as_ref(),
        ]);
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
        assert_eq!(manifest["settings"]["precision"], "f32", "{name}");
        let rows = crate::util::read_trajectory(&out.join("trajectory.csv"));
        assert!(rows.len() > 10, "{name}");
        // Every recorded value is an f32 widened to f64, and the agents moved.
        for row in &rows {
            for v in [row.x, row.y, row.theta] {
                assert_eq!(f64::from(v as f32), v, "{name}: {v} is not an f32");
            }
        }
        let last = rows.last().unwrap();
        let start = rows.iter().find(|r| r.id == last.id).unwrap();
        assert!(
            (last.x, last.y) != (start.x, start.y),
            "{name} did not move"
        );
    }
}
