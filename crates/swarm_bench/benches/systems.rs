#![allow(missing_docs)] // criterion_group! and criterion_main! generate undocumented functions.

//! Each system of a tick on its own, over 1,000 and 100,000 vehicles:
//! `cargo bench -p swarm_bench`.

use bevy_ecs::schedule::{IntoScheduleConfigs, Schedule, ScheduleLabel, SingleThreadedExecutor};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use swarm_bench::seed_world;

#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
struct One;

fn bench_system<M>(
    c: &mut Criterion,
    name: &str,
    system: impl IntoScheduleConfigs<bevy_ecs::system::ScheduleSystem, M> + Clone,
) {
    let mut group = c.benchmark_group(name);
    for n in [1_000u64, 100_000] {
        let mut sim = seed_world(n);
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

fn systems(c: &mut Criterion) {
    bench_system(c, "sense", swarm_core::sense_light);
    bench_system(c, "drive", swarm_core::drive_motors);
    bench_system(c, "integrate", swarm_core::integrate_kinematics);
    bench_system(c, "boundary", swarm_core::wrap_positions);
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
