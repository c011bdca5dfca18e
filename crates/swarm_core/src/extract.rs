//! Extraction: the world's agents copied out as plain data, ordered by [`AgentId`], for the
//! writers and renderers that must never touch the simulation.

use bevy_ecs::prelude::*;

use crate::components::{
    AgentBody, AgentId, GradientFollower, Heading, KindIndex, NextAgentId, Pose, Position,
};
use crate::config::SimClock;
use crate::lanes::Real;

/// Every living agent at the step [`Extracted::step`], in [`AgentId`] order: what the extract
/// schedule ([`crate::SimSystems::Extract`]) writes and outputs read.
#[derive(Resource, Clone, Debug, Default)]
pub struct Extracted {
    /// The step the copy shows: ticks completed.
    pub step: u64,
    /// Each agent's id, increasing.
    pub ids: Vec<AgentId>,
    /// What each agent is.
    pub bodies: Vec<AgentBody>,
    /// Where each agent is; point agents face 0.
    pub poses: Vec<Pose>,
    /// Scratch: which ids are alive.
    present: Vec<bool>,
}

/// Copies every agent into [`Extracted`], in id order.
///
/// Each agent is written to the slot of its id, which orders the copy in time linear in the
/// ids given out, whatever order the tables hold the agents in; when ids have been freed by
/// despawns, the free slots are then squeezed out.
#[expect(clippy::type_complexity, reason = "the query names every column")]
pub(crate) fn extract_agents<F: Real>(
    clock: Res<SimClock>,
    next: Res<NextAgentId>,
    mut out: ResMut<Extracted>,
    agents: Query<(
        &AgentId,
        &Position<F>,
        Option<&Heading<F>>,
        Option<&KindIndex>,
        Option<&GradientFollower>,
    )>,
) {
    let out = &mut *out;
    out.step = clock.step;
    let slots = next.0 as usize;
    let placeholder = AgentBody::Vehicle(KindIndex(0));
    out.bodies.clear();
    out.bodies.resize(slots, placeholder);
    out.poses.clear();
    out.poses.resize(slots, Pose::default());
    out.present.clear();
    out.present.resize(slots, false);
    for (id, p, heading, kind, follower) in &agents {
        let body = match (kind, follower) {
            (Some(k), _) => AgentBody::Vehicle(*k),
            (None, Some(f)) => AgentBody::Gradient(*f),
            (None, None) => continue,
        };
        let slot = id.0 as usize;
        out.bodies[slot] = body;
        out.poses[slot] = Pose {
            position: glam::DVec2::new(p.x.to_f64(), p.y.to_f64()),
            heading: heading.map_or(0.0, |h| h.0.to_f64()),
        };
        out.present[slot] = true;
    }
    out.ids.clear();
    if out.present.iter().all(|&p| p) {
        out.ids.extend((0..slots as u32).map(AgentId));
        return;
    }
    let mut kept = 0;
    for slot in 0..slots {
        if out.present[slot] {
            out.ids.push(AgentId(slot as u32));
            out.bodies[kept] = out.bodies[slot];
            out.poses[kept] = out.poses[slot];
            kept += 1;
        }
    }
    out.bodies.truncate(kept);
    out.poses.truncate(kept);
}
