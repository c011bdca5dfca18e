//! Validation: a [`RawScenario`] becomes a [`Scenario`] that can build a world.

use std::path::Path;

use glam::DVec2;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use swarm_core::{
    AgentBody, AgentState, Connection, Emission, FieldShape, KindIndex, MAX_SENSORS, Motion,
    MotorLimits, MutualSettings, N_MOTORS, NoiseSettings, Pose, Precision, Response, SensorSpec,
    SimConfig, SimState, Source, Sources, VehicleKinds, VehicleParams, WorldBounds, splitmix64,
};
use swarm_core::{BodySettings, Boundary, ContactSettings, ObstacleShape};

use crate::error::ScenarioError;
use crate::kinds::{KIND_NAMES, KindPreset, preset};
use crate::raw::{RawKind, RawMotion, RawPoint, RawRender, RawScenario, RawVehicles};
use crate::spacing::Placed;

/// The default limit on the number of vehicles in one scenario.
pub const DEFAULT_MAX_VEHICLES: u64 = 100_000_000;

/// The most steps one run may ask for.
pub const MAX_STEPS: u64 = 1_000_000_000_000;

/// The estimated memory one vehicle needs while a run is built and runs: its plain-data state
/// while the world is built, its entity (components, change ticks and bevy's bookkeeping:
/// about 200 bytes in f64, measured by `swarm bench`), and its share of the extracted copy
/// and the pose buffer that outputs read.
pub const ESTIMATED_BYTES_PER_VEHICLE: u64 = (std::mem::size_of::<AgentState>()
    + 210
    + std::mem::size_of::<swarm_core::AgentBody>()
    + 2 * std::mem::size_of::<Pose>()
    + 8) as u64;

/// The longest sensor-to-motor delay, in steps.
pub const MAX_DELAY: u32 = 1000;

/// Limits a scenario is checked against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// The most vehicles allowed.
    pub max_vehicles: u64,
    /// Memory available to the run, in bytes, when known.
    pub available_memory: Option<u64>,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_vehicles: DEFAULT_MAX_VEHICLES,
            available_memory: None,
        }
    }
}

/// One entry of the scenario's vehicle list, validated.
#[derive(Clone, Debug, PartialEq)]
enum Placement {
    Single(Pose),
    Group {
        count: u64,
        min: DVec2,
        max: DVec2,
        heading: Option<f64>,
    },
}

impl Placement {
    /// The agents it places: one for a single pose, `count` for a group.
    fn count(&self) -> u64 {
        match *self {
            Placement::Single(_) => 1,
            Placement::Group { count, .. } => count,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
struct Entry {
    body: AgentBody,
    placement: Placement,
}

/// A validated scenario, ready to build a simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The scenario as written (after overrides).
    pub raw: RawScenario,
    /// The fixed part of the simulation.
    pub config: SimConfig,
    /// The total number of agents.
    pub n_agents: u64,
    entries: Vec<Entry>,
}

impl Scenario {
    /// The number of updates to run.
    pub fn steps(&self) -> u64 {
        self.raw.steps
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.raw.seed
    }

    /// The same scenario under another seed: what `--set seed=…` gives. The seed draws the
    /// groups' placement, so with obstacles it is checked again: an error, naming `path`,
    /// when a group vehicle finds no spot clear of them (the one check a seed can fail).
    pub fn with_seed(&self, path: &Path, seed: u64) -> Result<Scenario, ScenarioError> {
        let mut scenario = self.clone();
        scenario.raw.seed = seed;
        scenario.config.noise.seed = seed;
        scenario.check_obstacles(&Checker { path })?;
        Ok(scenario)
    }

    /// The render settings the scenario carries.
    pub fn render(&self) -> RawRender {
        self.raw.render.unwrap_or_default()
    }

    /// The ids of the agents entry `entry` of `vehicles` places: one for a single pose, `count`
    /// consecutive ones for a group; `None` past the last entry.
    pub fn entry_ids(&self, entry: usize) -> Option<std::ops::Range<u32>> {
        self.entry_agents().nth(entry).map(|(ids, _)| ids)
    }

    /// Each entry of `vehicles` in order, with the ids of the agents it places (as
    /// [`Scenario::entry_ids`]) and their body: one pass over the entries.
    pub fn entry_agents(&self) -> impl Iterator<Item = (std::ops::Range<u32>, AgentBody)> + '_ {
        self.numbered()
            .map(|(first, e)| (first..first + e.placement.count() as u32, e.body))
    }

    /// Every agent's body, in id order, without placing them: what [`Scenario::initial_state`]
    /// gives the agents, at none of its cost.
    pub fn agent_bodies(&self) -> impl Iterator<Item = AgentBody> + '_ {
        self.entries
            .iter()
            .flat_map(|e| std::iter::repeat_n(e.body, e.placement.count() as usize))
    }

    /// Each entry with the id of the first agent it places.
    fn numbered(&self) -> impl Iterator<Item = (u32, &Entry)> {
        self.entries.iter().scan(0u32, |next, e| {
            let first = *next;
            // Agent ids are `u32`, as in `initial_state`.
            *next = next.wrapping_add(e.placement.count() as u32);
            Some((first, e))
        })
    }

    /// The initial state: single vehicles at their poses, groups placed from the seed, numbered
    /// in scenario order.
    ///
    /// Each agent of a group draws from its own random stream, keyed by the seed and its id,
    /// again while its body would touch an obstacle. Without contacts (or with
    /// `contacts.overlapping_start`) its pose depends on nothing else, so placement does not
    /// depend on the order or threads it is computed with. With contacts, a group's vehicle
    /// also draws again while its body would overlap one placed before it (every single
    /// vehicle, then the groups' vehicles in id order) or cross a wall; one that finds no
    /// such spot in [`MAX_PLACEMENT_DRAWS`] draws takes its first draw clear of the
    /// obstacles and starts overlapping, for the contacts to part. Validation refuses groups
    /// dense enough for that to be likely ([`MAX_START_AREA_FRACTION`]).
    pub fn initial_state(&self) -> SimState {
        self.initial_state_with_report().0
    }

    /// [`Scenario::initial_state`], and how many vehicles found no room apart.
    pub fn initial_state_with_report(&self) -> (SimState, PlacementReport) {
        let placed = self.place(true, false);
        let state = SimState {
            step: 0,
            next_id: placed.agents.len() as u32,
            agents: placed.agents,
            delays: Vec::new(),
        };
        let report = PlacementReport {
            overlapping: placed.overlapping,
        };
        (state, report)
    }
}

/// What placing a scenario's vehicles found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PlacementReport {
    /// Group vehicles that, with contacts starting bodies apart, found no spot clear of the
    /// bodies placed before them (and the walls) in [`MAX_PLACEMENT_DRAWS`] draws, and so
    /// start overlapping for the contacts to part.
    pub overlapping: u64,
}

