//! The coordinator's side: the mesh of domains, and the K small values it combines per segment.

use super::partition::Partition;
use super::peer::{Domain, DomainSeed};
use super::protocol::{Report, ToDomain};
use super::{DomainConfig, DomainsError, per_column};
use crate::backend::{BackendError, BackendKind};
use crate::diagnostics::{Diagnostics, Tally};
use crate::engine::{Engine, Failure};
use crate::particle::Particle;
use crate::program::{Cursor, Program, Reduction};
use crate::solver::{FaultInjection, Phase, StepContext, World};
use crate::stats::{PhaseTiming, StageCounters, WorkerCounters};
use actors::mesh::{ActixMesh, ChannelMesh, Mesh, Silence};
use std::cell::OnceCell;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long the coordinator waits for a report before it looks at the deadline.
const LIVENESS_CHECK: Duration = Duration::from_millis(50);

/// How often the coordinator looks at the balance, in steps.
pub const REBALANCE_CHECK_STEPS: u64 = 100;
/// The busiest domain may own this share more than the mean before the slabs are redrawn.
pub const REBALANCE_IMBALANCE: f64 = 0.05;

/// How long the coordinator waits for the domains' answers before it gives up on the one that
/// does not answer: `factor` times the mean segment so far, and never less than `floor`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deadline {
    pub factor: f64,
    pub floor: Duration,
}

impl Default for Deadline {
    fn default() -> Self {
        Self {
            factor: 100.0,
            floor: Duration::from_secs(30),
        }
    }
}

pub struct Domains {
    mesh: Box<dyn Mesh<ToDomain, Report>>,
    /// Particles to forward at the next step's start, per domain.
    far: Vec<Vec<Particle>>,
    /// How many particles each domain owned in the last step.
    owned: Vec<usize>,
    partition: Arc<Partition>,
    /// The whole grid is its boundary's; a redraw reads it.
    world: Arc<World>,
    kind: BackendKind,
    /// The particles gathered for the outputs since the last step, if one asked.
    view: OnceCell<Vec<Particle>>,
    /// Whether the slabs are redrawn when the load drifts ([`REBALANCE_IMBALANCE`]).
    pub rebalancing: bool,
    /// Times they were.
    pub rebalances: u64,
    pub deadline: Deadline,
    /// Segments run and their wall time: what the deadline scales with.
    segments: (u32, Duration),
}

impl Domains {
    /// Cuts `particles` into [`DomainConfig::domains_for`] domains over the grid's columns and
    /// starts them on `config.workers` threads, each running `program`. The particles are
    /// handed over: each domain's share is copied out at its exact size, and the whole set is
    /// dropped before the domains sort theirs.
    pub fn start(
        particles: Vec<Particle>,
        world: Arc<World>,
        program: Arc<Program>,
        config: &DomainConfig,
    ) -> Result<Self, DomainsError> {
        let grid = &world.boundary.grid;
        let per_column = per_column(grid, &particles);
        let domains = config.domains_for(per_column.len());
        let partition = Arc::new(Partition::balanced(&per_column, domains)?);
        let mut local: Vec<Vec<Particle>> = (0..partition.domains())
            .map(|d| {
                let r = partition.range(d);
                let halo = r.start.saturating_sub(1)..(r.end + 1).min(per_column.len());
                Vec::with_capacity(per_column[halo].iter().sum())
            })
            .collect();
        for p in &particles {
            for d in partition.recipients(grid.global_coords(p.position_m).0) {
                local[d].push(*p);
            }
        }
        drop(particles);
        let seeds: Vec<DomainSeed> = local
            .into_iter()
            .enumerate()
            .map(|(d, set)| {
                DomainSeed::new(d, partition.clone(), world.clone(), program.clone(), set)
            })
            .collect();
        let peers = |seeds: Vec<DomainSeed>| seeds.into_iter().map(Domain::from).collect();
        let mesh: Box<dyn Mesh<ToDomain, Report>> = match config.kind {
            BackendKind::ActixDomains => {
                Box::new(ActixMesh::new(peers(seeds), config.workers).map_err(DomainsError::Start)?)
            }
            #[cfg(feature = "mpi")]
            BackendKind::Mpi => {
                Box::new(actors::mesh::MpiMesh::<Domain>::new(seeds).map_err(DomainsError::Mpi)?)
            }
            #[cfg(not(feature = "mpi"))]
            BackendKind::Mpi => return Err(DomainsError::NoMpi),
            _ => Box::new(
                ChannelMesh::new(peers(seeds), config.workers).map_err(DomainsError::Start)?,
            ),
        };
        Ok(Self {
            far: vec![Vec::new(); mesh.peers()],
            owned: vec![0; mesh.peers()],
            partition,
            mesh,
            world,
            kind: config.kind,
            view: OnceCell::new(),
            rebalancing: true,
            rebalances: 0,
            deadline: Deadline::default(),
            segments: (0, Duration::ZERO),
        })
    }

