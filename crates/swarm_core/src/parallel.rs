//! How per-agent systems spread their work over threads.

use bevy_ecs::resource::Resource;

/// Below this many agents the per-agent systems run on the calling thread.
///
/// Dispatching a batch to the task pool costs more than stepping a few thousand vehicles.
pub const PARALLEL_THRESHOLD: usize = 4096;

/// Below this many vehicles the packed engine steps its packs on the calling thread: a
/// packed vehicle costs about a tenth of a general one, so dispatch pays off later.
pub const PACKED_PARALLEL_THRESHOLD: usize = 32_768;

/// Whether per-agent systems run on the compute task pool, chosen once from the agent count.
///
/// The choice never changes results: every per-agent system reads and writes only its own
/// agent's components and shared read-only resources, so any split gives the same bits.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Parallelism {
    /// Run on the task pool.
    pub enabled: bool,
    /// Agents per task when enabled.
    pub batch_size: usize,
}

impl Parallelism {
    /// The mode for `n_agents` agents on the general systems.
    pub fn for_agents(n_agents: usize) -> Self {
        Parallelism {
            enabled: n_agents >= PARALLEL_THRESHOLD,
            batch_size: 2048,
        }
    }

    /// The mode for `n_agents` vehicles on the packed engine.
    pub fn for_packed(n_agents: usize) -> Self {
        Parallelism {
            enabled: n_agents >= PACKED_PARALLEL_THRESHOLD,
            batch_size: 2048,
        }
    }
}

/// Sizes bevy's compute task pool, which runs `par_iter_mut`, and returns its thread count.
///
/// The pool is global and can be set once per process; a later call returns the size of the
/// pool that already exists.
pub fn init_compute_pool(threads: usize) -> usize {
    let pool = bevy_tasks::ComputeTaskPool::get_or_init(|| {
        bevy_tasks::TaskPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name("swarm".into())
            .build()
    });
    pool.thread_num()
}

/// Runs `$body` for each item of `$query`, serially or on the task pool as `$par` says.
macro_rules! for_each_agent {
    ($query:expr, $par:expr, |$item:pat_param| $body:expr) => {{
        let par: $crate::parallel::Parallelism = $par;
        if par.enabled {
            $query
                .par_iter_mut()
                .batching_strategy(bevy_ecs::batching::BatchingStrategy::fixed(par.batch_size))
                .for_each(|$item| $body);
        } else {
            $query.iter_mut().for_each(|$item| $body);
        }
    }};
}
pub(crate) use for_each_agent;
