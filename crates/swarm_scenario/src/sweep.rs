//! Sweep files: a base scenario, parameters to vary by their `--set` paths, and replicates,
//! expanded into numbered runs.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{ScenarioError, SlurmWordError};
use crate::overrides::{Override, apply_overrides};
use crate::raw::RawScenario;
use crate::validate::{Limits, derive_seed, validate};

/// The most runs a sweep may expand to.
pub const MAX_SWEEP_RUNS: u64 = 1_000_000;

/// Where the base scenario comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SweepBase {
    /// A scenario file, relative to the sweep file's directory.
    File(String),
    /// A scenario written inside the sweep file.
    Inline(Box<RawScenario>),
}

/// One value a parameter takes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SweepValue {
    /// A whole number.
    Integer(i64),
    /// A number.
    Number(f64),
    /// Anything else, written as on the command line: a variant name such as `Torus`, a
    /// structure such as `Gaussian(sigma: 0.5)`, or a plain string such as `2a`.
    Text(String),
}

impl SweepValue {
    /// The value as the scenario tree holds it.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            SweepValue::Integer(i) => serde_json::Value::from(*i),
            SweepValue::Number(f) => serde_json::Value::from(*f),
            SweepValue::Text(t) => {
                let structured = t.contains('(') || t.contains('[');
                match Override::parse_value(t) {
                    Ok(v) if structured || !v.is_number() => v,
                    _ => serde_json::Value::String(t.clone()),
                }
            }
        }
    }

    /// The value as text, as `--set` would take it.
    pub fn to_text(&self) -> String {
        match self {
            SweepValue::Integer(i) => i.to_string(),
            SweepValue::Number(f) => format!("{f:?}"),
            SweepValue::Text(t) => t.clone(),
        }
    }
}

/// An evenly spaced range, both ends included.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRange {
    /// The first value.
    pub start: f64,
    /// The last value.
    pub stop: f64,
    /// How many values, at least 1.
    pub count: u32,
}

/// A parameter to vary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawParameter {
    /// The field path, as for `--set`: `sources[0].amplitude`, `vehicles[0].gain`.
    pub path: String,
    /// The values, listed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<SweepValue>>,
    /// The values, as a range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<RawRange>,
}

/// Slurm settings a sweep file may carry; command-line flags override them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSlurm {
    /// The partition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partition: Option<String>,
    /// The time limit per task, as Slurm writes it (`00:10:00`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
    /// CPUs per task.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpus_per_task: Option<u32>,
    /// At most this many tasks at once (`--array=…%k`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub throttle: Option<u32>,
}

/// A sweep file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSweep {
    /// The base scenario.
    pub base: SweepBase,
    /// The seed from which every run's seed is derived.
    #[serde(default)]
    pub seed: u64,
    /// Runs per combination of parameter values.
    #[serde(default = "one")]
    pub replicates: u32,
    /// The parameters, varied as a grid; the last one varies fastest, then replicates.
    #[serde(default)]
    pub parameters: Vec<RawParameter>,
    /// Trajectory interval of every run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record_every: Option<u64>,
    /// Checkpoint interval of every run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every: Option<u64>,
    /// Slurm settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slurm: Option<RawSlurm>,
}

fn one() -> u32 {
    1
}

/// One override of a run: a path and the value put there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepOverride {
    /// The field path.
    pub path: String,
    /// The value in the scenario tree's form.
    pub value: serde_json::Value,
    /// The value as written.
    pub text: String,
}

