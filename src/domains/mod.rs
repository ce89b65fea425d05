//! Workers that own their part of the tank: domain decomposition over a mesh of actors.
//!
//! The grid's columns are cut into one slab per domain ([`partition`]), balanced by fluid
//! particles. A domain keeps its particles between steps, and each step:
//!
//! 1. builds its local set: its last step's results, those its neighbours sent (their particles
//!    now in its slab, and those in the columns just outside it, its *halo*), and any the
//!    coordinator forwarded from farther away; sorts them, in one pass, into a
//!    [window](crate::grid::Grid::window) of the grid (its slab and one column each side), by
//!    cell and within a cell by id, leaving out its particles that moved out of the window;
//! 2. runs the density phase on its own particles, row band by row band, and sends each neighbour
//!    the new density and pressure of its particles in that neighbour's halo column;
//! 3. once both neighbours' values are in, runs the forces phase on its own particles;
//! 4. sends each neighbour the particles it now needs (by their new column), and reports to the
//!    coordinator its largest speed and acceleration (for the next time step) and any particle
//!    that moved farther than a neighbour.
//!
//! The coordinator combines those K reports into the next step's dt: it does no O(n) work. The
//! series' measurements are [tallies](crate::diagnostics::Tally) each domain makes of its own
//! particles, and the coordinator gathers particles only when an output asks for them.
//!
//! A domain holds its particles in two buffers that trade roles every phase (the sort's source
//! and destination, a phase's input and output), so the run holds each particle about twice,
//! with its columns, and allocates nothing per step once the buffers have grown. Every domain sees each of its
//! particles' cell rows exactly as the whole grid does (same particles, same order), so the
//! neighbour sums, and with them the results, are bit for bit those of every other backend.
//!
//! The protocol is a state machine ([`Domain`], an [`actors::mesh::Peer`]): it never waits in a
//! handler, so it runs on either mesh runtime, threads with crossbeam-channel mailboxes or actix
//! actors holding each other's addresses.

#[cfg(feature = "mpi")]
pub mod mpi;
pub mod partition;

use crate::backend::{BackendConfig, BackendError, BackendKind};
use crate::diagnostics::{Diagnostics, Tally};
use crate::grid::Grid;
use crate::particle::Particle;
use crate::solver::{FaultInjection, Phase, Snapshot, StepContext, World};
use crate::stats::WorkerCounters;
use actors::mesh::{ActixMesh, ChannelMesh, Mesh, Outbox, Peer, Silence};
use partition::Partition;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// One phase of one domain, for `--trace`: on the wall clock, which every process of a machine
/// shares, so that a domain on another MPI rank can be drawn beside rank 0's threads
/// ([`crate::io::trace`] turns each into a slice on the domain's own track).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct TraceSpan {
    pub phase: Phase,
    pub start_unix_us: u64,
    pub duration_us: u64,
}

impl TraceSpan {
    fn since(phase: Phase, start: Instant) -> Self {
        let duration = start.elapsed();
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Self {
            phase,
            start_unix_us: now.saturating_sub(duration).as_micros() as u64,
            duration_us: duration.as_micros() as u64,
        }
    }

    /// Hands the span to the trace recorder, as an event of domain `domain`.
    fn emit(self, domain: usize) {
        tracing::info!(
            domain,
            phase = %self.phase,
            start_unix_us = self.start_unix_us,
            duration_us = self.duration_us,
            "domain span"
        );
    }
}

/// Which neighbour a message comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Side {
    Left = 0,
    Right = 1,
}

/// The new density and pressure of one particle, for a neighbour's halo.
pub type PressureValue = (u32, f32, f32);

#[derive(Serialize, Deserialize)]
pub enum ToDomain {
    /// Run step `step` with `dt_s`; `far` are particles forwarded from beyond the neighbours.
    Step {
        step: u64,
        dt_s: f32,
        far: Vec<Particle>,
        /// Whether to record the step's [`TraceSpan`]s.
        trace: bool,
    },
    /// From the neighbour on `Side`: its particles that this domain needs next step.
    Exchange(Side, Vec<Particle>),
    /// From the neighbour on `Side`: the new density and pressure of this domain's halo.
    Pressure(Side, Vec<PressureValue>),
    /// Send the coordinator this domain's particles.
    Gather,
    /// Send the coordinator the [`Tally`] of this domain's particles.
    Measure,
    /// Send the coordinator how many of the particles this domain computed last are in each
    /// column of the whole grid now.
    Count,
    /// Test-only: make a phase fail.
    Fault(FaultInjection),
}