impl PlacementReport {
    /// What to warn of, if any vehicle starts overlapping: the one wording `swarm run` and
    /// the Python package print.
    pub fn warning(&self) -> Option<String> {
        (self.overlapping > 0).then(|| {
            format!(
                "{} vehicles found no spot clear of the others in {MAX_PLACEMENT_DRAWS} draws and start overlapping; the contacts part them",
                self.overlapping
            )
        })
    }
}

/// What [`Scenario::place`] gives.
struct Placing {
    /// Every agent's starting state (empty for a check).
    agents: Vec<AgentState>,
    /// The first vehicle whose body touches an obstacle.
    misplaced: Option<Misplaced>,
    /// Group vehicles that start overlapping a body placed before them.
    overlapping: u64,
}

/// Why a vehicle has no valid starting place.
enum Misplaced {
    /// The body of the single vehicle of entry `entry` touches obstacle `obstacle`.
    InObstacle { entry: usize, obstacle: usize },
    /// Vehicle `member` of group `entry` (agent `id`) found no spot clear of the obstacles.
    NoRoom { entry: usize, member: u64, id: u64 },
}

impl Scenario {
    /// The radius of a body: half its kind's diameter; 0 for a point agent.
    fn body_radius(&self, body: AgentBody) -> f64 {
        match body {
            AgentBody::Vehicle(k) => self.config.kinds.0[usize::from(k.0)].body_radius(),
            AgentBody::Gradient(_) => 0.0,
        }
    }

    /// Whether bodies start clear of each other: contacts on, without `overlapping_start`.
    fn starts_apart(&self) -> bool {
        self.raw.contacts.is_some_and(|c| !c.overlapping_start)
    }

    /// Each obstacle's bounding box, computed once for a pass over the vehicles (a rotated
    /// rectangle's or a polygon's is its outline's).
    fn obstacle_boxes(&self) -> Vec<(DVec2, DVec2)> {
        let obstacles = &self.config.bodies.obstacles;
        obstacles.iter().map(|o| o.bounding_box()).collect()
    }

    /// The obstacle a disc of `radius` at `p` would touch, if any; `boxes` are
    /// [`Scenario::obstacle_boxes`].
    fn obstacle_at(&self, boxes: &[(DVec2, DVec2)], p: DVec2, radius: f64) -> Option<usize> {
        let obstacles = &self.config.bodies.obstacles;
        let r = DVec2::splat(radius);
        obstacles.iter().zip(boxes).position(|(o, &(lo, hi))| {
            p.cmpge(lo - r).all() && p.cmple(hi + r).all() && o.distance(p) < radius.max(1e-12)
        })
    }

    /// An empty [`Placed`] for the bodies of the entries that `take` accepts, or `None` when
    /// none has a size.
    fn placed_set(&self, take: impl Fn(&Entry) -> bool) -> Option<Placed> {
        let (mut lo, mut hi) = (DVec2::INFINITY, DVec2::NEG_INFINITY);
        let (mut radius, mut bodies) = (0.0f64, 0usize);
        for entry in self.entries.iter().filter(|e| take(e)) {
            let r = self.body_radius(entry.body);
            if r <= 0.0 {
                continue;
            }
            radius = radius.max(r);
            let (a, b) = match entry.placement {
                Placement::Single(pose) => (pose.position, pose.position),
                Placement::Group { min, max, .. } => (min, max),
            };
            bodies = bodies.saturating_add(entry.placement.count() as usize);
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (bodies > 0).then(|| Placed::new(self.config.bounds, lo, hi, 2.0 * radius, bodies))
    }

    /// Every agent's starting state, and the first vehicle whose body touches an obstacle
    /// (after which, with `stop`, nothing more is placed). With `apart` (and contacts that
    /// start bodies apart), groups keep clear of the bodies placed before them.
    /// With `stop` (a check), the returned states are empty.
    fn place(&self, apart: bool, stop: bool) -> Placing {
        let mut agents = Vec::with_capacity(if stop { 0 } else { self.n_agents as usize });
        // The next agent's id.
        let mut n = 0usize;
        let boxes = self.obstacle_boxes();
        let mut placed = if apart && self.starts_apart() {
            self.placed_set(|_| true)
        } else {
            None
        };
        // Single vehicles first, so that groups, wherever they are listed, avoid them all
        // (validation has refused singles that overlap).
        if let Some(placed) = &mut placed {
            self.insert_singles(placed);
        }
        let mut push = |id: &mut usize, body, pose| {
            if !stop {
                agents.push(AgentState {
                    id: swarm_core::AgentId(*id as u32),
                    body,
                    pose,
                });
            }
            *id += 1;
        };
        let mut misplaced = None;
        let mut overlapping = 0;
        'entries: for (entry, e) in self.entries.iter().enumerate() {
            let radius = self.body_radius(e.body);
            match e.placement {
                Placement::Single(pose) => {
                    if misplaced.is_none()
                        && let Some(obstacle) = self.obstacle_at(&boxes, pose.position, radius)
                    {
                        misplaced = Some(Misplaced::InObstacle { entry, obstacle });
                        if stop {
                            break 'entries;
                        }
                    }
                    push(&mut n, e.body, pose);
                }
                Placement::Group {
                    count,
                    min,
                    max,
                    heading,
                } => {
                    let mut bodies = placed.as_mut().filter(|_| radius > 0.0);
                    for member in 0..count {
                        let id = n as u64;
                        let (pose, clear, apart) = self.group_pose(
                            &boxes,
                            bodies.as_deref(),
                            id,
                            [min, max],
                            heading,
                            radius,
                        );
                        if !clear && misplaced.is_none() {
                            misplaced = Some(Misplaced::NoRoom { entry, member, id });
                            if stop {
                                break 'entries;
                            }
                        }
                        if let Some(b) = bodies.as_deref_mut() {
                            b.insert(pose.position, radius, id as u32);
                            overlapping += u64::from(!apart);
                        }
                        push(&mut n, e.body, pose);
                    }
                }
            }
        }
        Placing {
            agents,
            misplaced,
            overlapping,
        }
    }