impl SweepOverride {
    /// As an [`Override`].
    pub fn to_override(&self) -> Result<Override, ScenarioError> {
        Override::with_value(
            &self.path,
            self.value.clone(),
            format!("{}={}", self.path, self.text),
        )
    }
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRun {
    /// Its number, 0..N−1.
    pub index: u64,
    /// Which replicate of its combination it is.
    pub replicate: u32,
    /// Its seed, derived from the sweep's seed and the index.
    pub seed: u64,
    /// The parameter values, one per parameter, in order.
    pub values: Vec<SweepValue>,
    /// The overrides that make its scenario from the base: the values, then the seed.
    pub overrides: Vec<SweepOverride>,
}

/// An expanded sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The sweep as written.
    pub raw: RawSweep,
    /// The base scenario.
    pub base: RawScenario,
    /// The base scenario's text (the file's bytes, or the inline scenario written out).
    pub base_text: Vec<u8>,
    /// The parameter paths, in order.
    pub parameters: Vec<String>,
    /// Every run.
    pub runs: Vec<SweepRun>,
}

fn err(path: &Path, field: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        path: path.to_path_buf(),
        at: None,
        field: field.to_string(),
        message: message.into(),
    }
}

/// Why two parameter paths may not both be varied: the same field, or one inside the other.
fn overlap(a: &str, b: &str) -> Option<&'static str> {
    let inside = crate::overrides::path_inside;
    if a == b {
        Some("repeats")
    } else if inside(a, b) {
        Some("lies inside")
    } else if inside(b, a) {
        Some("holds")
    } else {
        None
    }
}

/// Checks a Slurm partition name or time limit before it goes into a job script: letters,
/// digits and `_ - . , : +` only, so that no value can end a `#SBATCH` line or add a
/// command to it.
pub fn check_slurm_word(value: &str) -> Result<(), SlurmWordError> {
    if value.is_empty() || value.len() > 128 {
        return Err(SlurmWordError::Length);
    }
    match value
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || "_-.,:+".contains(*c)))
    {
        Some(c) => Err(SlurmWordError::Character(c)),
        None => Ok(()),
    }
}

/// The values of one parameter.
fn values_of(path: &Path, at: &str, p: &RawParameter) -> Result<Vec<SweepValue>, ScenarioError> {
    match (&p.values, &p.range) {
        (Some(values), None) => {
            if values.is_empty() {
                return Err(err(
                    path,
                    &format!("{at}.values"),
                    "must list at least one value",
                ));
            }
            for (k, v) in values.iter().enumerate() {
                if let SweepValue::Number(f) = v
                    && !f.is_finite()
                {
                    return Err(err(
                        path,
                        &format!("{at}.values[{k}]"),
                        "is not a finite number",
                    ));
                }
            }
            Ok(values.clone())
        }
        (None, Some(r)) => {
            if !(r.start.is_finite() && r.stop.is_finite()) {
                return Err(err(
                    path,
                    &format!("{at}.range"),
                    "start and stop must be finite numbers",
                ));
            }
            if r.count == 0 || u64::from(r.count) > MAX_SWEEP_RUNS {
                return Err(err(
                    path,
                    &format!("{at}.range.count"),
                    format!("must be between 1 and {MAX_SWEEP_RUNS}"),
                ));
            }
            let n = r.count;
            Ok((0..n)
                .map(|k| {
                    let t = if n == 1 {
                        0.0
                    } else {
                        f64::from(k) / f64::from(n - 1)
                    };
                    // Written so that both ends are exact.
                    let v = if k + 1 == n && n > 1 {
                        r.stop
                    } else {
                        r.start + (r.stop - r.start) * t
                    };
                    SweepValue::Number(v)
                })
                .collect())
        }
        _ => Err(err(path, at, "give exactly one of `values` and `range`")),
    }
}