    /// The backend these domains run on.
    pub fn kind(&self) -> BackendKind {
        self.kind
    }

    /// The slabs now.
    pub fn partition(&self) -> &Partition {
        &self.partition
    }

    /// How long to wait for answers now.
    fn patience(&self) -> Duration {
        let (n, total) = self.segments;
        let mean = if n == 0 { Duration::ZERO } else { total / n };
        mean.mul_f64(self.deadline.factor).max(self.deadline.floor)
    }

    /// The next report; past the deadline a failure that names the first domain of `waiting`
    /// (those not yet answered) still silent, and `what` they were asked.
    fn recv(
        &self,
        started: Instant,
        waiting: &[bool],
        what: &dyn Fn() -> String,
    ) -> Result<Report, BackendError> {
        let patience = self.patience();
        loop {
            match self.mesh.recv(LIVENESS_CHECK) {
                Ok(report) => return Ok(report),
                Err(Silence::Timeout) if started.elapsed() < patience => {}
                Err(Silence::Timeout) => return Err(self.late(waiting, &what(), patience)),
                Err(s) => return Err(lost(s)),
            }
        }
    }

    /// The failure for domains of `waiting` that gave no answer to `what` within `patience`: each
    /// is asked what it is doing, and the first that does not answer that either is named as
    /// the one that is stuck, beside what the others wait for.
    fn late(&self, waiting: &[bool], what: &str, patience: Duration) -> BackendError {
        let late: Vec<usize> = (0..waiting.len()).filter(|&d| waiting[d]).collect();
        let mut doing: Vec<Option<String>> = vec![None; waiting.len()];
        for &d in &late {
            let _ = self.mesh.send(d, ToDomain::Status);
        }
        let asked = Instant::now();
        while asked.elapsed() < LIVENESS_CHECK * 4 && late.iter().any(|&d| doing[d].is_none()) {
            if let Ok(Report::Status { domain, doing: d }) = self.mesh.recv(LIVENESS_CHECK) {
                doing[domain] = Some(d);
            }
        }
        let stuck = late
            .iter()
            .copied()
            .find(|&d| doing[d].is_none())
            .unwrap_or(late.first().copied().unwrap_or(0));
        let others: Vec<String> = late
            .iter()
            .filter_map(|&d| doing[d].as_ref().map(|s| format!("domain {d} is {s}")))
            .collect();
        BackendError::Lost {
            worker: stuck,
            detail: format!(
                "domain {stuck} gave no answer within {:.2} s to {what}{}{}",
                patience.as_secs_f64(),
                if doing[stuck].is_none() {
                    ", nor to the question what it is doing"
                } else {
                    ""
                },
                if others.is_empty() {
                    String::new()
                } else {
                    format!("; {}", others.join("; "))
                }
            ),
        }
    }

    /// New slabs, if the busiest domain owned more than [`REBALANCE_IMBALANCE`] above the mean
    /// in the last step and, by the columns the particles are in now (asked only then), balanced
    /// slabs differ and would relieve it ([`Partition::worth_redrawing`]).
    pub fn better_slabs(&self) -> Result<Option<Partition>, BackendError> {
        let total: usize = self.owned.iter().sum();
        let mean = total as f64 / self.owned.len().max(1) as f64;
        let busiest = self.owned.iter().copied().max().unwrap_or(0) as f64;
        if busiest <= (1.0 + REBALANCE_IMBALANCE) * mean {
            return Ok(None);
        }
        let mut per_column = vec![0; self.world.boundary.grid.all_columns()];
        for answer in self.ask_all(|| ToDomain::Count, "count their particles")? {
            if let Report::Counted {
                per_column: counts, ..
            } = answer
            {
                for (total, n) in per_column.iter_mut().zip(counts) {
                    *total += n;
                }
            }
        }
        if !self
            .partition
            .worth_redrawing(&per_column, REBALANCE_IMBALANCE)
        {
            return Ok(None);
        }
        Ok(Partition::balanced(&per_column, self.mesh.peers()).ok())
    }

