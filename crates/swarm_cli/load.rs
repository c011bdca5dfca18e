//! Loading scenarios for every command: `--set` overrides, and the limits a scenario is
//! checked against (the vehicle limit, and the memory this process may still allocate).

use std::path::Path;

use anyhow::Result;
use swarm_scenario::{Limits, Override, Scenario};

/// Memory this process may still allocate: the least of the system's `MemAvailable`, the
/// headroom of its memory cgroup (v2 or v1, as on a Slurm node or in a container), and what
/// its address-space and data limits (`ulimit -v`, `ulimit -d`) leave. `None` when nothing
/// says.
pub fn available_memory() -> Option<u64> {
    [meminfo_available(), cgroup_headroom(), rlimit_headroom()]
        .into_iter()
        .flatten()
        .min()
}

/// A `Key: N kB` line of a `/proc` file, in bytes.
fn proc_kib(path: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kib: u64 = line[key.len()..].split_whitespace().next()?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

fn meminfo_available() -> Option<u64> {
    proc_kib("/proc/meminfo", "MemAvailable:")
}

fn read_u64(path: &str) -> Option<u64> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

/// The memory cgroup's limit less its usage. Its directory is looked up from
/// `/proc/self/cgroup`, falling back to the root of the mount, which is what a container sees.
fn cgroup_headroom() -> Option<u64> {
    let own = std::fs::read_to_string("/proc/self/cgroup").unwrap_or_default();
    let mut candidates: Vec<(String, String)> = Vec::new();
    for line in own.lines() {
        let mut parts = line.splitn(3, ':');
        let (Some(_), Some(controllers), Some(path)) = (parts.next(), parts.next(), parts.next())
        else {
            continue;
        };
        if controllers.is_empty() {
            let dir = format!("/sys/fs/cgroup{path}");
            candidates.push((format!("{dir}/memory.max"), format!("{dir}/memory.current")));
        } else if controllers.split(',').any(|c| c == "memory") {
            let dir = format!("/sys/fs/cgroup/memory{path}");
            candidates.push((
                format!("{dir}/memory.limit_in_bytes"),
                format!("{dir}/memory.usage_in_bytes"),
            ));
        }
    }
    candidates.push((
        "/sys/fs/cgroup/memory.max".into(),
        "/sys/fs/cgroup/memory.current".into(),
    ));
    candidates.push((
        "/sys/fs/cgroup/memory/memory.limit_in_bytes".into(),
        "/sys/fs/cgroup/memory/memory.usage_in_bytes".into(),
    ));
    candidates.into_iter().find_map(|(limit, usage)| {
        let limit = read_u64(&limit)?;
        // "max" (v2) does not parse, and v1 writes a page-rounded i64::MAX: no limit.
        if limit >= 1 << 60 {
            return None;
        }
        Some(limit.saturating_sub(read_u64(&usage).unwrap_or(0)))
    })
}

/// What `RLIMIT_AS` and `RLIMIT_DATA` leave beyond the address space and data in use.
fn rlimit_headroom() -> Option<u64> {
    use rustix::process::{Resource, getrlimit};
    let room = |resource, used: Option<u64>| {
        let limit = getrlimit(resource).current?;
        Some(limit.saturating_sub(used.unwrap_or(0)))
    };
    [
        room(Resource::As, proc_kib("/proc/self/status", "VmSize:")),
        room(Resource::Data, proc_kib("/proc/self/status", "VmData:")),
    ]
    .into_iter()
    .flatten()
    .min()
}

/// The limits `swarm run` checks a scenario against: at most `max_vehicles` vehicles, and
/// what this process may still allocate (the system's available memory, its cgroup's
/// headroom and its rlimits).
pub fn run_limits(max_vehicles: u64) -> Limits {
    Limits {
        max_vehicles,
        available_memory: available_memory(),
    }
}

/// Parses the `--set` flags.
pub fn parse_overrides(specs: &[String]) -> Result<Vec<Override>> {
    specs
        .iter()
        .map(|s| Override::parse(s).map_err(anyhow::Error::from))
        .collect()
}

/// Loads a scenario with overrides, checked against the vehicle limit and free memory.
pub fn load_scenario(
    path: &Path,
    overrides: &[Override],
    max_vehicles: u64,
) -> Result<(Vec<u8>, Scenario)> {
    Ok(swarm_scenario::load(
        path,
        overrides,
        run_limits(max_vehicles),
    )?)
}
