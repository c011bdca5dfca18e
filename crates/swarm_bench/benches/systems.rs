#![allow(missing_docs)] // criterion_group! and criterion_main! generate undocumented functions.

//! Each phase of a tick on its own, whole ticks fused and split, in both precisions, and the
//! mutual-sensing and noise cases: `cargo bench -p swarm_bench`.
//!
//! Designed to test the per-vehicle cost of each system and of the fused kernel; dataset:
//! random 2a and 2b vehicles under the seed's light on a torus (`swarm_scenario::population::seed_world`),
//! 1,000 (one task, fixed costs show) and 100,000 (the task pool, bandwidth shows) of them;
//! each measures one run of the system over every vehicle, parallelism inside the system.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use swarm_core::{Boundary, Precision, SimSystems, Simulation};
use swarm_scenario::population::vehicle_sim;

/// One bench world: a simulation warmed up by two ticks.
struct World {
    sim: Simulation,
}

impl World {
    fn new(n_agents: u64, precision: Precision) -> Self {
        let mut sim = vehicle_sim(n_agents, 1, Boundary::Torus, precision);
        sim.run(2);
        World { sim }
    }

    #[inline(never)]
    fn run_set(&mut self, set: SimSystems) {
        self.sim.run_set(set);
    }

    #[inline(never)]
    fn tick(&mut self) {
        self.sim.tick();
    }
}

const SIZES: [u64; 2] = [1_000, 100_000];

fn phases(c: &mut Criterion) {
    for (name, set) in [
        ("stimuli", SimSystems::Stimuli),
        ("sense", SimSystems::Sense),
        ("act", SimSystems::Act),
        ("integrate", SimSystems::Integrate),
        ("boundary", SimSystems::Boundary),
        ("extract", SimSystems::Extract),
    ] {
        let mut group = c.benchmark_group(format!("phase/{name}"));
        for n in SIZES {
            let mut world = World::new(n, Precision::F64);
            group.throughput(Throughput::Elements(n));
            group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
                b.iter(|| world.run_set(set))
            });
        }
        group.finish();
    }
}

fn ticks(c: &mut Criterion) {
    for (name, precision, split) in [
        ("tick/f64", Precision::F64, false),
        ("tick/f32", Precision::F32, false),
        ("tick_split/f64", Precision::F64, true),
    ] {
        let mut group = c.benchmark_group(name);
        for n in SIZES {
            let mut world = World::new(n, precision);
            if split {
                world.sim.split_phases();
            }
            group.throughput(Throughput::Elements(n));
            group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
                b.iter(|| world.tick())
            });
        }
        group.finish();
    }
}

/// The scenario files of the mutual-sensing target (100,000 vehicles, each carrying
/// exp(−100 d²), read through the grid) and of noise on 100,000 vehicles.
fn scenarios(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    for (name, file, set) in [
        ("mutual/tick", "mutual_100k.ron", vec![]),
        (
            "noise/tick",
            "swarm_100k.ron",
            vec!["noise=(sensor: 0.01, motor: 0.01)"],
        ),
    ] {
        let overrides: Vec<swarm_scenario::Override> = set
            .iter()
            .map(|s| swarm_scenario::Override::parse(s).expect("a valid override"))
            .collect();
        let (_, scenario) = swarm_scenario::load(
            &root.join(file),
            &overrides,
            swarm_scenario::Limits::default(),
        )
        .expect("the scenario loads");
        let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());
        let mut group = c.benchmark_group(name);
        group.throughput(Throughput::Elements(scenario.n_agents));
        group.bench_function(BenchmarkId::from_parameter(scenario.n_agents), |b| {
            b.iter(|| sim.tick())
        });
        group.finish();
    }
}

criterion_group!(benches, phases, ticks, scenarios);
criterion_main!(benches);