    /// Group vehicle `id`'s pose: drawn from its own stream in the region (x, y, then the
    /// heading), and, while its disc would touch an obstacle, or, with `placed`, overlap a
    /// body of it or cross a wall, x and y drawn again, at most [`MAX_PLACEMENT_DRAWS`]
    /// times. With `placed`, a vehicle that finds no spot clear of all three takes its first
    /// draw clear of the obstacles. Returns the pose, whether it is clear of the obstacles
    /// (the same for any `placed`, since the draws are), and whether it is clear of all three.
    fn group_pose(
        &self,
        boxes: &[(DVec2, DVec2)],
        placed: Option<&Placed>,
        id: u64,
        [min, max]: [DVec2; 2],
        heading: Option<f64>,
        radius: f64,
    ) -> (Pose, bool, bool) {
        let mut rng = agent_rng(self.raw.seed, id);
        let size = max - min;
        let draw = |rng: &mut Pcg64Mcg| {
            let x = min.x + rng.random::<f64>() * size.x;
            let y = min.y + rng.random::<f64>() * size.y;
            DVec2::new(x, y)
        };
        let bounds = self.config.bounds;
        let walls = bounds.boundary == Boundary::Walls;
        let inside = |p: DVec2| {
            let r = DVec2::splat(radius);
            p.cmpge(bounds.min + r).all() && p.cmple(bounds.max - r).all()
        };
        let obstacles = !self.config.bodies.obstacles.is_empty();
        let off_obstacles = |p: DVec2| !obstacles || self.obstacle_at(boxes, p, radius).is_none();
        let apart = |p: DVec2| placed.is_none_or(|b| (!walls || inside(p)) && b.clear(p, radius));
        let mut position = draw(&mut rng);
        let theta = rng.random::<f64>() * std::f64::consts::TAU;
        let mut first_off = off_obstacles(position).then_some(position);
        let mut ok = first_off.is_some() && apart(position);
        let mut draws = 1;
        while !ok && draws < MAX_PLACEMENT_DRAWS {
            position = draw(&mut rng);
            if off_obstacles(position) {
                first_off.get_or_insert(position);
                ok = apart(position);
            }
            draws += 1;
        }
        if !ok && let Some(p) = first_off {
            position = p;
        }
        let pose = Pose {
            position,
            heading: heading.unwrap_or(theta),
        };
        (pose, first_off.is_some(), ok)
    }

    /// Refuses single poses whose body touches an obstacle, groups in which a vehicle finds
    /// no spot clear of the obstacles, and, with contacts, single vehicles whose bodies
    /// overlap and groups too dense to start apart.
    fn check_placement(&self, ck: &Checker<'_>) -> Result<(), ScenarioError> {
        if self.starts_apart() {
            self.check_apart(ck)?;
        }
        self.check_obstacles(ck)
    }

    /// Refuses single poses whose body touches an obstacle and groups in which a vehicle
    /// finds no spot clear of the obstacles under the scenario's seed.
    fn check_obstacles(&self, ck: &Checker<'_>) -> Result<(), ScenarioError> {
        if self.config.bodies.obstacles.is_empty() {
            return Ok(());
        }
        match self.place(false, true).misplaced {
            None => Ok(()),
            Some(Misplaced::InObstacle { entry, obstacle }) => Err(ck.err(
                format!("vehicles[{entry}].pose"),
                format!(
                    "the vehicle's body would start inside obstacle {obstacle} (obstacles[{obstacle}])"
                ),
            )),
            Some(Misplaced::NoRoom { entry, member, id }) => Err(ck.err(
                format!("vehicles[{entry}]"),
                format!(
                    "vehicle {member} of the group (id {id}) found no spot clear of the obstacles in {MAX_PLACEMENT_DRAWS} draws under seed {}; give the group more room",
                    self.raw.seed
                ),
            )),
        }
    }

    /// Inserts the body of every single vehicle into `placed`, in id order, and returns the
    /// first entry whose body overlaps one inserted before it, with that body's id.
    fn insert_singles(&self, placed: &mut Placed) -> Option<(usize, u32)> {
        let mut first = None;
        for (entry, (id, e)) in self.numbered().enumerate() {
            let r = self.body_radius(e.body);
            if let Placement::Single(pose) = e.placement
                && r > 0.0
            {
                if first.is_none()
                    && let Some(other) = placed.overlapped(pose.position, r)
                {
                    first = Some((entry, other));
                }
                placed.insert(pose.position, r, id);
            }
        }
        first
    }

