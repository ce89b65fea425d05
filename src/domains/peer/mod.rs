//! One domain: a slab of columns, its particles, and the state machine that runs the program's
//! segments on them as the coordinator's and the neighbours' messages come in.

mod halo;
mod passes;

use crate::backend::BackendError;
use crate::diagnostics::Tally;
use crate::domains::partition::Partition;
use crate::domains::per_column;
use crate::domains::protocol::{Halo, Migrants, Report, Side, ToDomain};
use crate::domains::trace::TraceSpan;
use crate::grid::Grid;
use crate::particle::Particle;
use crate::program::{Cursor, Fields, Pass, Program, Reduction};
use crate::solver::{FaultKind, Phase, Snapshot, StepContext, World};
use crate::stats::WorkerCounters;
use actors::mesh::{Outbox, Peer};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::ops::Range;
use std::sync::Arc;
use std::time::Instant;

/// What a transport sends to start a domain elsewhere.
#[derive(Serialize, Deserialize)]
pub struct DomainSeed {
    index: usize,
    partition: Arc<Partition>,
    world: Arc<World>,
    program: Arc<Program>,
    /// The domain's window of the grid: its slab and a column each side.
    window: Grid,
    /// Its particles and its halo's.
    local: Vec<Particle>,
}

impl DomainSeed {
    /// Domain `index` of `partition` over the world's whole grid, holding `local`.
    pub(super) fn new(
        index: usize,
        partition: Arc<Partition>,
        world: Arc<World>,
        program: Arc<Program>,
        local: Vec<Particle>,
    ) -> Self {
        let columns = partition.range(index);
        let first = columns.start.saturating_sub(1);
        let window = world.boundary.grid.window(first, columns.end + 1 - first);
        Self {
            index,
            partition,
            world,
            program,
            window,
            local,
        }
    }
}

/// A command of the coordinator's that has not run yet.
enum Command {
    Run {
        step: u64,
        dt_s: f32,
        at: Cursor,
        far: Vec<Particle>,
    },
    Redraw {
        partition: Arc<Partition>,
        far: Vec<Particle>,
    },
}

/// A segment being run.
struct Running {
    passes: Vec<Pass>,
    next: usize,
    ctx: StepContext,
    reduction: Reduction,
    owned: usize,
    far: Vec<(usize, Particle)>,
}

pub struct Domain {
    index: usize,
    partition: Arc<Partition>,
    world: Arc<World>,
    program: Arc<Program>,
    columns: Range<usize>,
    snapshot: Snapshot,
    /// A pass's results, at the local indices: between steps, the owned particles' new values
    /// at the indices of the owned bands of `snapshot` (which still holds them as sorted).
    results: Vec<Particle>,
    exchange: [Option<Migrants>; 2],
    /// Halo values from each neighbour in the order they came: a neighbour runs at most one
    /// pass ahead, so at most two wait.
    halos: [VecDeque<Halo>; 2],
    command: Option<Command>,
    running: Option<Running>,
    /// The step being run, and its publishes so far.
    step: u64,
    published: u32,
    /// The last publish, whose halo values the next pass needs from the neighbours first.
    awaiting: Option<(u32, Fields)>,
    /// During a redraw: the new slabs, once this domain has sent its particles.
    redrawing: Option<Arc<Partition>>,
    /// What it holds on the new slabs: its own, and what the others sent (in any order, before
    /// or after this domain began), counted in `redistributions`.
    redistributed: Vec<Particle>,
    redistributions: usize,
    counters: WorkerCounters,
    /// Whether to record [`TraceSpan`]s (the coordinator records a `--trace`; a domain on
    /// another MPI rank has no recorder of its own, so it sends them).
    trace: bool,
    spans: Vec<TraceSpan>,
    /// Test-only: this domain stopped answering.
    silent: bool,
    /// The phase it runs or ran last, for a panic's report.
    phase: Phase,
}

