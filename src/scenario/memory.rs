//! What a run allocates, estimated before anything is allocated, against the memory the process
//! may use: a setup that would not fit is refused with the estimate and the limit, rather than
//! killed by the kernel or aborted by the allocator halfway.
//!
//! The figures are what the code allocates, per item (checked against measured peaks by
//! `tests/memory.rs`):
//! - a grid cell: its start index in the fluid grid (or the domains' windows of it), and in the
//!   wall grid of the world the setup and the running simulation share: 8 bytes;
//! - a fluid particle, on every backend: the snapshot with its columns and its cell index, the
//!   scratch buffer, the id-ordered copy an output makes: three particles, the columns, the
//!   neighbour notes (`solver::near`) and 4 bytes (the setup's own copy is handed to the
//!   simulation, not kept), the step scratch where the run's program keeps one, and what the
//!   backend adds (`BackendConfig::memory_cost` in `backend`);
//! - a wall particle: its position, its columns, its cell index and cell entry: 32 bytes.

use super::SetupError;

pub const BYTES_PER_CELL: f64 = 8.0;
pub const BYTES_PER_FLUID_PARTICLE: f64 = (3 * std::mem::size_of::<crate::particle::Particle>()
    + crate::solver::Columns::BYTES_PER_PARTICLE
    + crate::solver::near::NearRows::BYTES_PER_PARTICLE
    + std::mem::size_of::<u32>()) as f64;
pub const BYTES_PER_WALL_PARTICLE: f64 = 32.0;
/// Address space a worker thread reserves beyond what it touches: its stack (2 MiB) and the
/// allocator's arena (64 MiB with glibc). Counted against `ulimit -v` only.
pub const ADDRESS_SPACE_PER_THREAD: f64 = 66.0 * 1048576.0;

/// The share of the machine's (or the cgroup's) free memory a run may plan to take: the rest is
/// for the system, the page cache and the outputs' buffers.
pub const USABLE_SHARE: f64 = 0.9;

/// The sizes a setup's memory depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub fluid_particles: u64,
    pub boundary_particles: u64,
    pub cells: f64,
    /// Whether the run's program keeps a step scratch slot per particle
    /// ([`crate::solver::StepScratchSlots`]).
    pub step_scratch: bool,
}

/// What a backend adds to a run's memory: bytes per fluid particle, and its worker threads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BackendCost {
    pub bytes_per_particle: f64,
    pub threads: usize,
}

impl Estimate {
    /// Bytes a run of this setup allocates on a backend that costs `backend`.
    pub fn bytes(&self, backend: BackendCost) -> f64 {
        let scratch = if self.step_scratch {
            crate::solver::StepScratchSlots::BYTES_PER_PARTICLE as f64
        } else {
            0.0
        };
        self.fluid_particles as f64
            * (BYTES_PER_FLUID_PARTICLE + scratch + backend.bytes_per_particle)
            + self.boundary_particles as f64 * BYTES_PER_WALL_PARTICLE
            + self.cells * BYTES_PER_CELL
    }

    /// Refuses what would not fit in the memory this process may still allocate.
    pub fn check(&self, backend: BackendCost) -> Result<(), SetupError> {
        let needed = self.bytes(backend);
        let reserve = backend.threads.max(1) as f64 * ADDRESS_SPACE_PER_THREAD;
        let (available, limit) = memory_limit(reserve);
        let particles = self.fluid_particles + self.boundary_particles;
        if particles > u32::MAX as u64 || needed > available as f64 {
            let grid_costs_more = self.cells * BYTES_PER_CELL
                > self.fluid_particles as f64 * BYTES_PER_FLUID_PARTICLE;
            return Err(SetupError::TooLarge {
                particles,
                cells: self.cells.min(u64::MAX as f64) as u64,
                needed_mib: (needed / 1048576.0).ceil() as u64,
                available_mib: available >> 20,
                limit,
                grid_costs_more,
            });
        }
        Ok(())
    }
}

/// The memory this process may still allocate, and which limit says so: the least of the
/// machine's available memory, what its cgroup still allows, and what its address-space limit
/// (`ulimit -v`) leaves beside what it has already mapped and `address_space_reserve`.
pub fn memory_limit(address_space_reserve: f64) -> (u64, &'static str) {
    let share = |bytes: u64| (bytes as f64 * USABLE_SHARE) as u64;
    let mut limits = vec![(
        share(proc_value("/proc/meminfo", "MemAvailable:").unwrap_or(4 << 30)),
        "90% of the memory available",
    )];
    if let Some(free) = cgroup_free() {
        limits.push((share(free), "90% of what the cgroup's memory limit leaves"));
    }
    if let Some(limit) = address_space_limit() {
        let mapped = proc_value("/proc/self/status", "VmSize:").unwrap_or(0);
        limits.push((
            limit.saturating_sub(mapped + address_space_reserve as u64),
            "the address-space limit (ulimit -v)",
        ));
    }
    limits
        .into_iter()
        .min_by_key(|l| l.0)
        .unwrap_or((4 << 30, ""))
}

/// A `NAME: value kB` line of a /proc file, in bytes.
fn proc_value(file: &str, name: &str) -> Option<u64> {
    let text = std::fs::read_to_string(file).ok()?;
    let line = text.lines().find(|l| l.starts_with(name))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// What the cgroup (v2, or v1) of this process still allows, if it sets a limit.
fn cgroup_free() -> Option<u64> {
    let read = |p: &str| -> Option<u64> { std::fs::read_to_string(p).ok()?.trim().parse().ok() };
    let own = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    for line in own.lines() {
        let mut parts = line.splitn(3, ':');
        let (_, controllers, path) = (parts.next()?, parts.next()?, parts.next()?);
        let (limit, usage) = if controllers.is_empty() {
            let dir = format!("/sys/fs/cgroup{path}");
            (
                read(&format!("{dir}/memory.max")),
                read(&format!("{dir}/memory.current")),
            )
        } else if controllers.split(',').any(|c| c == "memory") {
            let dir = format!("/sys/fs/cgroup/memory{path}");
            (
                read(&format!("{dir}/memory.limit_in_bytes")),
                read(&format!("{dir}/memory.usage_in_bytes")),
            )
        } else {
            continue;
        };
        // "max" (no limit) does not parse; a v1 "no limit" is a huge number.
        if let Some(limit) = limit.filter(|&l| l < 1 << 60) {
            return Some(limit.saturating_sub(usage.unwrap_or(0)));
        }
    }
    None
}

/// `RLIMIT_AS`, where one is set.
fn address_space_limit() -> Option<u64> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes one rlimit into the struct it is given, which lives on the stack.
    let ok = unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut limit) } == 0;
    // rlim_t is u64 on 64-bit Linux, not everywhere.
    #[allow(clippy::unnecessary_cast)]
    (ok && limit.rlim_cur != libc::RLIM_INFINITY).then_some(limit.rlim_cur as u64)
}