/// Parses a sweep file's text; `path` names it in errors and locates a `File` base.
pub fn parse_sweep(path: &Path, bytes: &[u8], limits: Limits) -> Result<Sweep, ScenarioError> {
    let raw: RawSweep = crate::load::parse_ron(path, bytes)?;
    let (base, base_text) = match &raw.base {
        SweepBase::Inline(s) => ((**s).clone(), crate::load::to_ron(s).into_bytes()),
        SweepBase::File(file) => {
            let dir = path.parent().unwrap_or(Path::new("."));
            let base_path: PathBuf = dir.join(file);
            let bytes = crate::load::read_scenario_file(&base_path)?;
            (crate::load::parse_scenario(&base_path, &bytes)?, bytes)
        }
    };
    if raw.replicates == 0 {
        return Err(err(path, "replicates", "must be at least 1"));
    }
    let mut grids = Vec::with_capacity(raw.parameters.len());
    let mut total: u64 = u64::from(raw.replicates);
    for (i, p) in raw.parameters.iter().enumerate() {
        let at = format!("parameters[{i}]");
        if p.path.trim() == "seed" {
            return Err(err(
                path,
                &format!("{at}.path"),
                "runs get their seeds from the sweep's `seed`; vary `replicates` instead",
            ));
        }
        let values = values_of(path, &at, p)?;
        total = total.saturating_mul(values.len() as u64);
        grids.push(values);
    }
    if total > MAX_SWEEP_RUNS {
        return Err(err(
            path,
            "parameters",
            format!("the sweep expands to {total} runs, more than the limit of {MAX_SWEEP_RUNS}"),
        ));
    }
    for (name, v) in [
        ("record_every", raw.record_every),
        ("checkpoint_every", raw.checkpoint_every),
    ] {
        if v == Some(0) {
            return Err(err(path, name, "must be at least 1"));
        }
    }
    let parameters: Vec<String> = raw
        .parameters
        .iter()
        .map(|p| p.path.trim().to_string())
        .collect();
    for (j, b) in parameters.iter().enumerate() {
        for (i, a) in parameters[..j].iter().enumerate() {
            if let Some(message) = overlap(a, b) {
                return Err(err(
                    path,
                    &format!("parameters[{j}].path"),
                    format!("{message} parameters[{i}] ({a:?}); each field may be varied once"),
                ));
            }
        }
    }
    if let Some(slurm) = &raw.slurm {
        for (field, value) in [("partition", &slurm.partition), ("time", &slurm.time)] {
            if let Some(value) = value {
                check_slurm_word(value)
                    .map_err(|e| err(path, &format!("slurm.{field}"), e.to_string()))?;
            }
        }
    }

    // Every combination is checked once, with the base scenario's validation, before any
    // run starts: a sweep that would fail at run 900 fails now.
    let n_combos = total / u64::from(raw.replicates);
    let mut runs = Vec::with_capacity(total as usize);
    for combo in 0..n_combos {
        let mut rest = combo;
        let mut picks = vec![0usize; grids.len()];
        for (k, grid) in grids.iter().enumerate().rev() {
            picks[k] = (rest % grid.len() as u64) as usize;
            rest /= grid.len() as u64;
        }
        let values: Vec<SweepValue> = picks
            .iter()
            .zip(&grids)
            .map(|(&k, g)| g[k].clone())
            .collect();
        let overrides: Vec<SweepOverride> = parameters
            .iter()
            .zip(&values)
            .map(|(p, v)| SweepOverride {
                path: p.clone(),
                value: v.to_json(),
                text: v.to_text(),
            })
            .collect();
        let ovs = overrides
            .iter()
            .map(SweepOverride::to_override)
            .collect::<Result<Vec<_>, _>>()?;
        let scenario = apply_overrides(&base, &ovs).map_err(|e| {
            err(
                path,
                &format!("run {}", combo * u64::from(raw.replicates)),
                e.to_string(),
            )
        })?;
        validate(path, scenario, limits)?;
        for replicate in 0..raw.replicates {
            let index = combo * u64::from(raw.replicates) + u64::from(replicate);
            let seed = derive_seed(raw.seed, index);
            let mut overrides = overrides.clone();
            overrides.push(SweepOverride {
                path: "seed".into(),
                value: serde_json::Value::from(seed),
                text: seed.to_string(),
            });
            runs.push(SweepRun {
                index,
                replicate,
                seed,
                values: values.clone(),
                overrides,
            });
        }
    }
    Ok(Sweep {
        raw,
        base,
        base_text,
        parameters,
        runs,
    })
}

/// Reads and expands a sweep file.
pub fn load_sweep(path: &Path, limits: Limits) -> Result<Sweep, ScenarioError> {
    let bytes = crate::load::read_scenario_file(path)?;
    parse_sweep(path, &bytes, limits)
}

