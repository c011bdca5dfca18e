//! The metrics of a run, and the summary table of a sweep: what `swarm sweep collect`
//! computes.

use std::str::FromStr;

use swarm_scenario::Scenario;

use crate::error::{Error, Result};
use crate::run_dir::RunDir;
use crate::sweep::SweepIndex;
use crate::trajectory::read_trajectory;

/// The metrics of a run, in the summary's column order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// The mean over vehicles of the distance to the nearest source at the last record.
    FinalDistance,
    /// The mean over every record of every vehicle of the distance to the nearest source.
    MeanDistance,
    /// The mean over vehicles and records of the distance moved per step, leaving out jumps
    /// across the world by the seed's edge rule.
    MeanSpeed,
    /// The fraction of records in which a vehicle is nearer a source than `near`.
    TimeNear,
    /// Vehicles touching an obstacle or a wall, counted every step and summed over the run
    /// (`run.json`'s `contacts.obstacle`; 0 for a run without bodies).
    WallContacts,
    /// Pairs of vehicles in contact, counted every step and summed over the run
    /// (`run.json`'s `contacts.vehicle_pairs`; 0 for a run without contacts).
    VehicleContacts,
}

impl Metric {
    /// Every metric, in column order.
    pub const ALL: [Metric; 6] = [
        Metric::FinalDistance,
        Metric::MeanDistance,
        Metric::MeanSpeed,
        Metric::TimeNear,
        Metric::WallContacts,
        Metric::VehicleContacts,
    ];

    /// Its name, as `--metric` and the summary's header spell it.
    pub fn name(self) -> &'static str {
        match self {
            Metric::FinalDistance => "final_distance",
            Metric::MeanDistance => "mean_distance",
            Metric::MeanSpeed => "mean_speed",
            Metric::TimeNear => "time_near",
            Metric::WallContacts => "wall_contacts",
            Metric::VehicleContacts => "vehicle_contacts",
        }
    }
}

impl FromStr for Metric {
    type Err = Error;

    fn from_str(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|m| m.name()).collect();
                Error::Other(format!(
                    "unknown metric {name:?}; the metrics are {}",
                    names.join(", ")
                ))
            })
    }
}

/// Every metric of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Metrics {
    /// [`Metric::FinalDistance`].
    pub final_distance: f64,
    /// [`Metric::MeanDistance`].
    pub mean_distance: f64,
    /// [`Metric::MeanSpeed`].
    pub mean_speed: f64,
    /// [`Metric::TimeNear`].
    pub time_near: f64,
    /// [`Metric::WallContacts`].
    pub wall_contacts: u64,
    /// [`Metric::VehicleContacts`].
    pub vehicle_contacts: u64,
}

impl Metrics {
    /// One metric.
    pub fn get(&self, metric: Metric) -> f64 {
        match metric {
            Metric::FinalDistance => self.final_distance,
            Metric::MeanDistance => self.mean_distance,
            Metric::MeanSpeed => self.mean_speed,
            Metric::TimeNear => self.time_near,
            Metric::WallContacts => self.wall_contacts as f64,
            Metric::VehicleContacts => self.vehicle_contacts as f64,
        }
    }

    /// Reads the trajectory of `run`, which ran `scenario`, and computes its metrics, with
    /// "near" meaning nearer a source than `near`.
    pub fn of_run(run: &RunDir, scenario: &Scenario, near: f64) -> Result<Metrics> {
        let bounds = scenario.config.bounds;
        let sources = &scenario.config.sources.0;
        if sources.is_empty() {
            return Err(Error::Other(format!(
                "{}: the metrics need at least one source",
                run.scenario_path().display()
            )));
        }
        let n = scenario.n_agents as usize;
        let mut last: Vec<Option<(u64, glam::DVec2)>> = vec![None; n];
        let (mut dist_sum, mut dist_n, mut near_n) = (0.0, 0u64, 0u64);
        let (mut speed_sum, mut speed_n) = (0.0, 0u64);
        let size = bounds.size();
        read_trajectory(run, n, |row| {
            let (step, id, p) = (row.step, row.id, row.position);
            let d = swarm_core::nearest_source_distance(sources, &bounds, step, p);
            dist_sum += d;
            dist_n += 1;
            near_n += u64::from(d < near);
            if let Some((s0, p0)) = last[id] {
                let delta = bounds.offset(p0, p);
                // A jump across the world by the seed's edge rule is not motion.
                if step > s0 && delta.x.abs() <= 0.5 * size.x && delta.y.abs() <= 0.5 * size.y {
                    speed_sum += delta.length() / (step - s0) as f64;
                    speed_n += 1;
                }
            }
            last[id] = Some((step, p));
        })?;
        if dist_n == 0 {
            return Err(Error::Other(format!(
                "the trajectory in {} holds no rows",
                run.path().display()
            )));
        }
        let finals: Vec<f64> = last
            .iter()
            .flatten()
            .map(|(step, p)| swarm_core::nearest_source_distance(sources, &bounds, *step, *p))
            .collect();
        // Contacts are counted only where bodies resolve; `run.json` holds the sums.
        let contacts = if scenario.config.resolves_bodies() {
            run.manifest()?.contacts.unwrap_or_default()
        } else {
            Default::default()
        };
        Ok(Metrics {
            final_distance: finals.iter().sum::<f64>() / finals.len().max(1) as f64,
            mean_distance: dist_sum / dist_n as f64,
            mean_speed: if speed_n > 0 {
                speed_sum / speed_n as f64
            } else {
                0.0
            },
            time_near: near_n as f64 / dist_n as f64,
            wall_contacts: contacts.obstacle,
            vehicle_contacts: contacts.vehicle_pairs,
        })
    }
}

/// `summary.csv`: `index,replicate,seed`, the parameters, then every metric, a row per run
/// of `index`, with `metrics` in the same order.
pub fn summary_csv(index: &SweepIndex, metrics: &[Metrics]) -> String {
    let mut csv = String::from("index,replicate,seed");
    for p in &index.parameters {
        csv.push(',');
        csv.push_str(&csv_field(p));
    }
    for m in Metric::ALL {
        csv.push(',');
        csv.push_str(m.name());
    }
    csv.push('\n');
    for (entry, m) in index.runs.iter().zip(metrics) {
        let r = &entry.run;
        csv.push_str(&format!("{},{},{}", r.index, r.replicate, r.seed));
        for v in &r.values {
            csv.push(',');
            csv.push_str(&csv_field(&v.to_text()));
        }
        for metric in Metric::ALL {
            match metric {
                // Counts, written as integers.
                Metric::WallContacts => csv.push_str(&format!(",{}", m.wall_contacts)),
                Metric::VehicleContacts => csv.push_str(&format!(",{}", m.vehicle_contacts)),
                _ => csv.push_str(&format!(",{}", m.get(metric))),
            }
        }
        csv.push('\n');
    }
    csv
}

/// Quotes a CSV field when it holds a comma, a quote or a line break.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_metric_is_found_by_its_name_and_no_other() {
        for m in Metric::ALL {
            assert_eq!(m.name().parse::<Metric>().unwrap(), m);
        }
        let err = "speed".parse::<Metric>().unwrap_err().to_string();
        assert!(
            err.contains(
                "final_distance, mean_distance, mean_speed, time_near, wall_contacts, vehicle_contacts"
            ),
            "{err}"
        );
    }

    #[test]
    fn csv_fields_are_quoted_only_when_they_must_be() {
        assert_eq!(csv_field("gain"), "gain");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
    }
}