impl From<DomainSeed> for Domain {
    fn from(seed: DomainSeed) -> Self {
        let DomainSeed {
            index,
            partition,
            world,
            program,
            window,
            local,
        } = seed;
        let columns = partition.range(index);
        let mut domain = Self {
            index,
            partition,
            world,
            program,
            columns,
            snapshot: Snapshot::new(Vec::new(), window),
            results: Vec::new(),
            exchange: [None, None],
            halos: [VecDeque::new(), VecDeque::new()],
            command: None,
            running: None,
            step: 0,
            published: 0,
            awaiting: None,
            redrawing: None,
            redistributed: Vec::new(),
            redistributions: 0,
            counters: WorkerCounters::default(),
            trace: false,
            spans: Vec::new(),
            silent: false,
            phase: Phase::DensityPressure,
        };
        domain.hold(local);
        domain
    }
}

impl Domain {
    /// Takes `local` (its particles and its halo's) as after a step: the owned particles' values
    /// are in `results`, where the outputs read them, and the halo is where the next step takes
    /// it from, as if the neighbours had sent it.
    fn hold(&mut self, local: Vec<Particle>) {
        self.snapshot.particles = local;
        self.snapshot
            .keep_step_scratch(self.program.keeps_step_scratch());
        self.snapshot.sort(&mut self.results, |_| {});
        self.results.clear();
        self.results.extend_from_slice(&self.snapshot.particles);
        for side in Side::BOTH {
            let halo = self.has(side).then(|| {
                let column = self.halo_column(side);
                self.particles_in(column..column + 1).collect()
            });
            self.exchange[side as usize] = Some(Migrants {
                after_step: None,
                particles: halo.unwrap_or_default(),
            });
        }
    }

    /// Starts the coordinator's command if what it needs is in; false if it must wait.
    fn start(&mut self, out: &mut Outbox<ToDomain, Report>) -> Result<bool, Report> {
        let Some(command) = self.command.take() else {
            return Ok(false);
        };
        let starts_step = match &command {
            Command::Run { at, .. } => at.is_start(),
            Command::Redraw { .. } => true,
        };
        if starts_step && !self.migrants_in() {
            self.command = Some(command);
            return Ok(false);
        }
        match command {
            Command::Run {
                step,
                dt_s,
                at,
                far,
            } => {
                let start = Instant::now();
                if at.is_start() {
                    self.step = step;
                    self.published = 0;
                    self.awaiting = None;
                    self.sort(step, &far)?;
                } else if step != self.step {
                    return Err(Report::Failed {
                        phase: Phase::DensityPressure,
                        failure: BackendError::Lost {
                            worker: 0,
                            detail: format!(
                                "domain {}: told to go on with step {step} inside step {}",
                                self.index, self.step
                            ),
                        },
                    });
                }
                self.counters.busy += start.elapsed();
                let owned = self
                    .bands(self.columns.clone())
                    .iter()
                    .map(|b| b.len())
                    .sum();
                self.running = Some(Running {
                    passes: self.program.segment(at),
                    next: 0,
                    ctx: StepContext { step, dt_s },
                    reduction: Reduction::default(),
                    owned,
                    far: Vec::new(),
                });
            }
            Command::Redraw { partition, far } => self.redraw(partition, &far, out),
        }
        Ok(true)
    }