/// The scenario of one run: the base with the run's overrides.
pub fn run_scenario(base: &RawScenario, run: &SweepRun) -> Result<RawScenario, ScenarioError> {
    let ovs = run
        .overrides
        .iter()
        .map(SweepOverride::to_override)
        .collect::<Result<Vec<_>, _>>()?;
    apply_overrides(base, &ovs)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SWEEP: &str = r#"(
        base: Inline((steps: 5, seed: 0,
            sources: [(position: (x: 1.0, y: 1.0), field: Gaussian(sigma: 0.1))],
            vehicles: [(kind: "2b", pose: (x: 0.5, y: 0.5, theta: 0.0))])),
        seed: 9,
        replicates: 2,
        parameters: [
            (path: "vehicles[0].gain", values: [5.0, 10, 20]),
            (path: "world.boundary", values: ["Torus", "SeedJump"]),
            (path: "sources[0].field", values: ["Gaussian(sigma: 0.5)"]),
            (path: "vehicles[0].kind", values: ["2a"]),
            (path: "sources[0].amplitude", range: (start: 0.5, stop: 1.5, count: 3)),
        ],
    )"#;

    #[test]
    fn expands_to_a_grid_with_derived_seeds() {
        let sweep = parse_sweep(Path::new("s.ron"), SWEEP.as_bytes(), Limits::default()).unwrap();
        assert_eq!(sweep.runs.len(), 3 * 2 * 3 * 2);
        let last = sweep.runs.last().unwrap();
        assert_eq!(last.index, 35);
        assert_eq!(last.replicate, 1);
        assert_eq!(last.values[0], SweepValue::Integer(20));
        assert_eq!(sweep.runs[0].values[0], SweepValue::Number(5.0));
        assert_eq!(last.values[4], SweepValue::Number(1.5));
        let seeds: std::collections::HashSet<u64> = sweep.runs.iter().map(|r| r.seed).collect();
        assert_eq!(seeds.len(), 36, "every run has its own seed");
        let scenario = run_scenario(&sweep.base, &sweep.runs[1]).unwrap();
        assert_eq!(scenario.seed, sweep.runs[1].seed);
        assert_eq!(scenario.sources[0].amplitude, 0.5);
        assert_eq!(
            run_scenario(&sweep.base, &sweep.runs[7])
                .unwrap()
                .world
                .boundary,
            swarm_core::Boundary::SeedJump
        );
        assert_eq!(scenario.vehicles[0].kind, "2a");
        assert_eq!(
            scenario.sources[0].field,
            swarm_core::FieldShape::Gaussian { sigma: 0.5 }
        );
        assert_eq!(scenario.world.boundary, swarm_core::Boundary::Torus);
    }

    #[test]
    fn refuses_bad_sweeps_with_the_field() {
        let bad = |from: &str, to: &str| {
            let text = SWEEP.replace(from, to);
            assert_ne!(text, SWEEP, "{from}");
            parse_sweep(Path::new("s.ron"), text.as_bytes(), Limits::default())
                .unwrap_err()
                .to_string()
        };
        assert!(bad("replicates: 2", "replicates: 0").contains("replicates"));
        assert!(bad("values: [5.0, 10, 20]", "values: []").contains("parameters[0].values"));
        assert!(bad("count: 3", "count: 0").contains("parameters[4].range.count"));
        assert!(bad("\"Torus\", \"SeedJump\"", "\"Donut\"").contains("Donut"));
        assert!(bad("vehicles[0].gain", "vehicles[3].gain").contains("vehicles"));
        assert!(
            bad(
                "vehicles[0].gain\", values: [5.0, 10, 20]",
                "seed\", values: [1]"
            )
            .contains("seed")
        );
        assert!(bad("count: 3", "count: 1000000").contains("limit"));
        assert!(bad("seed: 9,", "seed: 9, colour: 3,").contains("colour"));
    }
}