    /// With contacts that start bodies apart: no two single vehicles' bodies overlap, and no
    /// group's bodies would cover more than [`MAX_START_AREA_FRACTION`] of its region
    /// (widened by a diameter, so a group of one fits anywhere).
    fn check_apart(&self, ck: &Checker<'_>) -> Result<(), ScenarioError> {
        const HINT: &str =
            "with contacts on, bodies start apart unless contacts.overlapping_start is true";
        let singles = |e: &Entry| matches!(e.placement, Placement::Single(_));
        if let Some(mut placed) = self.placed_set(singles)
            && let Some((entry, other)) = self.insert_singles(&mut placed)
        {
            return Err(ck.err(
                format!("vehicles[{entry}].pose"),
                format!(
                    "the vehicle's body would start overlapping that of vehicle {other} ({HINT})"
                ),
            ));
        }
        for (entry, e) in self.entries.iter().enumerate() {
            let r = self.body_radius(e.body);
            if let Placement::Group {
                count, min, max, ..
            } = e.placement
                && count > 1
                && r > 0.0
            {
                let room = (max - min + DVec2::splat(2.0 * r)).element_product();
                let fraction = count as f64 * std::f64::consts::PI * r * r / room;
                if fraction > MAX_START_AREA_FRACTION {
                    return Err(ck.err(
                        format!("vehicles[{entry}]"),
                        format!(
                            "the group's {count} bodies would cover {fraction:.3} of its region, more than the {MAX_START_AREA_FRACTION} that random placement can keep apart; give the group more room ({HINT})"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The largest share of its region a group's bodies may cover when contacts start them
/// apart. Random sequential placement jams near 0.547; filling a torus to 0.4, the last
/// hundredth of the vehicles found a clear spot in 32 draws on average (20,000 discs), so
/// the chance that one of them needs more than [`MAX_PLACEMENT_DRAWS`] is about e^−31.
pub const MAX_START_AREA_FRACTION: f64 = 0.4;

/// The random stream of agent `id` under `seed`.
pub fn agent_rng(seed: u64, id: u64) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(splitmix64(
        seed ^ splitmix64(id.wrapping_add(0x5157_4152_4d00)),
    ))
}

/// The seed of run `index` of a sweep whose seed is `seed`.
pub fn derive_seed(seed: u64, index: u64) -> u64 {
    splitmix64(seed ^ splitmix64(index.wrapping_add(0x5357_4545_5000)))
}

struct Checker<'a> {
    path: &'a Path,
}

impl Checker<'_> {
    fn err(&self, field: impl Into<String>, message: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            path: self.path.to_path_buf(),
            at: None,
            field: field.into(),
            message: message.into(),
        }
    }

    fn finite(&self, field: &str, value: f64) -> Result<f64, ScenarioError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.err(field, format!("{value} is not a finite number")))
        }
    }

    fn positive(&self, field: &str, value: f64) -> Result<f64, ScenarioError> {
        self.finite(field, value)?;
        if value > 0.0 {
            Ok(value)
        } else {
            Err(self.err(field, format!("{value} must be positive")))
        }
    }

    fn point(&self, field: &str, p: RawPoint) -> Result<DVec2, ScenarioError> {
        Ok(DVec2::new(
            self.finite(&format!("{field}.x"), p.x)?,
            self.finite(&format!("{field}.y"), p.y)?,
        ))
    }
}

/// The most entries `vehicles` may have (each group counts once, whatever its `count`).
pub const MAX_VEHICLE_ENTRIES: usize = 10_000;

/// Validates a scenario; `path` names it in errors.
pub fn validate(path: &Path, raw: RawScenario, limits: Limits) -> Result<Scenario, ScenarioError> {
    let ck = Checker { path };
    let bounds = check_world(&ck, &raw)?;
    let sources = check_sources(&ck, &raw)?;
    let custom = check_kinds(&ck, &raw)?;
    let Population {
        kinds,
        entries,
        n_agents,
    } = place_vehicles(&ck, &raw, &custom, &bounds, limits)?;
    check_render(&ck, &raw)?;
    let mutual = check_mutual(&ck, &raw, &bounds)?;
    check_mutual_grids(&ck, &bounds, &kinds, &entries, mutual)?;
    let noise = check_noise(&ck, &raw)?;
    let precision = raw.precision.unwrap_or_default();
    let bodies = check_bodies(&ck, &raw, &bounds)?;
    let mut config = SimConfig {
        bounds,
        sources: Sources(sources),
        kinds: VehicleKinds(kinds),
        mutual,
        noise,
        precision: Precision::F64,
        bodies,
    };
    if precision == Precision::F32 {
        let corner = [bounds.min.x, bounds.min.y, bounds.max.x, bounds.max.y];
        if corner.iter().any(|c| c.abs() > 1e30) {
            return Err(ck.err(
                "precision",
                "F32 needs world corners within 1e30 of the origin",
            ));
        }
        config.precision = precision;
    }
    let scenario = Scenario {
        raw,
        config,
        n_agents,
        entries,
    };
    scenario.check_placement(&ck)?;
    Ok(scenario)
}

/// The most draws group placement makes for one vehicle before it gives up finding a spot
/// clear of every obstacle.
pub const MAX_PLACEMENT_DRAWS: u32 = 1000;

/// A proximity sensor's ray, or `None` for a field sensor; `direction` belongs to proximity
/// sensors only.
fn sensor_proximity(
    ck: &Checker<'_>,
    at: &str,
    s: &crate::raw::RawSensor,
    max_range: f64,
) -> Result<Option<swarm_core::Proximity>, ScenarioError> {
    match s.modality {
        crate::raw::RawSensorModality::Proximity { range } => {
            let range = ck.positive(&format!("{at}.modality.range"), range)?;
            if range > max_range {
                return Err(ck.err(
                    format!("{at}.modality.range"),
                    format!("{range} is more than the world's larger side, {max_range}"),
                ));
            }
            let direction = ck.finite(&format!("{at}.direction"), s.direction.unwrap_or(0.0))?;
            Ok(Some(swarm_core::Proximity { direction, range }))
        }
        _ if s.direction.is_some() => Err(ck.err(
            format!("{at}.direction"),
            "a direction belongs to a proximity sensor (modality: Proximity(range: …))",
        )),
        _ => Ok(None),
    }
}

/// `contacts`, `obstacles` and `occlusion`.
fn check_bodies(
    ck: &Checker<'_>,
    raw: &RawScenario,
    bounds: &WorldBounds,
) -> Result<BodySettings, ScenarioError> {
    use crate::raw::RawObstacle;
    let contacts = match raw.contacts {
        Some(c) => {
            let iterations = c
                .iterations
                .unwrap_or(ContactSettings::default().iterations);
            if !(1..=64).contains(&iterations) {
                return Err(ck.err(
                    "contacts.iterations",
                    format!("{iterations} is not between 1 and 64"),
                ));
            }
            Some(ContactSettings { iterations })
        }
        None => None,
    };
    if raw.obstacles.len() > MAX_OBSTACLES {
        return Err(ck.err(
            "obstacles",
            format!(
                "{} obstacles is more than the limit of {MAX_OBSTACLES}",
                raw.obstacles.len()
            ),
        ));
    }
    let mut obstacles = Vec::with_capacity(raw.obstacles.len());
    for (i, o) in raw.obstacles.iter().enumerate() {
        let at = format!("obstacles[{i}]");
        let shape = match o {
            RawObstacle::Circle { center, radius } => ObstacleShape::Circle {
                center: ck.point(&format!("{at}.center"), *center)?,
                radius: ck.positive(&format!("{at}.radius"), *radius)?,
            },
            RawObstacle::Box { min, max } => {
                let min = ck.point(&format!("{at}.min"), *min)?;
                let max = ck.point(&format!("{at}.max"), *max)?;
                if !(min.x < max.x && min.y < max.y) {
                    return Err(ck.err(&at, "max must be greater than min in both x and y"));
                }
                ObstacleShape::Rect {
                    center: 0.5 * (min + max),
                    half_size: 0.5 * (max - min),
                    angle: 0.0,
                }
            }
            RawObstacle::Rect {
                center,
                size,
                angle,
            } => ObstacleShape::Rect {
                center: ck.point(&format!("{at}.center"), *center)?,
                half_size: DVec2::new(
                    0.5 * ck.positive(&format!("{at}.size.x"), size.x)?,
                    0.5 * ck.positive(&format!("{at}.size.y"), size.y)?,
                ),
                angle: ck.finite(&format!("{at}.angle"), *angle)?,
            },
            RawObstacle::Segment { a, b } => ObstacleShape::Segment {
                a: ck.point(&format!("{at}.a"), *a)?,
                b: ck.point(&format!("{at}.b"), *b)?,
            },
            RawObstacle::Polygon { points } => {
                if points.len() > MAX_POLYGON_POINTS {
                    return Err(ck.err(
                        format!("{at}.points"),
                        format!(
                            "{} points is more than the limit of {MAX_POLYGON_POINTS}",
                            points.len()
                        ),
                    ));
                }
                ObstacleShape::Polygon {
                    points: points
                        .iter()
                        .enumerate()
                        .map(|(k, p)| ck.point(&format!("{at}.points[{k}]"), *p))
                        .collect::<Result<_, _>>()?,
                }
            }
        };
        shape.check().map_err(|e| ck.err(&at, e.to_string()))?;
        let (lo, hi) = shape.bounding_box();
        let size = bounds.size();
        let far = |v: f64, a: f64, b: f64, s: f64| v < a - 1e3 * s || v > b + 1e3 * s;
        if far(lo.x, bounds.min.x, bounds.max.x, size.x)
            || far(hi.x, bounds.min.x, bounds.max.x, size.x)
            || far(lo.y, bounds.min.y, bounds.max.y, size.y)
            || far(hi.y, bounds.min.y, bounds.max.y, size.y)
        {
            return Err(ck.err(
                &at,
                "lies more than a thousand world sizes outside the world",
            ));
        }
        obstacles.push(shape);
    }
    if raw.occlusion && obstacles.is_empty() {
        return Err(ck.err("occlusion", "shadows need obstacles to cast them"));
    }
    Ok(BodySettings {
        contacts,
        obstacles,
        occlusion: raw.occlusion,
    })
}

/// The most obstacles a scenario may list.
pub const MAX_OBSTACLES: usize = 100_000;

/// The most corners one polygon may have.
pub const MAX_POLYGON_POINTS: usize = 10_000;

/// `steps` and `world`: the step limit, and a world of positive, finite size.
fn check_world(ck: &Checker<'_>, raw: &RawScenario) -> Result<WorldBounds, ScenarioError> {
    if raw.steps > MAX_STEPS {
        return Err(ck.err(
            "steps",
            format!("{} is more than the limit of {MAX_STEPS}", raw.steps),
        ));
    }
    let min = ck.point("world.min", raw.world.min)?;
    let max = ck.point("world.max", raw.world.max)?;
    if !(min.x < max.x && min.y < max.y) {
        return Err(ck.err("world", "max must be greater than min in both x and y"));
    }
    // Placement and the edge rules work with the world's size, which must be a number.
    if !(max - min).is_finite() {
        return Err(ck.err(
            "world",
            "max − min overflows; the world's width and height must be finite numbers",
        ));
    }
    Ok(WorldBounds {
        min,
        max,
        boundary: raw.world.boundary,
    })
}

/// `sources`: positions, amplitudes, shapes, motions and active windows.
fn check_sources(ck: &Checker<'_>, raw: &RawScenario) -> Result<Vec<Source>, ScenarioError> {
    let mut sources = Vec::with_capacity(raw.sources.len());
    for (i, src) in raw.sources.iter().enumerate() {
        let at = format!("sources[{i}]");
        let position = ck.point(&format!("{at}.position"), src.position)?;
        let amplitude = ck.finite(&format!("{at}.amplitude"), src.amplitude)?;
        check_shape(ck, &format!("{at}.field"), src.field)?;
        let mut source = Source::light(position, amplitude, src.field);
        source.modality = src.modality;
        if let Some(m) = &src.motion {
            source.motion = motion(ck, &format!("{at}.motion"), m)?;
        }
        if let Some(w) = src.active {
            let until = w.until.unwrap_or(u64::MAX);
            if until <= w.from {
                return Err(ck.err(format!("{at}.active"), "until must come after from"));
            }
            source.active = Some([w.from, until]);
        }
        sources.push(source);
    }
    Ok(sources)
}

/// The entry limits of `vehicles` and `kinds`, and every custom kind, each named once.
fn check_kinds(ck: &Checker<'_>, raw: &RawScenario) -> Result<Vec<VehicleParams>, ScenarioError> {
    // The world is checked first: its size is finite and positive. A proximity ray reaches
    // no farther than its larger side.
    let max_range = (raw.world.max.x - raw.world.min.x).max(raw.world.max.y - raw.world.min.y);
    if raw.vehicles.is_empty() {
        return Err(ck.err("vehicles", "the scenario has no vehicles"));
    }
    if raw.vehicles.len() > MAX_VEHICLE_ENTRIES {
        return Err(ck.err(
            "vehicles",
            format!(
                "{} entries is more than the limit of {MAX_VEHICLE_ENTRIES}; write large populations as groups with `count`",
                raw.vehicles.len()
            ),
        ));
    }
    if raw.kinds.len() > 256 {
        return Err(ck.err("kinds", "at most 256 kinds may be spelled out"));
    }
    let mut custom: Vec<VehicleParams> = Vec::with_capacity(raw.kinds.len());
    for (i, k) in raw.kinds.iter().enumerate() {
        let params = custom_kind(ck, &format!("kinds[{i}]"), k, max_range)?;
        if custom.iter().any(|c| c.name == params.name) {
            return Err(ck.err(
                format!("kinds[{i}].name"),
                format!("{:?} is defined twice", params.name),
            ));
        }
        custom.push(params);
    }
    Ok(custom)
}

/// What [`place_vehicles`] makes of `vehicles`: the kind table, one entry per vehicle or
/// group, and the agent count.
struct Population {
    kinds: Vec<VehicleParams>,
    entries: Vec<Entry>,
    n_agents: u64,
}

/// `vehicles`: each entry's kind (a preset or a custom kind, with its gain and carried
/// source), its pose or group placement, and the vehicle and memory limits.
fn place_vehicles(
    ck: &Checker<'_>,
    raw: &RawScenario,
    custom: &[VehicleParams],
    bounds: &WorldBounds,
    limits: Limits,
) -> Result<Population, ScenarioError> {
    let (min, max) = (bounds.min, bounds.max);
    let mut kinds: Vec<swarm_core::VehicleParams> = Vec::new();
    let mut entries = Vec::with_capacity(raw.vehicles.len());
    let mut n_agents: u64 = 0;
    for (i, v) in raw.vehicles.iter().enumerate() {
        let at = format!("vehicles[{i}]");
        let body = vehicle_body(ck, &at, v, custom, &mut kinds)?;
        let placement = placement(ck, &at, v, min, max)?;
        n_agents = n_agents.saturating_add(placement.count());
        // Single vehicles count against the limit as group members do.
        if n_agents > limits.max_vehicles {
            let field = match placement {
                Placement::Single(_) => at.clone(),
                Placement::Group { .. } => format!("{at}.count"),
            };
            return Err(ck.err(
                field,
                format!(
                    "{n_agents} vehicles in all is more than the limit of {}",
                    limits.max_vehicles
                ),
            ));
        }
        entries.push(Entry { body, placement });
    }
    if let Some(available) = limits.available_memory {
        // A delayed vehicle also keeps `delay` rows of readings, in its line and its snapshot.
        let history: u64 = entries
            .iter()
            .map(|e| match e.body {
                AgentBody::Vehicle(k) => {
                    let kind = &kinds[usize::from(k.0)];
                    let per = u64::from(kind.delay) * kind.sensors.len() as u64 * 16;
                    e.placement
                        .count()
                        .saturating_mul(if per > 0 { per + 96 } else { 0 })
                }
                AgentBody::Gradient(_) => 0,
            })
            .fold(0, u64::saturating_add);
        let estimate = n_agents
            .saturating_mul(ESTIMATED_BYTES_PER_VEHICLE)
            .saturating_add(history);
        if estimate > available {
            return Err(ck.err(
                "vehicles",
                format!(
                    "{n_agents} vehicles need an estimated {} ({ESTIMATED_BYTES_PER_VEHICLE} bytes each, and {} of delayed readings), \
                     but only {} of memory is available",
                    human_bytes(estimate),
                    human_bytes(history),
                    human_bytes(available)
                ),
            ));
        }
    }
    Ok(Population {
        kinds,
        entries,
        n_agents,
    })
}

/// The kind of vehicle entry `v` (at `at`): a custom kind or a preset, with the entry's gain
/// and carried source, as an index into `kinds` (entries alike share one), or a point agent.
fn vehicle_body(
    ck: &Checker<'_>,
    at: &str,
    v: &RawVehicles,
    custom: &[VehicleParams],
    kinds: &mut Vec<VehicleParams>,
) -> Result<AgentBody, ScenarioError> {
    let resolved = match custom.iter().find(|c| c.name == v.kind) {
        Some(c) => Some(KindPreset::Vehicle(c.clone())),
        None => preset(&v.kind),
    };
    Ok(match resolved {
        Some(KindPreset::Vehicle(mut params)) => {
            if let Some(e) = v.carries {
                let amplitude = ck.finite(&format!("{at}.carries.amplitude"), e.amplitude)?;
                check_shape(ck, &format!("{at}.carries.field"), e.field)?;
                params.carries = Some(Emission {
                    amplitude,
                    shape: e.field,
                    modality: e.modality,
                });
            }
            if let Some(gain) = v.gain {
                let gain = ck.finite(&format!("{at}.gain"), gain)?;
                for sensor in &mut params.sensors {
                    sensor.gain = gain;
                }
            }
            if let Some(controller) = v.controller {
                params.controller = controller;
            }
            // Entries with the same kind, gain and controller share one entry of the kind
            // table.
            let idx = match kinds.iter().position(|k| *k == params) {
                Some(idx) => idx,
                None => {
                    kinds.push(params);
                    kinds.len() - 1
                }
            };
            AgentBody::Vehicle(KindIndex(idx as u16))
        }
        Some(KindPreset::Gradient(follower)) => {
            if v.carries.is_some() {
                return Err(ck.err(
                    format!("{at}.carries"),
                    "a point agent (kind \"gradient\") cannot carry a source",
                ));
            }
            if v.gain.is_some() {
                return Err(ck.err(
                    format!("{at}.gain"),
                    "a point agent (kind \"gradient\") has no sensors, so no gain",
                ));
            }
            if v.controller.is_some() {
                return Err(ck.err(
                    format!("{at}.controller"),
                    "a point agent (kind \"gradient\") climbs the field and has no wheels to drive",
                ));
            }
            AgentBody::Gradient(follower)
        }
        None => {
            return Err(ck.err(
                format!("{at}.kind"),
                format!(
                    "unknown kind {}; known kinds: {}{}",
                    crate::error::shown(&v.kind),
                    KIND_NAMES.join(", "),
                    custom
                        .iter()
                        .map(|c| format!(", {}", c.name))
                        .collect::<String>()
                ),
            ));
        }
    })
}

/// Where vehicle entry `v` (at `at`) is placed: one pose, or a group over a region (the
/// world `min`–`max` by default).
fn placement(
    ck: &Checker<'_>,
    at: &str,
    v: &RawVehicles,
    min: DVec2,
    max: DVec2,
) -> Result<Placement, ScenarioError> {
    Ok(match (v.pose, v.count) {
        (Some(pose), None) => {
            if v.region.is_some() || v.heading.is_some() {
                return Err(ck.err(
                    at,
                    "region and heading apply to groups (count), not to a single pose",
                ));
            }
            let x = ck.finite(&format!("{at}.pose.x"), pose.x)?;
            let y = ck.finite(&format!("{at}.pose.y"), pose.y)?;
            let theta = ck.finite(&format!("{at}.pose.theta"), pose.theta)?;
            Placement::Single(Pose {
                position: DVec2::new(x, y),
                heading: theta,
            })
        }
        (None, Some(count)) => {
            if count == 0 {
                return Err(ck.err(format!("{at}.count"), "a group needs at least one vehicle"));
            }
            let (rmin, rmax) = match v.region {
                Some(r) => {
                    let rmin = ck.point(&format!("{at}.region.min"), r.min)?;
                    let rmax = ck.point(&format!("{at}.region.max"), r.max)?;
                    if !(rmin.x <= rmax.x && rmin.y <= rmax.y) {
                        return Err(ck.err(format!("{at}.region"), "max must not be less than min"));
                    }
                    if !(rmax - rmin).is_finite() {
                        return Err(ck.err(
                            format!("{at}.region"),
                            "is too large: its width or height is not a finite number",
                        ));
                    }
                    (rmin, rmax)
                }
                None => (min, max),
            };
            let heading = match v.heading {
                Some(h) => Some(ck.finite(&format!("{at}.heading"), h)?),
                None => None,
            };
            Placement::Group {
                count,
                min: rmin,
                max: rmax,
                heading,
            }
        }
        (Some(_), Some(_)) => {
            return Err(ck.err(
                at,
                "give either pose (one vehicle) or count (a group), not both",
            ));
        }
        (None, None) => {
            return Err(ck.err(at, "give pose (one vehicle) or count (a group)"));
        }
    })
}

/// `render`: frame sizes and the frame interval.
fn check_render(ck: &Checker<'_>, raw: &RawScenario) -> Result<(), ScenarioError> {
    if let Some(render) = raw.render {
        for (name, value) in [("width", render.width), ("height", render.height)] {
            if let Some(v) = value
                && !(1..=8192).contains(&v)
            {
                return Err(ck.err(
                    format!("render.{name}"),
                    format!("{v} is not between 1 and 8192"),
                ));
            }
        }
        if render.frame_every == Some(0) {
            return Err(ck.err("render.frame_every", "must be at least 1"));
        }
    }
    Ok(())
}

/// `mutual`: the method and a grid cell of at most 4096 cells a side.
fn check_mutual(
    ck: &Checker<'_>,
    raw: &RawScenario,
    bounds: &WorldBounds,
) -> Result<MutualSettings, ScenarioError> {
    let mutual = match raw.mutual {
        Some(m) => MutualSettings {
            method: m.method,
            cell: match m.cell {
                Some(c) => Some(ck.positive("mutual.cell", c)?),
                None => None,
            },
        },
        None => MutualSettings::default(),
    };
    if let Some(cell) = mutual.cell {
        let size = bounds.size();
        if size.x / cell > 4096.0 || size.y / cell > 4096.0 {
            return Err(ck.err(
                "mutual.cell",
                format!("{cell} makes a grid of more than 4096 cells on a side"),
            ));
        }
    }
    Ok(mutual)
}

/// `noise`: non-negative, finite scales.
fn check_noise(ck: &Checker<'_>, raw: &RawScenario) -> Result<NoiseSettings, ScenarioError> {
    Ok(match raw.noise {
        Some(n) => {
            let sd = |name: &str, v: f64| -> Result<f64, ScenarioError> {
                ck.finite(name, v)?;
                if v < 0.0 {
                    return Err(ck.err(name, format!("{v} is negative")));
                }
                Ok(v)
            };
            NoiseSettings {
                seed: raw.seed,
                sensor: sd("noise.sensor", n.sensor)?,
                motor: sd("noise.motor", n.motor)?,
                heading: sd("noise.heading", n.heading)?,
                distribution: n.distribution,
            }
        }
        None => NoiseSettings {
            seed: raw.seed,
            ..NoiseSettings::default()
        },
    })
}

/// The most bytes a mutual field's grid may take.
const MAX_GRID_BYTES: u64 = 2 << 30;

/// The most kernel taps one blur of a mutual field's grid may take (about a second a step).
const MAX_GRID_TAPS: u64 = 2_000_000_000;

/// Refuses a mutual field whose grid would be too large or too slow to blur every step, with
/// the estimate: a fine `cell`, or a kernel wide against its spacing, can make a grid of
/// gigabytes and billions of taps for ten vehicles.
fn check_mutual_grids(
    ck: &Checker<'_>,
    bounds: &WorldBounds,
    kinds: &[VehicleParams],
    entries: &[Entry],
    mutual: MutualSettings,
) -> Result<(), ScenarioError> {
    if bounds.boundary == swarm_core::Boundary::Open
        || mutual.method == swarm_core::MutualMethod::Exact
    {
        return Ok(());
    }
    let mut carriers = vec![0u64; kinds.len()];
    for e in entries {
        if let AgentBody::Vehicle(k) = e.body {
            carriers[usize::from(k.0)] += match e.placement {
                Placement::Single(_) => 1,
                Placement::Group { count, .. } => count,
            };
        }
    }
    for (kind, count) in kinds.iter().zip(carriers) {
        let Some(Emission {
            shape: FieldShape::Gaussian { sigma },
            ..
        }) = kind.carries
        else {
            continue;
        };
        if mutual.method == swarm_core::MutualMethod::Auto
            && count <= swarm_core::GRID_THRESHOLD as u64
        {
            continue;
        }
        let cost = swarm_core::GaussianGrid::cost(bounds, sigma, mutual.cell);
        if cost.bytes > MAX_GRID_BYTES || cost.taps_per_blur > MAX_GRID_TAPS {
            return Err(ck.err(
                "mutual",
                format!(
                    "the grid for what kind {:?} carries would be {} x {} nodes ({}) and take {:.2e} kernel taps every step, above the limits of {} and {MAX_GRID_TAPS:.0e}; make `mutual.cell` coarser, or use `method: Exact`",
                    kind.name,
                    cost.nodes_x,
                    cost.nodes_y,
                    human_bytes(cost.bytes),
                    cost.taps_per_blur as f64,
                    human_bytes(MAX_GRID_BYTES)
                ),
            ));
        }
    }
    Ok(())
}

fn check_shape(ck: &Checker<'_>, at: &str, shape: FieldShape) -> Result<(), ScenarioError> {
    match shape {
        FieldShape::Gaussian { sigma } => ck.positive(&format!("{at}.sigma"), sigma).map(|_| ()),
        FieldShape::InverseSquare { core } => ck.positive(&format!("{at}.core"), core).map(|_| ()),
        FieldShape::Power { core, exponent } => {
            let core = ck.finite(&format!("{at}.core"), core)?;
            if core < 1e-30 {
                return Err(ck.err(
                    format!("{at}.core"),
                    format!("must be at least 1e-30, not {core}: with no core the field is infinite at the source, so use a tiny one, such as 1e-12"),
                ));
            }
            let exponent = ck.finite(&format!("{at}.exponent"), exponent)?;
            if exponent <= 0.0 || exponent > 64.0 {
                return Err(ck.err(
                    format!("{at}.exponent"),
                    format!("must be above 0 and at most 64, not {exponent}"),
                ));
            }
            Ok(())
        }
        FieldShape::Lamp { height } => ck.positive(&format!("{at}.height"), height).map(|_| ()),
    }
}

fn check_response(ck: &Checker<'_>, at: &str, r: Response) -> Result<Response, ScenarioError> {
    match r {
        Response::Linear => {}
        Response::Inhibitory { level } => {
            ck.finite(&format!("{at}.level"), level)?;
        }
        Response::Sigmoid { threshold, slope } => {
            ck.finite(&format!("{at}.threshold"), threshold)?;
            ck.finite(&format!("{at}.slope"), slope)?;
        }
        Response::Peaked { center, width } => {
            ck.finite(&format!("{at}.center"), center)?;
            ck.positive(&format!("{at}.width"), width)?;
        }
        Response::Step { threshold, height } => {
            ck.finite(&format!("{at}.threshold"), threshold)?;
            ck.finite(&format!("{at}.height"), height)?;
        }
    }
    Ok(r)
}

/// A kind spelled out in full, checked: the wiring is sensors × motors.
fn custom_kind(
    ck: &Checker<'_>,
    at: &str,
    k: &RawKind,
    max_range: f64,
) -> Result<VehicleParams, ScenarioError> {
    let mut params = VehicleParams::seed_body(&k.name);
    if k.name.is_empty() || preset(&k.name).is_some() {
        return Err(ck.err(
            format!("{at}.name"),
            format!("{:?} is empty or the name of a preset kind", k.name),
        ));
    }
    if k.sensors.is_empty() || k.sensors.len() > MAX_SENSORS {
        return Err(ck.err(
            format!("{at}.sensors"),
            format!(
                "a kind has 1 to {MAX_SENSORS} sensors, not {}",
                k.sensors.len()
            ),
        ));
    }
    params.sensors = k
        .sensors
        .iter()
        .enumerate()
        .map(|(i, s)| {
            Ok(SensorSpec {
                position: ck.point(&format!("{at}.sensors[{i}].position"), s.position)?,
                gain: match s.gain {
                    Some(gain) => ck.finite(&format!("{at}.sensors[{i}].gain"), gain)?,
                    None => {
                        return Err(ck.err(
                            format!("{at}.sensors[{i}].gain"),
                            "missing: a sensor of a kind of your own needs its gain (the presets use the seed's 10)",
                        ));
                    }
                },
                modality: s.modality.field().unwrap_or_default(),
                proximity: sensor_proximity(ck, &format!("{at}.sensors[{i}]"), s, max_range)?,
            })
        })
        .collect::<Result<_, ScenarioError>>()?;
    if k.wiring.len() != k.sensors.len() {
        return Err(ck.err(
            format!("{at}.wiring"),
            format!(
                "the wiring has {} rows but the kind has {} sensors: one row per sensor",
                k.wiring.len(),
                k.sensors.len()
            ),
        ));
    }
    if let Some(rs) = &k.responses {
        if k.response.is_some() {
            return Err(ck.err(at, "give `response` or `responses`, not both"));
        }
        if rs.len() != k.wiring.len() || rs.iter().any(|r| r.len() != N_MOTORS) {
            return Err(ck.err(
                format!("{at}.responses"),
                format!(
                    "must be shaped like the wiring: {} rows of {N_MOTORS}",
                    k.wiring.len()
                ),
            ));
        }
    }
    params.connections.clear();
    for (i, row) in k.wiring.iter().enumerate() {
        if row.len() != N_MOTORS {
            return Err(ck.err(
                format!("{at}.wiring[{i}]"),
                format!(
                    "has {} entries but a vehicle has {N_MOTORS} motors (left, right)",
                    row.len()
                ),
            ));
        }
        for (m, &weight) in row.iter().enumerate() {
            let weight = ck.finite(&format!("{at}.wiring[{i}][{m}]"), weight)?;
            let response = match (&k.responses, k.response) {
                (Some(rs), _) => rs[i][m],
                (None, Some(r)) => r,
                (None, None) => Response::Linear,
            };
            let field = if k.responses.is_some() {
                format!("{at}.responses[{i}][{m}]")
            } else {
                format!("{at}.response")
            };
            let response = check_response(ck, &field, response)?;
            if weight != 0.0 {
                params.connections.push(Connection {
                    sensor: i,
                    motor: m,
                    weight,
                    response,
                });
            }
        }
    }
    if let Some(bias) = &k.bias {
        if bias.len() != N_MOTORS {
            return Err(ck.err(
                format!("{at}.bias"),
                format!(
                    "has {} entries but a vehicle has {N_MOTORS} motors",
                    bias.len()
                ),
            ));
        }
        for (m, b) in bias.iter().enumerate() {
            params.bias[m] = ck.finite(&format!("{at}.bias[{m}]"), *b)?;
        }
    }
    for (name, value, slot) in [
        ("body_diameter", k.body_diameter, &mut params.body_diameter),
        ("wheel_radius", k.wheel_radius, &mut params.wheel_radius),
        ("position_step", k.position_step, &mut params.position_step),
        ("heading_step", k.heading_step, &mut params.heading_step),
    ] {
        if let Some(v) = value {
            *slot = ck.positive(&format!("{at}.{name}"), v)?;
        }
    }
    if let Some(limits) = k.motor_limits {
        let bound = |name: &str, v: Option<f64>| {
            v.map(|v| ck.finite(&format!("{at}.motor_limits.{name}"), v))
                .transpose()
        };
        let (min, max) = (bound("min", limits.min)?, bound("max", limits.max)?);
        match (min, max) {
            (None, None) => {
                return Err(ck.err(format!("{at}.motor_limits"), "give min, max or both"));
            }
            (Some(lo), Some(hi)) if lo > hi => {
                return Err(ck.err(
                    format!("{at}.motor_limits"),
                    format!("min {lo} is above max {hi}"),
                ));
            }
            _ => {}
        }
        params.motor_limits = MotorLimits { min, max };
    }
    if let Some(delay) = k.delay {
        if delay > MAX_DELAY {
            return Err(ck.err(
                format!("{at}.delay"),
                format!("{delay} steps is more than the {MAX_DELAY} a kind may delay its readings"),
            ));
        }
        params.delay = delay;
    }
    params.integrator = k.integrator.unwrap_or_default();
    params.turn = k.turn.unwrap_or_default();
    params.controller = k.controller.unwrap_or_default();
    params.check().map_err(|m| ck.err(at, m.to_string()))?;
    Ok(params)
}

fn motion(ck: &Checker<'_>, at: &str, m: &RawMotion) -> Result<Motion, ScenarioError> {
    Ok(match m {
        RawMotion::Linear { velocity } => Motion::Linear {
            velocity: ck.point(&format!("{at}.velocity"), *velocity)?,
        },
        RawMotion::Orbit {
            centre,
            radius,
            period,
            phase,
        } => Motion::Orbit {
            centre: ck.point(&format!("{at}.centre"), *centre)?,
            radius: ck.positive(&format!("{at}.radius"), *radius)?,
            period: ck.positive(&format!("{at}.period"), *period)?,
            phase: ck.finite(&format!("{at}.phase"), *phase)?,
        },
        RawMotion::Waypoints {
            points,
            speed,
            looped,
        } => {
            if points.is_empty() || points.len() > 10_000 {
                return Err(ck.err(format!("{at}.points"), "list 1 to 10,000 points"));
            }
            Motion::Waypoints {
                points: points
                    .iter()
                    .enumerate()
                    .map(|(i, p)| ck.point(&format!("{at}.points[{i}]"), *p))
                    .collect::<Result<_, _>>()?,
                speed: ck.positive(&format!("{at}.speed"), *speed)?,
                looped: *looped,
            }
        }
    })
}

/// Bytes in a human unit, for messages.
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

/// Reads, parses, overrides and validates a scenario file.
pub fn load(
    path: &Path,
    overrides: &[crate::Override],
    limits: Limits,
) -> Result<(Vec<u8>, Scenario), ScenarioError> {
    let bytes = crate::load::read_scenario_file(path)?;
    let scenario = load_text(path, &bytes, overrides, limits)?;
    Ok((bytes, scenario))
}

/// Parses, overrides and validates scenario text; `path` only names the source in errors.
///
/// A value the file holds is checked before the overrides too, so a NaN in the file is
/// reported as such, and its error names the line and column where the file writes it. An
/// error in a field that an override set names no line, since the file does not hold it.
pub fn load_text(
    path: &Path,
    bytes: &[u8],
    overrides: &[crate::Override],
    limits: Limits,
) -> Result<Scenario, ScenarioError> {
    let raw = crate::load::parse_scenario(path, bytes)?;
    validate(path, raw.clone(), limits).map_err(|e| e.located(bytes))?;
    let raw = crate::overrides::apply_overrides(&raw, overrides)?;
    validate(path, raw, limits).map_err(|e| {
        let overridden = match &e {
            ScenarioError::Invalid { field, .. } => overrides.iter().any(|o| {
                let set = o.path_string();
                set == *field
                    || crate::overrides::path_inside(&set, field)
                    || crate::overrides::path_inside(field, &set)
            }),
            _ => false,
        };
        if overridden { e } else { e.located(bytes) }
    })
}