    /// Runs the segment's passes while the halos they need are in; reports when all have run.
    fn run_passes(&mut self, out: &mut Outbox<ToDomain, Report>) -> Result<bool, Report> {
        let Some(mut running) = self.running.take() else {
            return Ok(false);
        };
        while let Some(&pass) = running.passes.get(running.next) {
            if self.awaiting.is_some() && !self.halo_in() {
                self.running = Some(running);
                return Ok(false);
            }
            let start = Instant::now();
            if let Some((publish, fields)) = self.awaiting.take() {
                self.apply_halo(pass.phase, publish, fields)?;
            }
            self.phase = pass.phase;
            if pass.publishes.contains(Fields::MOTION) {
                self.motion_pass(pass, &mut running, out)?;
            } else if pass.over_walls() {
                self.wall_pass(out);
            } else {
                self.pass(pass, &mut running, out)?;
            }
            self.counters.busy += start.elapsed();
            if self.trace {
                self.spans.push(TraceSpan::since(pass.phase, start));
            }
            running.next += 1;
        }
        self.counters.messages += 1;
        out.report(Report::Done {
            domain: self.index,
            owned: running.owned,
            reduction: Box::new(running.reduction),
            far: running.far,
            counters: Box::new(std::mem::take(&mut self.counters)),
            spans: std::mem::take(&mut self.spans),
        });
        Ok(true)
    }

    /// Sends each domain the particles this one owns that it holds on `partition`'s slabs.
    fn redraw(
        &mut self,
        partition: Arc<Partition>,
        far: &[Particle],
        out: &mut Outbox<ToDomain, Report>,
    ) {
        let grid = &self.world.boundary.grid;
        let mut to: Vec<Vec<Particle>> = vec![Vec::new(); partition.domains()];
        let owned = self
            .owned_results()
            .chain(
                self.exchange
                    .iter()
                    .flatten()
                    .flat_map(|m| m.particles.iter()),
            )
            .chain(far);
        for p in owned {
            let column = grid.global_coords(p.position_m).0;
            // Each particle has one owner on the old slabs, which sends it on.
            if self.columns.contains(&column) {
                for d in partition.recipients(column) {
                    to[d].push(*p);
                }
            }
        }
        self.exchange = [None, None];
        let mine = std::mem::take(&mut to[self.index]);
        for (d, particles) in to.into_iter().enumerate() {
            if d != self.index {
                self.counters.messages += 1;
                self.counters.bytes += (particles.len() * std::mem::size_of::<Particle>()) as u64;
                out.send(
                    d,
                    ToDomain::Redistribute {
                        from: self.index,
                        particles,
                    },
                );
            }
        }
        self.redistributed.extend(mine);
        self.redrawing = Some(partition);
    }

    /// Takes the new slabs once every other domain has sent its part.
    fn finish_redraw(&mut self, out: &mut Outbox<ToDomain, Report>) -> bool {
        let Some(partition) = &self.redrawing else {
            return false;
        };
        if self.redistributions + 1 < partition.domains() {
            return false;
        }
        let partition = partition.clone();
        let seed = DomainSeed::new(
            self.index,
            partition,
            self.world.clone(),
            self.program.clone(),
            std::mem::take(&mut self.redistributed),
        );
        self.columns = seed.partition.range(self.index);
        self.partition = seed.partition;
        self.snapshot = Snapshot::new(Vec::new(), seed.window);
        self.hold(seed.local);
        self.redrawing = None;
        self.redistributions = 0;
        out.report(Report::Redrawn { domain: self.index });
        true
    }

    /// What this domain is doing or waiting for, in words.
    fn doing(&self) -> String {
        let missing = |in_: &dyn Fn(Side) -> bool| -> String {
            Side::BOTH
                .into_iter()
                .filter(|&s| self.has(s) && !in_(s))
                .map(|s| format!("domain {}", self.neighbour(s)))
                .collect::<Vec<_>>()
                .join(" and ")
        };
        let step = self.step;
        if let Some(partition) = &self.redrawing {
            return format!(
                "redrawing its slab, {} of {} domains' particles in",
                self.redistributions + 1,
                partition.domains()
            );
        }
        if let Some(running) = &self.running {
            let phase = running.passes.get(running.next).map(|p| p.phase);
            return match (self.awaiting, phase) {
                (Some((publish, _)), Some(phase)) => format!(
                    "in step {step}, before its {phase} pass, waiting for publish {publish}'s halo values from {}",
                    missing(&|s| !self.halos[s as usize].is_empty())
                ),
                _ => format!("running step {step}"),
            };
        }
        if self.command.is_some() {
            return format!(
                "waiting for the migrants of step {step} from {}",
                missing(&|s| self.exchange[s as usize].is_some())
            );
        }
        format!("idle after step {step}")
    }