    /// Redraws the slabs as `partition`, on the live mesh: each domain sends the particles it
    /// owns to those that hold them on the new slabs. The results do not change (they never
    /// depend on the slabs), only who computes what.
    pub fn rebalance(&mut self, partition: Partition) -> Result<(), BackendError> {
        let partition = Arc::new(partition);
        for d in 0..self.mesh.peers() {
            let far = std::mem::take(&mut self.far[d]);
            let partition = partition.clone();
            self.mesh
                .send(d, ToDomain::Redraw { partition, far })
                .map_err(lost)?;
        }
        self.collect(
            |r| matches!(r, Report::Redrawn { .. }),
            "redraw their slabs",
        )?;
        self.partition = partition;
        self.rebalances += 1;
        Ok(())
    }

    /// Waits for K answers that `wanted` accepts (a failure ends the wait).
    fn collect(
        &self,
        wanted: impl Fn(&Report) -> bool,
        what: &str,
    ) -> Result<Vec<Report>, BackendError> {
        let k = self.mesh.peers();
        let started = Instant::now();
        let mut waiting = vec![true; k];
        let mut answers = Vec::with_capacity(k);
        while answers.len() < k {
            match self.recv(started, &waiting, &|| what.to_string())? {
                Report::Failed { failure, .. } => return Err(failure),
                answer if wanted(&answer) => {
                    if let Some(d) = answer_of(&answer) {
                        waiting[d] = false;
                    }
                    answers.push(answer);
                }
                _ => {}
            }
        }
        Ok(answers)
    }

    /// Sends every domain `ask` and returns their K answers (in the order they came).
    fn ask_all(&self, ask: impl Fn() -> ToDomain, what: &str) -> Result<Vec<Report>, BackendError> {
        for d in 0..self.mesh.peers() {
            self.mesh.send(d, ask()).map_err(lost)?;
        }
        self.collect(
            |r| !matches!(r, Report::Done { .. } | Report::Redrawn { .. }),
            what,
        )
    }

