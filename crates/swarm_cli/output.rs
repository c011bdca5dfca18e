//! Output directories as the command line names them, and `--record-ids`.

use std::fs;
use std::path::Path;

use anyhow::{Context, Result, bail};
use swarm_study::disk::is_nonempty_dir;

/// Makes sure `dir` can take a run's outputs: it is created if missing, an empty one is
/// accepted, and one holding anything is refused unless `force` is set.
pub fn prepare_dir(dir: &Path, force: bool, what: &str) -> Result<()> {
    check_dir(dir, force, what)?;
    fs::create_dir_all(dir).with_context(|| format!("cannot create {what} {}", dir.display()))?;
    Ok(())
}

/// The check of `prepare_dir`, without creating anything.
pub fn check_dir(dir: &Path, force: bool, what: &str) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("{what} {} exists and is not a directory", dir.display());
    }
    if is_nonempty_dir(dir)? && !force {
        bail!(
            "{what} {} already holds results; pass --force to replace them, or choose another directory",
            dir.display()
        );
    }
    Ok(())
}

/// A list of vehicle ids as sorted, disjoint, inclusive ranges; it is expanded only once it
/// has been checked against the scenario, so that a long range costs nothing before then.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IdList(pub Vec<(usize, usize)>);

impl IdList {
    /// The largest id, if any.
    pub fn last(&self) -> Option<usize> {
        self.0.last().map(|r| r.1)
    }

    /// How many ids it holds.
    pub fn len(&self) -> u64 {
        self.0.iter().map(|(a, b)| (b - a + 1) as u64).sum()
    }

    /// Every id, in order.
    pub fn expand(&self) -> Vec<usize> {
        self.0.iter().flat_map(|&(a, b)| a..=b).collect()
    }
}

/// Parses `--record-ids`: `0,5,10-20`, into sorted, merged ranges.
pub fn parse_ids(text: &str) -> std::result::Result<IdList, String> {
    let mut ranges = Vec::new();
    for part in text.split(',') {
        let part = part.trim();
        let bad = || {
            format!(
                "{:?} is not a vehicle id or a range such as 10-20",
                part.chars().take(40).collect::<String>()
            )
        };
        let range = match part.split_once('-') {
            Some((a, b)) => {
                let (a, b): (usize, usize) = (
                    a.trim().parse().map_err(|_| bad())?,
                    b.trim().parse().map_err(|_| bad())?,
                );
                if b < a {
                    return Err(format!("the range {part} is empty"));
                }
                (a, b)
            }
            None => {
                let id = part.parse().map_err(|_| bad())?;
                (id, id)
            }
        };
        ranges.push(range);
    }
    ranges.sort_unstable();
    let mut merged: Vec<(usize, usize)> = Vec::with_capacity(ranges.len());
    for (a, b) in ranges {
        match merged.last_mut() {
            Some(last) if a <= last.1.saturating_add(1) => last.1 = last.1.max(b),
            _ => merged.push((a, b)),
        }
    }
    Ok(IdList(merged))
}