#[derive(Serialize, Deserialize)]
pub enum Report {
    Done {
        domain: usize,
        /// How many particles it owned this step.
        owned: usize,
        v2_max: f32,
        a2_max: f32,
        /// Particles for domains other than the neighbours, with their domain.
        far: Vec<(usize, Particle)>,
        counters: Box<WorkerCounters>,
        /// Its phases' spans, when the run is traced.
        spans: Vec<TraceSpan>,
    },
    /// The domain's particles in its snapshot's order, and how many of them are in each row of
    /// cells: the whole grid's order is each row's particles of domain 0, then of domain 1, …
    Gathered {
        domain: usize,
        per_row: Vec<u32>,
        particles: Vec<Particle>,
    },
    Measured(Box<Tally>),
    /// Per column of the whole grid, how many of the domain's particles are in it.
    Counted(Vec<usize>),
    Failed {
        phase: Phase,
        failure: BackendError,
    },
}

enum Stage {
    AwaitStep,
    AwaitPressure(StepContext),
}

/// One domain: a slab of columns and the particles in it.
pub struct Domain {
    index: usize,
    partition: Arc<Partition>,
    world: Arc<World>,
    columns: Range<usize>,
    snapshot: Snapshot,
    /// A phase's results, at the local indices: between steps, the owned particles' new values
    /// at the indices of the owned bands of `snapshot` (which still holds them as sorted).
    results: Vec<Particle>,
    exchange: [Option<Vec<Particle>>; 2],
    pressure: [Option<Vec<PressureValue>>; 2],
    step: Option<(u64, f32, Vec<Particle>)>,
    stage: Stage,
    counters: WorkerCounters,
    /// Whether to record [`TraceSpan`]s this step (the coordinator records a `--trace`; a
    /// domain on another MPI rank has no recorder of its own, so it sends them).
    trace: bool,
    spans: Vec<TraceSpan>,
}

/// What a domain starts from: all a transport sends to start one elsewhere.
#[derive(Serialize, Deserialize)]
pub struct DomainSeed {
    index: usize,
    partition: Arc<Partition>,
    world: Arc<World>,
    /// The domain's window of the grid: its slab and a column each side.
    window: Grid,
    /// Its particles and its halo's.
    local: Vec<Particle>,
}

impl DomainSeed {
    fn new(
        index: usize,
        partition: Arc<Partition>,
        world: Arc<World>,
        grid: &Grid,
        local: Vec<Particle>,
    ) -> Self {
        let columns = partition.range(index);
        let first = columns.start.saturating_sub(1);
        let window = grid.window(first, columns.end + 1 - first);
        Self {
            index,
            partition,
            world,
            window,
            local,
        }
    }
}

impl From<DomainSeed> for Domain {
    fn from(seed: DomainSeed) -> Self {
        let DomainSeed {
            index,
            partition,
            world,
            window,
            local,
        } = seed;
        let columns = partition.range(index);
        let mut domain = Self {
            index,
            partition,
            world,
            columns,
            snapshot: Snapshot::new(Vec::new(), window),
            results: Vec::new(),
            exchange: [None, None],
            pressure: [None, None],
            step: None,
            stage: Stage::AwaitStep,
            counters: WorkerCounters::default(),
            trace: false,
            spans: Vec::new(),
        };
        // Sorted at once, as after a step: the owned particles' values are in `results`, where
        // the outputs read them, and the halo is where the first step takes it from, as if the
        // neighbours had sent it.
        domain.snapshot.particles = local;
        domain.snapshot.sort(&mut domain.results, |_| {});
        domain.results.clear();
        domain.results.extend_from_slice(&domain.snapshot.particles);
        for side in [Side::Left, Side::Right] {
            let halo = domain.has(side).then(|| {
                let column = domain.halo_column(side);
                domain.particles_in(column..column + 1).collect()
            });
            domain.exchange[side as usize] = Some(halo.unwrap_or_default());
        }
        domain
    }
}

