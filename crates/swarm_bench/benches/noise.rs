//! Noise on against noise off, `scenarios/swarm_100k.ron` on 2 threads: the two simulations
//! tick alternately in one process and the medians of their tick times are compared, so that
//! the machine's drift, which is larger than the effect, falls on both alike.
//!
//! `cargo bench -p swarm_bench --bench noise [-- THREADS TICKS]`

use std::time::Instant;

use swarm_core::Simulation;
use swarm_scenario::{Limits, Override, load};

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let threads: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(2);
    let ticks: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(600);
    swarm_core::init_compute_pool(threads);
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/swarm_100k.ron");
    let noisy = Override::parse("noise=(sensor: 0.01, motor: 0.01)").expect("a valid override");
    let (_, quiet) = load(&path, &[], Limits::default()).expect("the scenario loads");
    let (_, loud) = load(&path, &[noisy], Limits::default()).expect("the scenario loads");
    let mut off = Simulation::new(quiet.config.clone(), quiet.initial_state());
    let mut on = Simulation::new(loud.config.clone(), loud.initial_state());
    off.run(3);
    on.run(3);
    let (mut t_off, mut t_on) = (Vec::with_capacity(ticks), Vec::with_capacity(ticks));
    for _ in 0..ticks {
        let t = Instant::now();
        off.tick();
        t_off.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        on.tick();
        t_on.push(t.elapsed().as_secs_f64());
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (m_off, m_on) = (median(&mut t_off), median(&mut t_on));
    let n = quiet.n_agents as f64;
    println!(
        "{} vehicles, {threads} threads, {ticks} ticks each: noise off {:.3e} agent-steps/s, on {:.3e}, ratio {:.3}",
        quiet.n_agents,
        n / m_off,
        n / m_on,
        m_off / m_on
    );
}