    /// Every particle, in the order a whole-grid sort would leave them: by the cell each was
    /// sorted into, then by id.
    pub fn gather(&self) -> Result<Vec<Particle>, BackendError> {
        let mut parts: Vec<(Vec<u32>, Vec<Particle>)> = vec![Default::default(); self.mesh.peers()];
        for answer in self.ask_all(|| ToDomain::Gather, "send their particles")? {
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

    /// A failure in `phase`, naming the MPI rank when there are ranks.
    fn failure(&self, phase: Phase, source: BackendError) -> Failure {
        Failure {
            phase,
            rank: (self.kind == BackendKind::Mpi).then(|| source.worker()),
            source,
        }
    }
}

/// The domain a report is from, where it says.
fn answer_of(report: &Report) -> Option<usize> {
    match report {
        Report::Done { domain, .. }
        | Report::Redrawn { domain }
        | Report::Gathered { domain, .. }
        | Report::Measured { domain, .. }
        | Report::Counted { domain, .. }
        | Report::Status { domain, .. } => Some(*domain),
        Report::Failed { .. } => None,
    }
}

impl Domains {
    /// At a step's start, every [`REBALANCE_CHECK_STEPS`] steps: redraws the slabs where the
    /// domains' counts say another cut would balance them better.
    fn rebalance_if_due(&mut self, step: u64) -> Result<(), BackendError> {
        if self.rebalancing
            && step > 0
            && step.is_multiple_of(REBALANCE_CHECK_STEPS)
            && let Some(slabs) = self.better_slabs()?
        {
            self.rebalance(slabs)?;
        }
        Ok(())
    }

    /// Waits for every domain's report of the segment (`what`, said if one is late): their
    /// reductions merged, their counters into `workers`, and the time spent waiting.
    fn collect_segment(
        &mut self,
        workers: &mut [WorkerCounters],
        first_phase: Phase,
        what: &dyn Fn() -> String,
    ) -> Result<(Reduction, Duration), Failure> {
        let k = self.mesh.peers();
        let mut waited = Duration::ZERO;
        let mut reduction = Reduction::default();
        let mut waiting = vec![true; k];
        let mut done = 0;
        let sent = Instant::now();
        while done < k {
            let waiting_since = Instant::now();
            let report = self.recv(sent, &waiting, &what);
            waited += waiting_since.elapsed();
            match report.map_err(|e| self.failure(first_phase, e))? {
                Report::Done {
                    domain,
                    owned,
                    reduction: part,
                    far,
                    counters,
                    spans,
                } => {
                    for span in spans {
                        span.emit(domain);
                    }
                    reduction.merge(&part);
                    for (to, p) in far {
                        self.far[to].push(p);
                    }
                    workers[domain] = *counters;
                    self.owned[domain] = owned;
                    waiting[domain] = false;
                    done += 1;
                }
                Report::Failed { phase, failure } => return Err(self.failure(phase, failure)),
                _ => {}
            }
        }
        Ok((reduction, waited))
    }
}

impl Engine for Domains {
    fn run_segment(
        &mut self,
        program: &Program,
        at: Cursor,
        ctx: StepContext,
        counters: &mut StageCounters,
    ) -> Result<Reduction, Failure> {
        let start = Instant::now();
        let passes = program.segment(at);
        let first_phase = passes.first().map_or(Phase::DensityPressure, |p| p.phase);
        if at.is_start() {
            self.view = OnceCell::new();
            self.rebalance_if_due(ctx.step)
                .map_err(|e| self.failure(first_phase, e))?;
        }
        let k = self.mesh.peers();
        let trace = tracing::dispatcher::has_been_set();
        for d in 0..k {
            let far = if at.is_start() {
                std::mem::take(&mut self.far[d])
            } else {
                Vec::new()
            };
            let run = ToDomain::Run {
                step: ctx.step,
                dt_s: ctx.dt_s,
                at,
                far,
                trace,
            };
            self.mesh
                .send(d, run)
                .map_err(|s| self.failure(first_phase, lost(s)))?;
        }
        // Said only if a domain is late.
        let what = || {
            let phases: Vec<String> = passes.iter().map(|p| p.phase.to_string()).collect();
            format!(
                "step {} (passes {} from stage {} iteration {})",
                ctx.step,
                phases.join(", "),
                at.stage,
                at.iteration
            )
        };
        let mut workers = vec![WorkerCounters::default(); k];
        let (reduction, waited) = self.collect_segment(&mut workers, first_phase, &what)?;
        let wall = start.elapsed();
        self.segments = (self.segments.0 + 1, self.segments.1 + wall);
        let serial = wall.saturating_sub(waited);
        counters.coordinator += serial;
        counters.domain_steps.add(
            wall.saturating_sub(serial),
            &PhaseTiming {
                workers,
                gather: Duration::ZERO,
            },
        );
        Ok(reduction)
    }

    fn particles(&self) -> Result<&[Particle], Failure> {
        if let Some(view) = self.view.get() {
            return Ok(view);
        }
        let all = self
            .gather()
            .map_err(|e| self.failure(Phase::ForcesIntegration, e))?;
        Ok(self.view.get_or_init(|| all))
    }

    /// From the domains' tallies: no particle leaves its domain, and the result has the bits of
    /// [`Diagnostics::measure`] over all of them.
    fn measure(&self) -> Result<Diagnostics, Failure> {
        if let Some(view) = self.view.get() {
            return Ok(Diagnostics::measure(view, &self.world));
        }
        let mut tally = Tally::default();
        let answers = self
            .ask_all(|| ToDomain::Measure, "tally their particles")
            .map_err(|e| self.failure(Phase::ForcesIntegration, e))?;
        for answer in answers {
            if let Report::Measured { tally: part, .. } = answer {
                tally.merge(&part);
            }
        }
        Ok(tally.finish())
    }

    fn inject_fault(&mut self, fault: FaultInjection) {
        Arc::make_mut(&mut self.world).fault = Some(fault);
        for d in 0..self.mesh.peers() {
            let _ = self.mesh.send(d, ToDomain::Fault(fault));
        }
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
        self
    }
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