impl Domain {
    fn has(&self, side: Side) -> bool {
        match side {
            Side::Left => self.index > 0,
            Side::Right => self.index + 1 < self.partition.domains(),
        }
    }

    fn neighbour(&self, side: Side) -> usize {
        match side {
            Side::Left => self.index - 1,
            Side::Right => self.index + 1,
        }
    }

    /// Whether a message is in from every neighbour there is.
    fn complete<T>(&self, slots: &[Option<T>; 2]) -> bool {
        [Side::Left, Side::Right]
            .into_iter()
            .all(|s| !self.has(s) || slots[s as usize].is_some())
    }

    /// The local index ranges of the particles in whole-grid columns `columns`, row by row.
    fn bands(&self, columns: Range<usize>) -> Vec<Range<usize>> {
        (0..self.snapshot.grid.rows())
            .map(|row| self.snapshot.grid.band(row, columns.clone()))
            .filter(|r| !r.is_empty())
            .collect()
    }

    /// The snapshot's particles in whole-grid columns `columns`, row by row.
    fn particles_in(&self, columns: Range<usize>) -> impl Iterator<Item = Particle> + '_ {
        self.bands(columns)
            .into_iter()
            .flat_map(|band| &self.snapshot.particles[band])
            .copied()
    }

    /// Runs `phase` on the owned particles, band by band, writing each one's result at its own
    /// index of `out` (sized to the local set; the halo's entries are left as they were), and
    /// hands each band's results to `done` while they are in cache.
    fn run(
        &self,
        phase: Phase,
        ctx: StepContext,
        out: &mut Vec<Particle>,
        mut done: impl FnMut(&[Particle]),
    ) -> Result<(), Report> {
        out.resize(self.snapshot.particles.len(), Particle::default());
        for band in self.bands(self.columns.clone()) {
            let first = band.start;
            crate::solver::run_phase(
                phase,
                &mut out[band.clone()],
                first,
                &self.snapshot,
                &self.world,
                ctx,
            )
            .map_err(|error| Report::Failed {
                phase,
                failure: BackendError::Failed {
                    worker: self.index,
                    batch: self.index,
                    error,
                },
            })?;
            done(&out[band]);
        }
        Ok(())
    }

    /// The local indices of the halo: the columns just outside the slab.
    fn halo(&self) -> Vec<Range<usize>> {
        let mut bands = Vec::new();
        for side in [Side::Left, Side::Right] {
            if self.has(side) {
                let c = self.halo_column(side);
                bands.extend(self.bands(c..c + 1));
            }
        }
        bands
    }

    /// The whole-grid column just outside the slab on `side` (which must have a neighbour).
    fn halo_column(&self, side: Side) -> usize {
        match side {
            Side::Left => self.columns.start - 1,
            Side::Right => self.columns.end,
        }
    }

    /// Records a phase that began at `start`, when the run is traced.
    fn record(&mut self, phase: Phase, start: Instant) {
        if self.trace {
            self.spans.push(TraceSpan::since(phase, start));
        }
    }

    /// The sort and the density phase; then the pressures for the neighbours.
    fn density(
        &mut self,
        (step, dt_s, far): (u64, f32, Vec<Particle>),
        out: &mut Outbox<ToDomain, Report>,
    ) -> Result<StepContext, Report> {
        let start = Instant::now();
        // The local set: the owned particles of the last step's results that stay in the
        // window (the slab and its halo columns), then what came in, sorted straight into the
        // last snapshot's buffer; the results' buffer then takes the densities.
        let owned = self.bands(self.columns.clone());
        let sources: Vec<&[Particle]> = owned
            .into_iter()
            .map(|band| &self.results[band])
            .chain(self.exchange.iter().flatten().map(Vec::as_slice))
            .chain([far.as_slice()])
            .collect();
        self.snapshot.sort_from(&sources, |_| {});
        self.exchange = [None, None];
        let mut next = std::mem::take(&mut self.results);
        let ctx = StepContext { step, dt_s };
        // The owned particles' new densities, beside the halo as it came: the next snapshot.
        self.run(Phase::DensityPressure, ctx, &mut next, |_| {})?;
        for band in self.halo() {
            next[band.clone()].copy_from_slice(&self.snapshot.particles[band]);
        }
        std::mem::swap(&mut self.snapshot.particles, &mut next);
        self.results = next;
        for side in [Side::Left, Side::Right] {
            if self.has(side) {
                let column = match side {
                    Side::Left => self.columns.start,
                    Side::Right => self.columns.end - 1,
                };
                let values: Vec<PressureValue> = self
                    .bands(column..column + 1)
                    .into_iter()
                    .flatten()
                    .map(|i| {
                        let p = &self.snapshot.particles[i];
                        (p.id, p.density_kg_m3, p.pressure_pa)
                    })
                    .collect();
                self.counters.messages += 1;
                self.counters.bytes += (values.len() * std::mem::size_of::<PressureValue>()) as u64;
                out.send(
                    self.neighbour(side),
                    ToDomain::Pressure(opposite(side), values),
                );
            }
        }
        self.counters.busy += start.elapsed();
        self.record(Phase::DensityPressure, start);
        Ok(ctx)
    }

    /// The halo's pressures, the forces phase, and what goes where for the next step.
    fn forces(
        &mut self,
        ctx: StepContext,
        out: &mut Outbox<ToDomain, Report>,
    ) -> Result<(), Report> {
        let start = Instant::now();
        for side in [Side::Left, Side::Right] {
            let Some(values) = self.pressure[side as usize].take() else {
                continue;
            };
            let column = self.halo_column(side);
            let halo: Vec<usize> = self
                .bands(column..column + 1)
                .into_iter()
                .flatten()
                .collect();
            if halo.len() != values.len() {
                return Err(self.lost(side, "its halo values do not match its halo"));
            }
            for (i, (id, density, pressure)) in halo.into_iter().zip(values) {
                let p = &mut self.snapshot.particles[i];
                if p.id != id {
                    return Err(self.lost(side, "its halo values are for other particles"));
                }
                p.density_kg_m3 = density;
                p.pressure_pa = pressure;
            }
        }
        self.snapshot.refresh_pressure();
        let mut results = std::mem::take(&mut self.results);
        let grid = &self.snapshot.grid;
        // Each particle goes to every domain that needs it, by its new column: most stay well
        // inside the slab, needed here only.
        let inside = self.columns.start + 1..self.columns.end.saturating_sub(1);
        let (mut v2_max, mut a2_max) = (0.0f32, 0.0f32);
        let mut sends: [Vec<Particle>; 2] = [Vec::new(), Vec::new()];
        let mut far = Vec::new();
        let mut owned_count = 0;
        self.run(Phase::ForcesIntegration, ctx, &mut results, |band| {
            for p in band {
                owned_count += 1;
                v2_max = v2_max.max(p.velocity_m_s.length_squared());
                a2_max = a2_max.max(p.acceleration_m_s2.length_squared());
                let column = grid.global_coords(p.position_m).0;
                if inside.contains(&column) {
                    continue;
                }
                // Kept here or not, the next step's sort decides again by the same column: it
                // keeps what lies in the window, the columns `recipients` names this domain for.
                for d in self.partition.recipients(column) {
                    match d {
                        d if d == self.index => {}
                        d if d + 1 == self.index => sends[Side::Left as usize].push(*p),
                        d if d == self.index + 1 => sends[Side::Right as usize].push(*p),
                        d => far.push((d, *p)),
                    }
                }
            }
        })?;
        for side in [Side::Left, Side::Right] {
            if self.has(side) {
                let particles = std::mem::take(&mut sends[side as usize]);
                self.counters.messages += 1;
                self.counters.bytes += (particles.len() * std::mem::size_of::<Particle>()) as u64;
                out.send(
                    self.neighbour(side),
                    ToDomain::Exchange(opposite(side), particles),
                );
            }
        }
        self.results = results;
        self.counters.busy += start.elapsed();
        self.record(Phase::ForcesIntegration, start);
        self.counters.messages += 1;
        out.report(Report::Done {
            domain: self.index,
            owned: owned_count,
            v2_max,
            a2_max,
            far,
            counters: Box::new(std::mem::take(&mut self.counters)),
            spans: std::mem::take(&mut self.spans),
        });
        Ok(())
    }

    fn lost(&self, side: Side, what: &str) -> Report {
        Report::Failed {
            phase: Phase::DensityPressure,
            failure: BackendError::Lost {
                worker: self.neighbour(side),
                detail: format!("domain {}: {what}", self.index),
            },
        }
    }

    /// Runs whatever the messages in so far allow.
    fn advance(&mut self, out: &mut Outbox<ToDomain, Report>) -> Result<(), Report> {
        loop {
            match self.stage {
                Stage::AwaitStep if self.step.is_some() && self.complete(&self.exchange) => {
                    let step = self.step.take().unwrap_or_default();
                    let ctx = self.density(step, out)?;
                    self.stage = Stage::AwaitPressure(ctx);
                }
                Stage::AwaitPressure(ctx) if self.complete(&self.pressure) => {
                    self.forces(ctx, out)?;
                    self.stage = Stage::AwaitStep;
                    return Ok(());
                }
                _ => return Ok(()),
            }
        }
    }
}

