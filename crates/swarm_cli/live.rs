//! The live view's model, without IO: a running simulation the page steers ([`Live`]), and a
//! finished run it replays ([`Replay`]). `serve` carries them over HTTP and a WebSocket.
//!
//! State goes to the page as binary frames, little-endian:
//!
//! | bytes | state frame (kind 1) | field frame (kind 2) |
//! |---|---|---|
//! | 0–3 | `1` (u32) | `2` (u32) |
//! | 4–7 | the step (u32) | the width w (u32) |
//! | 8–11 | the agent count n (u32) | the height h (u32) |
//! | 12–15 | steps per second (f32) | 0 |
//! | 16… | n × (x, y, θ) as f32, then n kind indices (u8, 255 for point agents) | w × h RGBA pixels, top row first |
//!
//! Everything else (the world, sources, groups, kinds and their colours, replies) is JSON
//! text.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use swarm_core::{AgentBody, AgentState, FieldShape, Pose, SimState, Simulation};
use swarm_scenario::{Limits, RawPoint, RawPose, RawScenario, RawSource, RawVehicles, Scenario};

/// The most steps one frame may advance.
pub const MAX_SPEED: u32 = 1000;

/// A message from the page, as JSON: `{"cmd": "play"}`, `{"cmd": "move_source", "index": 0,
/// "x": 1.0, "y": 0.5}`, ….
#[derive(Debug, Deserialize)]
#[serde(tag = "cmd", rename_all = "snake_case", deny_unknown_fields)]
pub enum Command {
    /// Run on.
    Play {},
    /// Stop.
    Pause {},
    /// Advance one step (one record in a replay).
    Step {},
    /// Steps per frame.
    Speed {
        /// From 1 to [`MAX_SPEED`].
        value: u32,
    },
    /// Back to step 0 (of the scenario as edited).
    Reset {},
    /// Move source `index` to (x, y).
    MoveSource {
        /// The source.
        index: usize,
        /// Its new x.
        x: f64,
        /// Its new y.
        y: f64,
    },
    /// Add a light at (x, y), shaped like the first source.
    AddSource {
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
    },
    /// Remove source `index`.
    RemoveSource {
        /// The source.
        index: usize,
    },
    /// Set the sensor gain of the vehicles of entry `group`.
    SetGain {
        /// The entry of `vehicles`.
        group: usize,
        /// The gain.
        value: f64,
    },
    /// Set a source's amplitude and, for a Gaussian, its sigma.
    SetSource {
        /// The source.
        index: usize,
        /// The new amplitude.
        #[serde(default)]
        amplitude: Option<f64>,
        /// The new decay rate of a Gaussian.
        #[serde(default)]
        sigma: Option<f64>,
    },
    /// Give the vehicles of entry `group` another kind.
    SetKind {
        /// The entry of `vehicles`.
        group: usize,
        /// A preset or a kind of the scenario.
        kind: String,
    },
    /// Reply with the scenario as it stands, every vehicle at its pose now.
    Save {},
    /// Go to a recorded step (replays only).
    Seek {
        /// The step.
        step: u64,
    },
}

/// What applying a command hands back to the page that sent it.
#[derive(Debug, PartialEq)]
pub enum Reply {
    /// Nothing.
    Done,
    /// The saved scenario's RON text.
    Saved(String),
}

