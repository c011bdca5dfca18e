//! How the systems spread their work over threads.

use bevy_ecs::resource::Resource;

/// From this many vehicles up, the vehicle phases run on the compute task pool: below it,
/// dispatching a batch costs more than stepping the vehicles.
pub const PARALLEL_THRESHOLD: usize = 32_768;

/// The same threshold when vehicles sense carried sources, which costs about ten times as
/// much per vehicle (a scalar read of the field per lane), so dispatch pays off earlier.
pub const MUTUAL_PARALLEL_THRESHOLD: usize = 4096;

/// Whether systems run on the compute task pool.
///
/// The choice never changes results: every per-vehicle phase reads and writes only its own
/// vehicle's components and shared read-only resources, and the only sums across vehicles
/// (the carried sources' grid) run in a fixed order of fixed chunks, so any split gives the
/// same bits.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Parallelism {
    /// By the number of vehicles ([`PARALLEL_THRESHOLD`], [`MUTUAL_PARALLEL_THRESHOLD`]).
    #[default]
    Auto,
    /// Always on the calling thread.
    Serial,
    /// On the task pool whenever it has more than one thread.
    Parallel,
}

impl Parallelism {
    /// Whether a system over `n` vehicles runs on the pool; `mutual` when they sense carried
    /// sources. Never with a pool of one thread: bevy's scopes also run tasks on the calling
    /// thread, so a one-thread pool would put two threads to work.
    pub fn enabled_for(self, n: usize, mutual: bool) -> bool {
        if pool_threads() <= 1 {
            return false;
        }
        match self {
            Parallelism::Auto => {
                n >= if mutual {
                    MUTUAL_PARALLEL_THRESHOLD
                } else {
                    PARALLEL_THRESHOLD
                }
            }
            Parallelism::Serial => false,
            Parallelism::Parallel => true,
        }
    }
}

/// The compute task pool's thread count (1 when there is none yet).
pub(crate) fn pool_threads() -> usize {
    bevy_tasks::ComputeTaskPool::try_get().map_or(1, |pool| pool.thread_num())
}

/// Sizes bevy's compute task pool, which runs the parallel systems, and returns its thread
/// count.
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