fn opposite(side: Side) -> Side {
    match side {
        Side::Left => Side::Right,
        Side::Right => Side::Left,
    }
}

impl Peer for Domain {
    type Message = ToDomain;
    type Report = Report;

    fn handle(&mut self, message: ToDomain, out: &mut Outbox<ToDomain, Report>) {
        match message {
            ToDomain::Step {
                step,
                dt_s,
                far,
                trace,
            } => {
                self.step = Some((step, dt_s, far));
                self.trace = trace;
            }
            ToDomain::Exchange(side, particles) => self.exchange[side as usize] = Some(particles),
            ToDomain::Pressure(side, values) => self.pressure[side as usize] = Some(values),
            ToDomain::Gather => {
                let grid = &self.snapshot.grid;
                let rows: Vec<Range<usize>> = (0..grid.rows())
                    .map(|row| grid.band(row, self.columns.clone()))
                    .collect();
                let mut particles = Vec::with_capacity(rows.iter().map(|r| r.len()).sum());
                for band in &rows {
                    particles.extend_from_slice(&self.results[band.clone()]);
                }
                out.report(Report::Gathered {
                    domain: self.index,
                    per_row: rows.iter().map(|r| r.len() as u32).collect(),
                    particles,
                });
                return;
            }
            ToDomain::Measure => {
                let mut tally = Tally::default();
                for band in self.bands(self.columns.clone()) {
                    for p in &self.results[band] {
                        tally.add(p, &self.world);
                    }
                }
                out.report(Report::Measured(Box::new(tally)));
                return;
            }
            ToDomain::Count => {
                let owned = self.bands(self.columns.clone());
                let particles = owned.into_iter().flat_map(|band| &self.results[band]);
                out.report(Report::Counted(per_column(
                    &self.world.boundary.grid,
                    particles,
                )));
                return;
            }
            ToDomain::Fault(fault) => {
                Arc::make_mut(&mut self.world).fault = Some(fault);
                return;
            }
        }
        if let Err(report) = self.advance(out) {
            out.to_peers.clear();
            out.report(report);
        }
    }

