//! Sensor-to-motor delay: a kind with `delay` K drives its motors with the readings of K
//! steps earlier, and with zero readings before the first.
//!
//! The readings' history is state: [`DelayLines`] holds, per delayed vehicle, the last K
//! rows of readings as a ring, and [`crate::SimState::delays`] carries it through snapshots
//! and checkpoints. [`delay_readings`] runs in [`crate::SimSystems::Sense`] after the
//! sensing, one vehicle at a time and independent of every other, so it depends neither on
//! the thread count nor on storage order. A simulation with a delayed kind runs its phases
//! split, so that the delay sits between sensing and acting.

use std::collections::BTreeMap;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::components::{AgentId, KindIndex, SensorReadings};
use crate::config::{SimClock, VehicleKinds};
use crate::lanes::Real;

/// One delayed vehicle's history, as plain data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DelayState {
    /// The vehicle.
    pub id: AgentId,
    /// Which row of `past` is the oldest, and next to be read.
    pub next: u32,
    /// The last K rows of readings, `sensors` values each, as a ring (exactly, in f64).
    pub past: Vec<f64>,
}

/// The history of one vehicle in the working precision.
#[derive(Clone, Debug)]
struct Line<F> {
    next: usize,
    past: Vec<F>,
    /// The step it was last used at; lines of despawned vehicles are dropped.
    seen: u64,
}

/// Every delayed vehicle's history, by id.
#[derive(Resource, Clone, Debug)]
pub struct DelayLines<F: Real> {
    lines: BTreeMap<AgentId, Line<F>>,
}

impl<F: Real> DelayLines<F> {
    /// The lines of `states`.
    pub(crate) fn from_states(states: &[DelayState], step: u64) -> Self {
        DelayLines {
            lines: states
                .iter()
                .map(|s| {
                    let line = Line {
                        next: s.next as usize,
                        past: s.past.iter().map(|&v| F::from_f64(v)).collect(),
                        seen: step,
                    };
                    (s.id, line)
                })
                .collect(),
        }
    }

    /// The lines as plain data, in id order.
    pub(crate) fn states(&self) -> Vec<DelayState> {
        self.lines
            .iter()
            .map(|(id, l)| DelayState {
                id: *id,
                next: l.next as u32,
                past: l.past.iter().map(|v| v.to_f64()).collect(),
            })
            .collect()
    }
}

/// Whether any kind delays its readings.
pub(crate) fn any_delay(kinds: &VehicleKinds) -> bool {
    kinds.0.iter().any(|k| k.delay > 0)
}

/// Replaces each delayed vehicle's readings by those of `delay` steps earlier (zeros before
/// the first), and keeps this step's in its line.
pub(crate) fn delay_readings<F: Real, const S: usize>(
    kinds: Res<VehicleKinds>,
    clock: Res<SimClock>,
    mut lines: ResMut<DelayLines<F>>,
    mut vehicles: Query<(&AgentId, &KindIndex, &mut SensorReadings<F, S>)>,
) {
    if !any_delay(&kinds) {
        return;
    }
    let step = clock.step;
    for (id, kind, mut readings) in &mut vehicles {
        let k = kinds.0[usize::from(kind.0)].delay as usize;
        if k == 0 {
            continue;
        }
        let line = lines.lines.entry(*id).or_insert_with(|| Line {
            next: 0,
            past: vec![F::ZERO; k * S],
            seen: step,
        });
        if line.past.len() != k * S {
            // The kind's delay changed: the history starts again from zeros.
            *line = Line {
                next: 0,
                past: vec![F::ZERO; k * S],
                seen: step,
            };
        }
        line.seen = step;
        let row = &mut line.past[line.next * S..(line.next + 1) * S];
        for (old, now) in row.iter_mut().zip(readings.0.iter_mut()) {
            std::mem::swap(old, now);
        }
        line.next = (line.next + 1) % k;
    }
    // Vehicles that were despawned leave no line behind.
    lines.lines.retain(|_, l| l.seen == step);
}
