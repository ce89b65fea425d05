//! The files of a run, opened (and checked) before it starts.

use super::{CheckpointHeader, OutputSpec, RunError, RunSpec};
use crate::backend::BackendConfig;
use crate::diagnostics::Diagnostics;
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::particles::{self, Collection};
use crate::io::run_info::{RunInfo, RunSummary};
use crate::io::series::SeriesWriter;
use crate::render::{self, GifWriter};
use crate::scenario::Setup;
use crate::sim::Simulation;
use std::path::{Path, PathBuf};

pub(super) struct Outputs {
    dir: Option<PathBuf>,
    series: Option<SeriesWriter>,
    info: RunInfo,
    gif: Option<GifTarget>,
    checkpoints: Option<PathBuf>,
}

/// The GIF is created with its first frame, which fixes its size.
enum GifTarget {
    Pending(PathBuf),
    Open(GifWriter),
}

/// Folders this invocation created, removed again if a later check fails, so bad input leaves
/// nothing behind.
struct Created(Vec<PathBuf>);

impl Created {
    fn dir(&mut self, path: &Path) -> Result<(), RunError> {
        if path.is_dir() {
            return Ok(());
        }
        std::fs::create_dir_all(path)
            .map_err(|e| RunError::Usage(format!("cannot create {}: {e}", path.display())))?;
        self.0.push(path.to_owned());
        Ok(())
    }