    fn panicked(&self, message: String) -> Report {
        let phase = match self.stage {
            Stage::AwaitPressure(_) => Phase::ForcesIntegration,
            Stage::AwaitStep => Phase::DensityPressure,
        };
        Report::Failed {
            phase,
            failure: BackendError::Panicked {
                worker: self.index,
                batch: self.index,
                message,
            },
        }
    }
}

/// How long the coordinator waits for a report before it checks that every domain lives.
const LIVENESS_CHECK: Duration = Duration::from_millis(200);

/// What one step of the domains did, as the coordinator saw it.
pub struct DomainStep {
    pub workers: Vec<WorkerCounters>,
    /// The coordinator's own work: sending, combining the reports, routing far particles.
    pub serial: Duration,
}

/// How often the coordinator looks at the balance, in steps.
pub const REBALANCE_CHECK_STEPS: u64 = 100;
/// The busiest domain may own this share more than the mean before the slabs are redrawn.
pub const REBALANCE_IMBALANCE: f64 = 0.05;

/// The coordinator's side: the mesh of domains, and the K small values it combines each step.
pub struct Domains {
    mesh: Box<dyn Mesh<ToDomain, Report>>,
    /// The largest speed² and acceleration² after the last step, for the next dt.
    maxima: (f32, f32),
    /// Particles to forward with the next step, per domain.
    far: Vec<Vec<Particle>>,
    /// How many particles each domain owned in the last step.
    owned: Vec<usize>,
    partition: Arc<Partition>,
    /// What a restart on new slabs needs (its boundary's grid is the whole grid).
    world: Arc<World>,
    config: BackendConfig,
    /// Whether the slabs are redrawn when the load drifts ([`REBALANCE_IMBALANCE`]).
    pub rebalancing: bool,
    /// Times they were.
    pub rebalances: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum DomainsError {
    #[error(transparent)]
    Partition(#[from] partition::TooManyDomains),
    #[error("cannot start the domains: {0}")]
    Start(#[source] std::io::Error),
    #[cfg(feature = "mpi")]
    #[error("cannot start the domains over MPI: {0}")]
    Mpi(#[source] actors::mesh::mpi_mesh::MpiMeshError),
    #[error("{NO_MPI}")]
    NoMpi,
}

impl DomainsError {
    /// Domains asked for that cannot be (bad input: exit status 2), rather than a start that
    /// failed.
    pub fn is_refusal(&self) -> bool {
        match self {
            DomainsError::Partition(_) | DomainsError::NoMpi => true,
            #[cfg(feature = "mpi")]
            DomainsError::Mpi(e) => matches!(e, actors::mesh::mpi_mesh::MpiMeshError::Ranks { .. }),
            DomainsError::Start(_) => false,
        }
    }
}

/// What a build without the `mpi` feature says to `--backend mpi`.
pub const NO_MPI: &str = "this sph2d was built without MPI: --backend mpi needs `cargo build --release --features mpi` (with OpenMPI and clang installed: `apt-get install libopenmpi-dev openmpi-bin clang libclang-dev`), then `mpirun -np K target/release/sph2d run --backend mpi`; README's \"Running over MPI\" says more";

impl Domains {
    /// Cuts `particles` into `config.domains()` domains over the grid's columns and starts them on
    /// `config.workers()` threads. The particles are handed over: each domain's share is copied
    /// out at its exact size, and the whole set is dropped before the domains sort theirs.
    pub fn start(
        particles: Vec<Particle>,
        world: Arc<World>,
        config: &BackendConfig,
    ) -> Result<Self, DomainsError> {
        let grid = &world.boundary.grid;
        let per_column = per_column(grid, &particles);
        let partition = Arc::new(Partition::balanced(&per_column, config.domains())?);
        let mut local: Vec<Vec<Particle>> = (0..partition.domains())
            .map(|d| {
                let r = partition.range(d);
                let halo = r.start.saturating_sub(1)..(r.end + 1).min(per_column.len());
                Vec::with_capacity(per_column[halo].iter().sum())
            })
            .collect();
        let (v2_max, a2_max) = particles.iter().fold((0.0f32, 0.0f32), |(v, a), p| {
            (
                v.max(p.velocity_m_s.length_squared()),
                a.max(p.acceleration_m_s2.length_squared()),
            )
        });
        for p in &particles {
            for d in partition.recipients(grid.global_coords(p.position_m).0) {
                local[d].push(*p);
            }
        }
        drop(particles);
        let seeds: Vec<DomainSeed> = local
            .into_iter()
            .enumerate()
            .map(|(d, set)| DomainSeed::new(d, partition.clone(), world.clone(), grid, set))
            .collect();
        let peers = |seeds: Vec<DomainSeed>| seeds.into_iter().map(Domain::from).collect();
        let mesh: Box<dyn Mesh<ToDomain, Report>> = match config.kind {
            BackendKind::ActixDomains => Box::new(
                ActixMesh::new(peers(seeds), config.workers()).map_err(DomainsError::Start)?,
            ),
            #[cfg(feature = "mpi")]
            BackendKind::Mpi => {
                Box::new(actors::mesh::MpiMesh::<Domain>::new(seeds).map_err(DomainsError::Mpi)?)
            }
            #[cfg(not(feature = "mpi"))]
            BackendKind::Mpi => return Err(DomainsError::NoMpi),
            _ => Box::new(
                ChannelMesh::new(peers(seeds), config.workers()).map_err(DomainsError::Start)?,
            ),
        };
        Ok(Self {
            far: vec![Vec::new(); mesh.peers()],
            owned: vec![0; mesh.peers()],
            partition,
            mesh,
            maxima: (v2_max, a2_max),
            world,
            config: *config,
            rebalancing: true,
            rebalances: 0,
        })
    }

    /// Whether the busiest domain owned more than [`REBALANCE_IMBALANCE`] above the mean in the
    /// last step and, by the columns the particles are in now (asked only then), new slabs would
    /// relieve it ([`Partition::worth_redrawing`]).
    pub fn imbalanced(&self) -> Result<bool, BackendError> {
        let total: usize = self.owned.iter().sum();
        let mean = total as f64 / self.owned.len().max(1) as f64;
        let busiest = self.owned.iter().copied().max().unwrap_or(0) as f64;
        if busiest <= (1.0 + REBALANCE_IMBALANCE) * mean {
            return Ok(false);
        }
        let mut per_column = vec![0; self.world.boundary.grid.all_columns()];
        for answer in self.ask_all(|| ToDomain::Count)? {
            if let Report::Counted(counts) = answer {
                for (total, n) in per_column.iter_mut().zip(counts) {
                    *total += n;
                }
            }
        }
        Ok(self
            .partition
            .worth_redrawing(&per_column, REBALANCE_IMBALANCE))
    }

    /// Redraws the slabs for the particles where they are now: gathers them and starts the
    /// domains afresh. The results do not change (they never depend on the slabs), only who
    /// computes what.
    pub fn rebalance(&mut self) -> Result<(), BackendError> {
        let particles = self.gather()?;
        let fresh = Self::start(particles, self.world.clone(), &self.config).map_err(|e| {
            BackendError::Lost {
                worker: 0,
                detail: format!("the domains could not restart on new slabs: {e}"),
            }
        })?;
        *self = Self {
            rebalancing: self.rebalancing,
            rebalances: self.rebalances + 1,
            ..fresh
        };
        Ok(())
    }

    /// The backend these domains run on.
    pub fn kind(&self) -> BackendKind {
        self.config.kind
    }

    /// The largest speed and acceleration, for the time step.
    pub fn maxima(&self) -> (f32, f32) {
        (self.maxima.0.sqrt(), self.maxima.1.sqrt())
    }

    /// Runs one step with `dt_s` on every domain.
    pub fn step(&mut self, step: u64, dt_s: f32) -> Result<DomainStep, (Phase, BackendError)> {
        let start = Instant::now();
        let mut waited = Duration::ZERO;
        if self.rebalancing
            && step > 0
            && step.is_multiple_of(REBALANCE_CHECK_STEPS)
            && self.imbalanced().map_err(|e| (Phase::DensityPressure, e))?
        {
            self.rebalance().map_err(|e| (Phase::DensityPressure, e))?;
        }
        let k = self.mesh.peers();
        let trace = tracing::dispatcher::has_been_set();
        for d in 0..k {
            let far = std::mem::take(&mut self.far[d]);
            self.mesh
                .send(
                    d,
                    ToDomain::Step {
                        step,
                        dt_s,
                        far,
                        trace,
                    },
                )
                .map_err(|s| (Phase::DensityPressure, lost(s)))?;
        }
        let mut workers = vec![WorkerCounters::default(); k];
        let mut maxima = (0.0f32, 0.0f32);
        let mut done = 0;
        while done < k {
            let waiting = Instant::now();
            let report = self.mesh.recv(LIVENESS_CHECK);
            waited += waiting.elapsed();
            match report {
                Ok(Report::Done {
                    domain,
                    owned,
                    v2_max,
                    a2_max,
                    far,
                    counters,
                    spans,
                }) => {
                    for span in spans {
                        span.emit(domain);
                    }
                    maxima = (maxima.0.max(v2_max), maxima.1.max(a2_max));
                    for (to, p) in far {
                        self.far[to].push(p);
                    }
                    workers[domain] = *counters;
                    self.owned[domain] = owned;
                    done += 1;
                }
                Ok(Report::Failed { phase, failure, .. }) => return Err((phase, failure)),
                Ok(Report::Gathered { .. } | Report::Measured(_) | Report::Counted(_))
                | Err(Silence::Timeout) => {}
                Err(s) => return Err((Phase::DensityPressure, lost(s))),
            }
        }
        self.maxima = maxima;
        Ok(DomainStep {
            workers,
            serial: start.elapsed().saturating_sub(waited),
        })
    }

    /// Sends every domain `ask` and returns their K answers (in the order they came).
    fn ask_all(&self, ask: impl Fn() -> ToDomain) -> Result<Vec<Report>, BackendError> {
        let k = self.mesh.peers();
        for d in 0..k {
            self.mesh.send(d, ask()).map_err(lost)?;
        }
        let mut answers = Vec::with_capacity(k);
        while answers.len() < k {
            match self.mesh.recv(LIVENESS_CHECK) {
                Ok(Report::Failed { failure, .. }) => return Err(failure),
                Ok(Report::Done { .. }) | Err(Silence::Timeout) => {}
                Ok(answer) => answers.push(answer),
                Err(s) => return Err(lost(s)),
            }
        }
        Ok(answers)
    }

    /// Every particle, in the order a whole-grid sort would leave them: by the cell each was
    /// sorted into, then by id. What the outputs read, gathered only when they ask.
    pub fn gather(&self) -> Result<Vec<Particle>, BackendError> {
        let mut parts: Vec<(Vec<u32>, Vec<Particle>)> = vec![Default::default(); self.mesh.peers()];
        for answer in self.ask_all(|| ToDomain::Gather)? {
            if let Report::Gathered {
                domain,
                per_row,
                particles,
            } = answer
            {
                parts[domain] = (per_row, particles);
            }
        }
        // Row by row, each domain's part of the row (the slabs are in column order).
        let mut all = Vec::with_capacity(parts.iter().map(|(_, p)| p.len()).sum());
        let mut next = vec![0; parts.len()];
        for row in 0..self.world.boundary.grid.rows() {
            for ((per_row, particles), at) in parts.iter().zip(&mut next) {
                let n = per_row.get(row).map_or(0, |&n| n as usize);
                all.extend_from_slice(&particles[*at..*at + n]);
                *at += n;
            }
        }
        Ok(all)
    }

    /// The series' measurements of every particle, from the domains' tallies: no particle
    /// leaves its domain, and the result has the bits of [`Diagnostics::measure`] over all of
    /// them.
    pub fn measure(&self) -> Result<Diagnostics, BackendError> {
        let mut tally = Tally::default();
        for answer in self.ask_all(|| ToDomain::Measure)? {
            if let Report::Measured(part) = answer {
                tally.merge(&part);
            }
        }
        Ok(tally.finish())
    }

    /// Test-only: makes a phase fail on every domain.
    pub fn inject_fault(&mut self, fault: FaultInjection) {
        Arc::make_mut(&mut self.world).fault = Some(fault);
        for d in 0..self.mesh.peers() {
            let _ = self.mesh.send(d, ToDomain::Fault(fault));
        }
    }
}

/// How many of `particles` are in each column of the whole grid `grid`: what the slabs balance.
fn per_column<'a>(grid: &Grid, particles: impl IntoIterator<Item = &'a Particle>) -> Vec<usize> {
    let mut counts = vec![0; grid.all_columns()];
    for p in particles {
        counts[grid.global_coords(p.position_m).0] += 1;
    }
    counts
}

fn lost(silence: Silence) -> BackendError {
    match silence {
        Silence::Lost { peer, detail } => BackendError::Lost {
            worker: peer,
            detail,
        },
        Silence::Timeout => BackendError::Lost {
            worker: 0,
            detail: "no answer".into(),
        },
    }
}