    /// Runs whatever the messages in so far allow.
    fn advance(&mut self, out: &mut Outbox<ToDomain, Report>) -> Result<(), Report> {
        loop {
            let progressed = self.finish_redraw(out)
                || (self.running.is_none() && self.redrawing.is_none() && self.start(out)?)
                || self.run_passes(out)?;
            if !progressed {
                return Ok(());
            }
        }
    }
}

impl Domain {
    /// Test-only: whether an injected fault makes this domain stop answering at `step`.
    fn falls_silent(&self, step: u64) -> bool {
        self.world.fault.is_some_and(|fault| {
            fault.kind == (FaultKind::Silent { domain: self.index }) && step >= fault.step
        })
    }

    /// Its owned particles' values, row by row, for the coordinator's gather.
    fn gathered(&self) -> Report {
        if let Some(fault) = self.world.fault
            && fault.kind == (FaultKind::FailGather { domain: self.index })
            && self.step >= fault.step
        {
            return Report::Failed {
                phase: Phase::ForcesIntegration,
                failure: BackendError::Lost {
                    worker: self.index,
                    detail: "its particles could not be gathered (injected)".into(),
                },
            };
        }
        let grid = &self.snapshot.grid;
        let rows: Vec<Range<usize>> = (0..grid.rows())
            .map(|row| grid.band(row, self.columns.clone()))
            .collect();
        let mut particles = Vec::with_capacity(rows.iter().map(|r| r.len()).sum());
        for band in &rows {
            particles.extend_from_slice(&self.results[band.clone()]);
        }
        Report::Gathered {
            domain: self.index,
            per_row: rows.iter().map(|r| r.len() as u32).collect(),
            particles,
        }
    }

    /// The series' tally of its owned particles.
    fn measured(&self) -> Report {
        let mut tally = Tally::default();
        for p in self.owned_results() {
            tally.add(p, &self.world);
        }
        Report::Measured {
            domain: self.index,
            tally: Box::new(tally),
        }
    }
}

impl Peer for Domain {
    type Message = ToDomain;
    type Report = Report;

    fn handle(&mut self, message: ToDomain, out: &mut Outbox<ToDomain, Report>) {
        if self.silent {
            return;
        }
        match message {
            ToDomain::Run {
                step,
                dt_s,
                at,
                far,
                trace,
            } => {
                if self.falls_silent(step) {
                    self.silent = true;
                    return;
                }
                self.command = Some(Command::Run {
                    step,
                    dt_s,
                    at,
                    far,
                });
                self.trace = trace;
            }
            ToDomain::Exchange(side, migrants) => self.exchange[side as usize] = Some(migrants),
            ToDomain::Halo(side, halo) => self.halos[side as usize].push_back(halo),
            ToDomain::Redraw { partition, far } => {
                self.command = Some(Command::Redraw { partition, far })
            }
            ToDomain::Redistribute { particles, .. } => {
                self.redistributed.extend(particles);
                self.redistributions += 1;
            }
            ToDomain::Gather => {
                out.report(self.gathered());
                return;
            }
            ToDomain::Measure => {
                out.report(self.measured());
                return;
            }
            ToDomain::Count => {
                out.report(Report::Counted {
                    domain: self.index,
                    per_column: per_column(&self.world.boundary.grid, self.owned_results()),
                });
                return;
            }
            ToDomain::Status => {
                out.report(Report::Status {
                    domain: self.index,
                    doing: self.doing(),
                });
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
        Report::Failed {
            phase: self.phase,
            failure: BackendError::Panicked {
                worker: self.index,
                batch: self.index,
                message,
            },
        }
    }
}