    fn undo(&self) {
        for dir in self.0.iter().rev() {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

fn usage(path: &Path, e: impl std::fmt::Display) -> RunError {
    RunError::Usage(format!("cannot write {}: {e}", path.display()))
}

impl Outputs {
    /// Opens every output of `spec`; `resumed_at` continues an existing series.csv.
    pub(super) fn open(
        spec: &RunSpec,
        setup: &Setup,
        backend: &BackendConfig,
        resumed_at: Option<u64>,
    ) -> Result<Self, RunError> {
        let mut created = Created(Vec::new());
        let result = Self::open_inner(spec, setup, backend, resumed_at, &mut created);
        if result.is_err() {
            created.undo();
        }
        result
    }

    fn open_inner(
        spec: &RunSpec,
        setup: &Setup,
        backend: &BackendConfig,
        resumed_at: Option<u64>,
        created: &mut Created,
    ) -> Result<Self, RunError> {
        let o = &spec.outputs;
        for path in o.save_state.iter().chain(&o.gif) {
            crate::io::check_writable(path).map_err(|e| usage(path, e))?;
        }
        if o.checkpoint_every_s.is_some() && o.out.is_none() {
            return Err(RunError::Usage(
                "--checkpoint-every needs --out DIR: checkpoints go into DIR/checkpoints".into(),
            ));
        }
        for dir in [&o.frames, &o.vtk, &o.csv_particles].into_iter().flatten() {
            created.dir(dir)?;
            crate::io::check_writable(&dir.join("probe")).map_err(|e| usage(dir, e))?;
        }
        let info = RunInfo::new(setup, backend, spec.fixed_dt_s);
        let mut outputs = Self {
            dir: o.out.clone(),
            series: None,
            info,
            gif: o.gif.clone().map(GifTarget::Pending),
            checkpoints: None,
        };
        if let Some(dir) = &o.out {
            created.dir(dir)?;
            let series_path = dir.join("series.csv");
            outputs.series = Some(
                match resumed_at {
                    Some(steps) if series_path.exists() => {
                        SeriesWriter::resume(&series_path, steps)
                    }
                    _ => SeriesWriter::create(&series_path),
                }
                .map_err(|e| usage(&series_path, e))?,
            );
            outputs
                .info
                .write(&dir.join("run.json"))
                .map_err(|e| usage(dir, e))?;
            if o.checkpoint_every_s.is_some() {
                let ckpt = dir.join("checkpoints");
                created.dir(&ckpt)?;
                outputs.checkpoints = Some(ckpt);
            }
        }
        Ok(outputs)
    }

    pub(super) fn row(&mut self, sim: &Simulation) -> Result<Diagnostics, RunError> {
        let d = Diagnostics::measure(sim.particles(), sim.world());
        if let Some(series) = &mut self.series {
            series
                .row(sim.steps(), sim.time_s(), sim.last_dt_s(), &d)
                .map_err(|e| RunError::Failed(format!("cannot write series.csv: {e}")))?;
        }
        Ok(d)
    }

    /// Frames, VTK and CSV particle files for the current state.
    pub(super) fn snapshot(
        &mut self,
        sim: &Simulation,
        o: &OutputSpec,
        vtk: &mut Collection,
    ) -> Result<(), RunError> {
        let failed = |path: &Path, e: std::io::Error| {
            RunError::Failed(format!("cannot write {}: {e}", path.display()))
        };
        let step = sim.steps();
        if o.frames.is_some() || self.gif.is_some() {
            let picture = render::draw(sim.particles(), sim.world(), sim.time_s(), o.color);
            if let Some(dir) = &o.frames {
                let path = particles::numbered(dir, "frame", step, "png");
                render::write_png(&picture, &path).map_err(|e| failed(&path, e))?;
            }
            // Frames every `every_s` of simulated time play at 25 per second.
            self.gif = match self.gif.take() {
                Some(GifTarget::Pending(path)) => Some(GifTarget::Open(
                    GifWriter::create(&path, &picture).map_err(|e| failed(&path, e))?,
                )),
                other => other,
            };
            if let Some(GifTarget::Open(gif)) = &mut self.gif {
                gif.add(&picture, 4)
                    .map_err(|e| RunError::Failed(format!("cannot write the GIF: {e}")))?;
            }
        }
        // Both particle files list the particles in id order: sort once.
        let by_id = (o.vtk.is_some() || o.csv_particles.is_some()).then(|| sim.particles_by_id());
        let by_id = by_id.as_deref().unwrap_or_default();
        if let Some(dir) = &o.vtk {
            let name = particles::numbered(dir, "particles", step, "vtp");
            particles::write_vtp(&name, by_id).map_err(|e| failed(&name, e))?;
            let file = name
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            let pvd = dir.join("particles.pvd");
            vtk.add(&pvd, sim.time_s(), file)
                .map_err(|e| failed(&pvd, e))?;
        }
        if let Some(dir) = &o.csv_particles {
            let path = particles::numbered(dir, "particles", step, "csv");
            particles::write_csv(&path, by_id).map_err(|e| failed(&path, e))?;
        }
        Ok(())
    }

    pub(super) fn checkpoint(
        &mut self,
        sim: &Simulation,
        header: CheckpointHeader,
    ) -> Result<(), RunError> {
        let Some(dir) = &self.checkpoints else {
            return Ok(());
        };
        let path = checkpoint::path_for(dir, sim.steps());
        let c = Checkpoint {
            header,
            steps: sim.steps(),
            time_s: sim.time_s(),
            last_dt_s: sim.last_dt_s(),
            particles: sim.particles().to_vec(),
        };
        checkpoint::write(&path, &c)
            .and_then(|()| checkpoint::prune(dir))
            .map_err(|e| RunError::Failed(format!("cannot write {}: {e}", path.display())))
    }

    pub(super) fn finish(&mut self, summary: &RunSummary) -> Result<(), RunError> {
        if let Some(GifTarget::Open(gif)) = self.gif.take() {
            gif.finish()
                .map_err(|e| RunError::Failed(format!("cannot write the GIF: {e}")))?;
        }
        self.info.summary = Some(summary.clone());
        if let Some(dir) = &self.dir {
            self.info
                .write(&dir.join("run.json"))
                .map_err(|e| RunError::Failed(format!("cannot write run.json: {e}")))?;
        }
        Ok(())
    }
}
