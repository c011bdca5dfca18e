#![allow(missing_docs)] // criterion_group! and criterion_main! generate undocumented functions.

//! Each system of a tick on its own, over 1,000 and 100,000 vehicles, a whole tick, and a
//! tick of the mutual-sensing case (`scenarios/mutual_100k.ron`): `cargo bench -p swarm_bench`.

use bevy_ecs::schedule::{IntoScheduleConfigs, Schedule, ScheduleLabel, SingleThreadedExecutor};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use swarm_bench::{seed_world, vehicle_world};
use swarm_core::lanes::{SimdPath, with_path};
use swarm_core::packed::{
    PackedModel, VehiclePack, drive_pack, integrate_pack, sense_pack, wrap_pack,
};
use swarm_core::{Boundary, Precision, Simulation};

#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
struct One;

fn bench_system<M>(
    c: &mut Criterion,
    name: &str,
    system: impl IntoScheduleConfigs<bevy_ecs::system::ScheduleSystem, M> + Clone,
) {
    let mut group = c.benchmark_group(name);
    for n in [1_000u64, 100_000] {
        let (config, state) = vehicle_world(n, 1, Boundary::Torus, Precision::F64);
        let mut sim = Simulation::new_general(config, state);
        sim.run(2);
        let mut schedule = Schedule::new(One);
        schedule.set_executor(SingleThreadedExecutor::new());
        schedule.add_systems(system.clone());
        group.throughput(Throughput::Elements(n));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| schedule.run(sim.world_mut()));
        });
    }
    group.finish();
}

/// One phase of the packed kernel over every pack, f64, on the detected SIMD path.
fn bench_phase(
    c: &mut Criterion,
    name: &str,
    phase: impl Fn(&PackedModel<f64>, &mut VehiclePack<f64>) + Copy,
) {
    let mut group = c.benchmark_group(name);
    let path = SimdPath::detect();
    for n in [1_000u64, 100_000] {
        let mut sim = seed_world(n);
        sim.run(2);
        let world = sim.world_mut();
        let model = world.resource::<PackedModel<f64>>().clone();
        let mut packs: Vec<VehiclePack<f64>> = world
            .query::<&VehiclePack<f64>>()
            .iter(world)
            .cloned()
            .collect();
        group.throughput(Throughput::Elements(n));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                with_path(path, || {
                    for pack in &mut packs {
                        phase(&model, pack);
                    }
                })
            });
        });
    }
    group.finish();
}

fn systems(c: &mut Criterion) {
    bench_system(c, "general/sense", swarm_core::sense_light);
    bench_system(c, "general/drive", swarm_core::drive_motors);
    bench_system(c, "general/integrate", swarm_core::integrate_kinematics);
    bench_system(c, "general/boundary", swarm_core::wrap_positions);
    bench_phase(c, "packed/sense", |m, p| {
        std::hint::black_box(sense_pack(m, p, None));
    });
    // Drive from fixed readings, so that only the wiring is timed.
    bench_phase(c, "packed/drive", |m, p| {
        let readings = std::hint::black_box([[0.5; 64]; swarm_core::MAX_SENSORS]);
        std::hint::black_box(drive_pack(m, p.kind, &readings));
    });
    bench_phase(c, "packed/integrate", |m, p| {
        let wheels = [[0.1; 64], [0.2; 64]];
        integrate_pack(m, p, &wheels);
    });
    bench_phase(c, "packed/boundary", wrap_pack);
    // The mutual-sensing benchmark case: 100,000 vehicles, each carrying exp(-100 d^2),
    // sensed through the grid.
    let mut group = c.benchmark_group("mutual/tick");
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/mutual_100k.ron");
    let (_, scenario) = swarm_scenario::load(&path, &[], swarm_scenario::Limits::default())
        .expect("scenarios/mutual_100k.ron loads");
    let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());
    group.throughput(Throughput::Elements(scenario.n_agents));
    group.bench_function(BenchmarkId::from_parameter(scenario.n_agents), |b| {
        b.iter(|| sim.tick())
    });
    group.finish();
    let mut group = c.benchmark_group("tick");
    for n in [1_000u64, 100_000] {
        let mut sim = seed_world(n);
        group.throughput(Throughput::Elements(n));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| sim.tick())
        });
    }
    group.finish();
}

criterion_group!(benches, systems);
criterion_main!(benches);