/// A state frame's bytes (see the module's table).
fn state_frame(
    step: u64,
    sps: f32,
    poses: impl ExactSizeIterator<Item = [f32; 3]>,
    kinds: &[u8],
) -> Vec<u8> {
    let n = poses.len();
    let mut out = Vec::with_capacity(16 + 13 * n);
    out.extend_from_slice(&1u32.to_le_bytes());
    out.extend_from_slice(&(step.min(u64::from(u32::MAX)) as u32).to_le_bytes());
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&sps.to_le_bytes());
    for p in poses {
        for v in p {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out.extend_from_slice(kinds);
    out
}

/// Each agent's kind index as a state frame carries it.
fn kind_bytes(bodies: impl Iterator<Item = AgentBody>) -> Vec<u8> {
    bodies
        .map(|body| match body {
            AgentBody::Vehicle(k) => k.0.min(254) as u8,
            AgentBody::Gradient(_) => 255,
        })
        .collect()
}

/// What the page needs to draw a scenario: the world, the sources, the groups and the
/// colours of the kinds, as JSON.
fn describe(scenario: &Scenario, mode: &str) -> serde_json::Value {
    let config = &scenario.config;
    let bounds = &config.bounds;
    let sources: Vec<_> = config
        .sources
        .0
        .iter()
        .map(|s| {
            let sigma = match s.shape {
                FieldShape::Gaussian { sigma } => Some(sigma),
                _ => None,
            };
            serde_json::json!({"x": s.position.x, "y": s.position.y, "amplitude": s.amplitude, "sigma": sigma})
        })
        .collect();
    let groups: Vec<_> = scenario
        .raw
        .vehicles
        .iter()
        .zip(scenario.entry_agents())
        .map(|(v, (ids, body))| {
            let colour = match body {
                AgentBody::Vehicle(k) => swarm_render::kind_color(usize::from(k.0)).0,
                _ => [0, 0, 0],
            };
            serde_json::json!({"kind": v.kind, "gain": v.gain, "first": ids.start, "count": ids.len(), "colour": colour})
        })
        .collect();
    let colours: Vec<_> = (0..config.kinds.0.len())
        .map(|k| swarm_render::kind_color(k).0)
        .collect();
    let mut kinds: Vec<String> = swarm_scenario::KIND_NAMES
        .iter()
        .map(|k| k.to_string())
        .collect();
    kinds.extend(scenario.raw.kinds.iter().map(|k| k.name.clone()));
    // Obstacles as circles or outlines (a segment is an open outline of two points).
    let obstacles: Vec<_> = config
        .bodies
        .obstacles
        .iter()
        .map(|o| match o {
            swarm_core::ObstacleShape::Circle { center, radius } => {
                serde_json::json!({"circle": [center.x, center.y, radius]})
            }
            _ => {
                let points: Vec<[f64; 2]> = o
                    .outline()
                    .unwrap_or_default()
                    .iter()
                    .map(|p| [p.x, p.y])
                    .collect();
                let closed = !matches!(o, swarm_core::ObstacleShape::Segment { .. });
                serde_json::json!({"outline": points, "closed": closed})
            }
        })
        .collect();
    serde_json::json!({
        "type": "meta",
        "mode": mode,
        "world": {"min": [bounds.min.x, bounds.min.y], "max": [bounds.max.x, bounds.max.y]},
        "sources": sources,
        "obstacles": obstacles,
        "groups": groups,
        "kinds": kinds,
        "colours": colours,
        "agents": scenario.n_agents,
    })
}

/// The field as a `size` × `size` RGBA image over the world (a field frame).
fn field_frame(scenario: &Scenario, size: u32) -> Vec<u8> {
    let config = &scenario.config;
    let (bounds, sources) = (&config.bounds, &config.sources.0);
    let (min, extent) = (bounds.min, bounds.max - bounds.min);
    let n = size as usize;
    let mut values = vec![0.0; n * n];
    for (k, v) in values.iter_mut().enumerate() {
        let (col, row) = (k % n, k / n);
        let p = glam::DVec2::new(
            min.x + (col as f64 + 0.5) / n as f64 * extent.x,
            min.y + (1.0 - (row as f64 + 0.5) / n as f64) * extent.y,
        );
        *v = swarm_core::field_at(sources, bounds, p);
    }
    let top = values.iter().copied().fold(0.0, f64::max);
    let mut out = Vec::with_capacity(16 + 4 * n * n);
    for word in [2u32, size, size, 0] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    for v in values {
        let t = if top > 0.0 { v / top } else { 0.0 };
        let c = swarm_render::field_color(t).0;
        out.extend_from_slice(&[c[0], c[1], c[2], 255]);
    }
    out
}

/// A simulation the page runs and edits.
pub struct Live {
    path: PathBuf,
    limits: Limits,
    raw: RawScenario,
    scenario: Scenario,
    sim: Simulation,
    kinds: Vec<u8>,
    /// Whether it runs on by itself.
    pub playing: bool,
    /// Steps per frame.
    pub speed: u32,
    /// Bumped whenever the description (sources, groups, kinds) changes.
    pub revision: u64,
}

impl Live {
    /// The simulation of `scenario` (from `path`) at step 0.
    pub fn new(path: &Path, scenario: Scenario, limits: Limits) -> Result<Self, String> {
        let sim = Simulation::try_new(scenario.config.clone(), scenario.initial_state())
            .map_err(|e| e.to_string())?;
        let kinds = kind_bytes(scenario.agent_bodies());
        Ok(Live {
            path: path.to_path_buf(),
            limits,
            raw: scenario.raw.clone(),
            scenario,
            sim,
            kinds,
            playing: false,
            speed: 1,
            revision: 0,
        })
    }

    /// The description of the world, as JSON text.
    pub fn meta(&self) -> String {
        describe(&self.scenario, "live").to_string()
    }

    /// The field frame.
    pub fn field(&self) -> Vec<u8> {
        field_frame(&self.scenario, 128)
    }

    /// Advances `speed` steps when playing; returns the steps taken.
    pub fn advance(&mut self) -> u64 {
        if !self.playing {
            return 0;
        }
        self.sim.run(u64::from(self.speed));
        u64::from(self.speed)
    }

    /// The state frame of the current state.
    pub fn frame(&mut self, sps: f32) -> Vec<u8> {
        let step = self.sim.step();
        let poses = &self.sim.extract().poses;
        state_frame(
            step,
            sps,
            poses
                .iter()
                .map(|p| [p.position.x as f32, p.position.y as f32, p.heading as f32]),
            &self.kinds,
        )
    }

    /// Applies one command from the page.
    pub fn apply(&mut self, command: Command) -> Result<Reply, String> {
        match command {
            Command::Play {} => self.playing = true,
            Command::Pause {} => self.playing = false,
            Command::Step {} => self.sim.tick(),
            Command::Speed { value } => self.speed = speed(value, "steps")?,
            Command::Reset {} => {
                self.sim = Simulation::try_new(
                    self.scenario.config.clone(),
                    self.scenario.initial_state(),
                )
                .map_err(|e| e.to_string())?;
            }
            Command::MoveSource { index, x, y } => self.edit(|raw| {
                let source = source_mut(raw, index)?;
                source.position = RawPoint { x, y };
                Ok(())
            })?,
            Command::AddSource { x, y } => self.edit(|raw| {
                let size = (raw.world.max.x - raw.world.min.x).abs().max(1e-9);
                let field = raw.sources.first().map_or(
                    FieldShape::Gaussian {
                        sigma: 16.0 / (size * size),
                    },
                    |s| s.field,
                );
                raw.sources.push(RawSource {
                    position: RawPoint { x, y },
                    amplitude: 1.0,
                    field,
                    modality: Default::default(),
                    motion: None,
                    active: None,
                });
                Ok(())
            })?,
            Command::RemoveSource { index } => self.edit(|raw| {
                source_mut(raw, index)?;
                raw.sources.remove(index);
                Ok(())
            })?,
            Command::SetGain { group, value } => self.edit(|raw| {
                group_mut(raw, group)?.gain = Some(value);
                Ok(())
            })?,
            Command::SetKind { group, kind } => self.edit(|raw| {
                group_mut(raw, group)?.kind = kind;
                Ok(())
            })?,
            Command::SetSource {
                index,
                amplitude,
                sigma,
            } => self.edit(|raw| {
                let source = source_mut(raw, index)?;
                if let Some(a) = amplitude {
                    source.amplitude = a;
                }
                if let Some(s) = sigma {
                    match &mut source.field {
                        FieldShape::Gaussian { sigma } => *sigma = s,
                        _ => {
                            return Err(format!(
                                "sources[{index}] is not Gaussian, so it has no sigma"
                            ));
                        }
                    }
                }
                Ok(())
            })?,
            Command::Save {} => return self.saved().map(Reply::Saved),
            Command::Seek { .. } => {
                return Err("seek is for replays; a live simulation runs from where it is".into());
            }
        }
        Ok(Reply::Done)
    }

    /// Changes the scenario with `change`, validates it as a file would be, and carries the
    /// simulation over: every agent keeps its id and pose and takes its entry's new body.
    fn edit(
        &mut self,
        change: impl FnOnce(&mut RawScenario) -> Result<(), String>,
    ) -> Result<(), String> {
        let mut raw = self.raw.clone();
        change(&mut raw)?;
        let scenario = swarm_scenario::validate(&self.path, raw.clone(), self.limits)
            .map_err(|e| e.to_string())?;
        let now = self.sim.snapshot();
        let agents: Vec<AgentState> = now
            .agents
            .iter()
            .zip(scenario.agent_bodies())
            .map(|(a, body)| AgentState { body, ..*a })
            .collect();
        let state = SimState { agents, ..now };
        let sim = Simulation::try_new(scenario.config.clone(), state).map_err(|e| e.to_string())?;
        self.kinds = kind_bytes(scenario.agent_bodies());
        self.raw = raw;
        self.scenario = scenario;
        self.sim = sim;
        self.revision += 1;
        Ok(())
    }

    /// The scenario as it stands, every vehicle a single vehicle at its pose now, checked by
    /// loading it back.
    pub fn saved(&mut self) -> Result<String, String> {
        let poses = self.sim.poses();
        let mut raw = self.raw.clone();
        let mut vehicles = Vec::with_capacity(poses.len());
        for (entry, (ids, _)) in self.raw.vehicles.iter().zip(self.scenario.entry_agents()) {
            for id in ids {
                let p = poses[id as usize];
                vehicles.push(RawVehicles {
                    kind: entry.kind.clone(),
                    pose: Some(RawPose {
                        x: p.position.x,
                        y: p.position.y,
                        theta: p.heading,
                    }),
                    count: None,
                    region: None,
                    heading: None,
                    gain: entry.gain,
                    carries: entry.carries,
                    controller: entry.controller,
                });
            }
        }
        if vehicles.len() > swarm_scenario::MAX_VEHICLE_ENTRIES {
            return Err(format!(
                "{} vehicles cannot be saved one by one; a scenario lists at most {} vehicle entries",
                vehicles.len(),
                swarm_scenario::MAX_VEHICLE_ENTRIES
            ));
        }
        raw.vehicles = vehicles;
        let text = format!(
            "// {} as edited in swarm serve, saved at step {}: every vehicle at its pose then.\n\
             // Without noise and with still, always-on sources, `swarm run` of this file goes on as the page did.\n{}",
            self.path.display(),
            self.sim.step(),
            swarm_scenario::to_ron(&raw)
        );
        // What swarm writes, it reads back.
        let back = swarm_scenario::parse_scenario(&self.path, text.as_bytes())
            .and_then(|r| swarm_scenario::validate(&self.path, r, self.limits))
            .map_err(|e| format!("the saved scenario does not load back: {e}"))?;
        let placed: Vec<Pose> = back.initial_state().agents.iter().map(|a| a.pose).collect();
        if placed != poses {
            return Err("the saved scenario does not place the vehicles where they are".into());
        }
        Ok(text)
    }
}

/// `value` as a speed of `unit`s a frame, from 1 to [`MAX_SPEED`].
fn speed(value: u32, unit: &str) -> Result<u32, String> {
    if (1..=MAX_SPEED).contains(&value) {
        Ok(value)
    } else {
        Err(format!(
            "speed must be from 1 to {MAX_SPEED} {unit} a frame; got {value}"
        ))
    }
}

fn source_mut(raw: &mut RawScenario, index: usize) -> Result<&mut RawSource, String> {
    let n = raw.sources.len();
    raw.sources
        .get_mut(index)
        .ok_or_else(|| format!("there is no source {index}; the scenario has {n}"))
}

fn group_mut(raw: &mut RawScenario, group: usize) -> Result<&mut RawVehicles, String> {
    let n = raw.vehicles.len();
    raw.vehicles
        .get_mut(group)
        .ok_or_else(|| format!("there is no vehicle entry {group}; the scenario has {n}"))
}

/// A finished or interrupted run, replayed from its trajectory.
pub struct Replay {
    scenario: Scenario,
    kinds: Vec<u8>,
    /// Each record's step.
    steps: Vec<u64>,
    /// Each record's poses, as frames carry them.
    poses: Vec<Vec<[f32; 3]>>,
    /// The record shown.
    pub index: usize,
    /// Whether it plays on by itself.
    pub playing: bool,
    /// Records per frame.
    pub speed: u32,
}

impl Replay {
    /// Reads the run in `dir`: its manifest, its copy of the scenario and its trajectory,
    /// CSV or NPY.
    pub fn open(dir: &Path, limits: Limits) -> anyhow::Result<Self> {
        let run = swarm_study::RunDir::new(dir);
        let manifest = run.manifest()?;
        let (_, scenario) = swarm_scenario::load(&run.scenario_path(), &[], limits)?;
        let n = usize::try_from(manifest.agents)?;
        let bodies: Vec<AgentBody> = scenario.agent_bodies().collect();
        let (mut steps, mut poses, mut ids) = (Vec::new(), Vec::<Vec<[f32; 3]>>::new(), Vec::new());
        swarm_study::read_trajectory(&run, n, |row| {
            if steps.last() != Some(&row.step) {
                steps.push(row.step);
                poses.push(Vec::new());
            }
            if steps.len() == 1 {
                ids.push(row.id);
            }
            if let Some(record) = poses.last_mut() {
                record.push([
                    row.position.x as f32,
                    row.position.y as f32,
                    row.theta as f32,
                ]);
            }
        })?;
        anyhow::ensure!(
            !steps.is_empty(),
            "{} has no records to replay",
            dir.display()
        );
        let kinds = kind_bytes(ids.iter().filter_map(|&i| bodies.get(i).copied()));
        Ok(Replay {
            scenario,
            kinds,
            steps,
            poses,
            index: 0,
            playing: false,
            speed: 1,
        })
    }

    /// The description of the world, as JSON text, with the recorded steps.
    pub fn meta(&self) -> String {
        let mut meta = describe(&self.scenario, "replay");
        meta["records"] = self.steps.len().into();
        meta["steps"] = serde_json::json!(self.steps);
        meta.to_string()
    }

    /// The field frame.
    pub fn field(&self) -> Vec<u8> {
        field_frame(&self.scenario, 128)
    }

    /// Moves on `speed` records when playing, stopping at the last.
    pub fn advance(&mut self) -> u64 {
        if !self.playing {
            return 0;
        }
        let next = (self.index + self.speed as usize).min(self.steps.len() - 1);
        let moved = self.steps[next] - self.steps[self.index];
        self.index = next;
        if next + 1 == self.steps.len() {
            self.playing = false;
        }
        moved
    }

    /// The state frame of the record shown.
    pub fn frame(&self, sps: f32) -> Vec<u8> {
        let record = &self.poses[self.index];
        state_frame(
            self.steps[self.index],
            sps,
            record.iter().copied(),
            &self.kinds,
        )
    }

    /// Applies one command from the page.
    pub fn apply(&mut self, command: Command) -> Result<Reply, String> {
        match command {
            Command::Play {} => self.playing = true,
            Command::Pause {} => self.playing = false,
            Command::Step {} => self.index = (self.index + 1).min(self.steps.len() - 1),
            Command::Reset {} => self.index = 0,
            Command::Speed { value } => self.speed = speed(value, "records")?,
            Command::Seek { step } => match self.steps.binary_search(&step) {
                Ok(i) => self.index = i,
                Err(_) => {
                    return Err(format!(
                        "the run recorded no step {step}; it recorded {} steps from {} to {}",
                        self.steps.len(),
                        self.steps[0],
                        self.steps[self.steps.len() - 1]
                    ));
                }
            },
            _ => return Err("this is a replay of a finished run: it can be played, paused and scrubbed, not changed".into()),
        }
        Ok(Reply::Done)
    }
}

/// The live simulation or the replay behind a server.
pub enum View {
    /// A simulation running in the server.
    Live(Box<Live>),
    /// A run replayed from its trajectory.
    Replay(Box<Replay>),
}

impl View {
    /// The description as JSON text.
    pub fn meta(&self) -> String {
        match self {
            View::Live(l) => l.meta(),
            View::Replay(r) => r.meta(),
        }
    }

    /// The field frame.
    pub fn field(&self) -> Vec<u8> {
        match self {
            View::Live(l) => l.field(),
            View::Replay(r) => r.field(),
        }
    }

    /// The description's revision.
    pub fn revision(&self) -> u64 {
        match self {
            View::Live(l) => l.revision,
            View::Replay(_) => 0,
        }
    }

    /// One frame's advance; the steps it moved.
    pub fn advance(&mut self) -> u64 {
        match self {
            View::Live(l) => l.advance(),
            View::Replay(r) => r.advance(),
        }
    }

    /// The state frame.
    pub fn frame(&mut self, sps: f32) -> Vec<u8> {
        match self {
            View::Live(l) => l.frame(sps),
            View::Replay(r) => r.frame(sps),
        }
    }

    /// Whether it is playing.
    pub fn playing(&self) -> bool {
        match self {
            View::Live(l) => l.playing,
            View::Replay(r) => r.playing,
        }
    }

    /// Applies a command.
    pub fn apply(&mut self, command: Command) -> Result<Reply, String> {
        match self {
            View::Live(l) => l.apply(command),
            View::Replay(r) => r.apply(command),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn live() -> Live {
        let path = Path::new("tests/browser/live_2b.ron");
        let text = std::fs::read_to_string(path).unwrap();
        let raw = swarm_scenario::parse_scenario(path, text.as_bytes()).unwrap();
        let scenario = swarm_scenario::validate(path, raw, Limits::default()).unwrap();
        Live::new(path, scenario, Limits::default()).unwrap()
    }

    fn command(json: &str) -> Result<Command, String> {
        serde_json::from_str(json).map_err(|e| e.to_string())
    }

    #[test]
    fn commands_parse_and_bad_ones_say_why() {
        assert!(matches!(
            command(r#"{"cmd": "play"}"#),
            Ok(Command::Play {})
        ));
        assert!(matches!(
            command(r#"{"cmd": "move_source", "index": 0, "x": 1.5, "y": 0.5}"#),
            Ok(Command::MoveSource { index: 0, .. })
        ));
        for (bad, why) in [
            (r#"{"cmd": "fly"}"#, "unknown variant"),
            (r#"{"cmd": "speed"}"#, "missing field `value`"),
            (r#"{"cmd": "play", "now": true}"#, "unknown field"),
            (r#"{"index": 0}"#, "missing field `cmd`"),
        ] {
            let err = command(bad).unwrap_err();
            assert!(err.contains(why), "{bad}: {err}");
        }
    }

    #[test]
    fn edits_are_validated_and_refused_edits_change_nothing() {
        let mut live = live();
        live.apply(Command::Step {}).unwrap();
        let before = live.sim.poses();
        for (bad, why) in [
            (
                Command::MoveSource {
                    index: 3,
                    x: 0.0,
                    y: 0.0,
                },
                "no source 3",
            ),
            (
                Command::SetGain {
                    group: 0,
                    value: f64::NAN,
                },
                "vehicles[0].gain",
            ),
            (
                Command::SetKind {
                    group: 1,
                    kind: "2x".into(),
                },
                "unknown kind",
            ),
            (Command::Speed { value: 0 }, "speed must be"),
            (
                Command::SetSource {
                    index: 0,
                    amplitude: Some(f64::INFINITY),
                    sigma: None,
                },
                "amplitude",
            ),
            (Command::Seek { step: 3 }, "replays"),
        ] {
            let err = live.apply(bad).unwrap_err();
            assert!(err.contains(why), "{err}");
        }
        assert_eq!(live.revision, 0);
        assert_eq!(live.sim.poses(), before);
        // A good edit keeps every pose and step and changes the description.
        live.apply(Command::SetKind {
            group: 1,
            kind: "3a".into(),
        })
        .unwrap();
        live.apply(Command::AddSource { x: 0.5, y: 0.5 }).unwrap();
        assert_eq!(live.revision, 2);
        assert_eq!(live.sim.poses(), before);
        assert_eq!(live.sim.step(), 1);
        assert_eq!(live.scenario.config.sources.0.len(), 2);
    }

    #[test]
    fn a_saved_scenario_goes_on_as_the_live_one_does() {
        let mut live = live();
        live.apply(Command::SetGain {
            group: 0,
            value: 7.5,
        })
        .unwrap();
        live.apply(Command::MoveSource {
            index: 0,
            x: 0.7,
            y: 1.2,
        })
        .unwrap();
        live.sim.run(13);
        let Reply::Saved(text) = live.apply(Command::Save {}).unwrap() else {
            panic!("save replies with the scenario");
        };
        let path = Path::new("saved.ron");
        let raw = swarm_scenario::parse_scenario(path, text.as_bytes()).unwrap();
        let saved = swarm_scenario::validate(path, raw, Limits::default()).unwrap();
        let mut again = Simulation::new(saved.config.clone(), saved.initial_state());
        live.sim.run(40);
        again.run(40);
        assert_eq!(live.sim.poses(), again.poses());
    }

    #[test]
    fn frames_follow_the_documented_layout() {
        let mut live = live();
        let frame = live.frame(12.5);
        let word = |k: usize| u32::from_le_bytes(frame[4 * k..4 * k + 4].try_into().unwrap());
        let n = live.scenario.n_agents as usize;
        assert_eq!((word(0), word(1), word(2) as usize), (1, 0, n));
        assert_eq!(f32::from_le_bytes(frame[12..16].try_into().unwrap()), 12.5);
        assert_eq!(frame.len(), 16 + 12 * n + n);
        let pose = live.sim.poses()[3];
        let x = f32::from_le_bytes(frame[16 + 36..16 + 40].try_into().unwrap());
        assert_eq!(x, pose.position.x as f32);
        assert_eq!(
            &frame[16 + 12 * n..],
            &[[0u8; 12].as_slice(), &[1u8; 4]].concat()[..]
        );
        let field = live.field();
        assert_eq!(field.len(), 16 + 128 * 128 * 4);
        assert_eq!(&field[..4], &2u32.to_le_bytes());
    }
}
