//! What an open run writes as it goes: run.json, the series' and the sensors' rows, the
//! pictures and particle files that are due, checkpoints, and the run's end.

use super::*;

impl Outputs {
    pub(in crate::runner) fn write_info(&self) -> Result<(), RunError> {
        if let Some(dir) = &self.dir {
            let path = dir.join(RUN_JSON);
            self.info
                .write(&path)
                .map_err(|source| RunError::Write { path, source })?;
        }
        Ok(())
    }

    /// Whether the series has a row of step `step` (one kept from the run resumed).
    pub(in crate::runner) fn has_row(&self, step: u64) -> bool {
        self.series.is_some() && self.last_row_step == Some(step)
    }

    /// Writes the series' row of `sim`'s state, measured as `d`.
    pub(in crate::runner) fn row(
        &mut self,
        sim: &Simulation,
        d: &Diagnostics,
    ) -> Result<(), RunError> {
        if let (Some(series), Some(dir)) = (&mut self.series, &self.dir) {
            series
                .row(&SeriesRow::new(
                    sim.steps(),
                    sim.time_s(),
                    sim.last_dt_s(),
                    d,
                    solve_iterations(sim),
                ))
                .map_err(|source| RunError::Write {
                    path: dir.join(SERIES_CSV),
                    source,
                })?;
            self.last_row_step = Some(sim.steps());
            self.series_rows += 1;
        }
        Ok(())
    }

    /// The rows the series holds, if the run writes one.
    pub(in crate::runner) fn series_rows(&self) -> Option<u64> {
        self.series.as_ref().map(|_| self.series_rows)
    }

    /// The sensors' row of `sim`'s last step.
    pub(in crate::runner) fn sensors_row(&mut self, sim: &Simulation) -> Result<(), RunError> {
        if let (Some(sensors), Some(dir)) = (&mut self.sensors, &self.dir) {
            sensors
                .row(sim.steps(), sim.time_s(), &sim.sensor_readings_pa())
                .map_err(|source| RunError::Write {
                    path: dir.join(SENSORS_CSV),
                    source,
                })?;
        }
        Ok(())
    }

    /// Frames, VTK and CSV particle files for the current state.
    pub(in crate::runner) fn snapshot(
        &mut self,
        sim: &Simulation,
        o: &OutputSpec,
        vtk: &mut Collection,
    ) -> Result<(), RunError> {
        let failed = |path: &Path, source: std::io::Error| RunError::Write {
            path: path.to_owned(),
            source,
        };
        let step = sim.steps();
        if o.frames.is_some() || self.gif.is_some() {
            let picture = render::draw(sim.particles()?, sim.world(), sim.time_s(), o.color);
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
            if let (Some(GifTarget::Open(gif)), Some(path)) = (&mut self.gif, &o.gif) {
                gif.add(&picture, 4).map_err(|e| failed(path, e))?;
            }
        }
        // Both particle files list the particles in id order: sort once.
        let by_id = match o.vtk.is_some() || o.csv_particles.is_some() {
            true => sim.particles_by_id()?,
            false => Vec::new(),
        };
        let by_id = by_id.as_slice();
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

    pub(in crate::runner) fn checkpoint(
        &mut self,
        sim: &Simulation,
        header: CheckpointHeader,
    ) -> Result<(), RunError> {
        let Some(dir) = &self.checkpoints else {
            return Ok(());
        };
        // The rows the checkpoint counts reach the disk before it does: after a power loss its
        // resume finds them all (the rename of the checkpoint syncs its folder).
        if let (Some(series), Some(run)) = (&mut self.series, &self.dir) {
            series.sync().map_err(|source| RunError::Write {
                path: run.join(SERIES_CSV),
                source,
            })?;
        }
        if let (Some(sensors), Some(run)) = (&mut self.sensors, &self.dir) {
            sensors.sync().map_err(|source| RunError::Write {
                path: run.join(SENSORS_CSV),
                source,
            })?;
        }
        let path = checkpoint::path_for(dir, sim.steps());
        let run_id = header.run_id.clone();
        let c = Checkpoint {
            header,
            clock: sim.clock(),
            particles: sim.particles()?.to_vec(),
        };
        checkpoint::write(&path, &c).map_err(|source| RunError::Write { path, source })?;
        // An old checkpoint that will not go (removed or protected by hand) costs disk, not the
        // run: said once per file, and the run goes on.
        for (old, error) in checkpoint::prune(dir, sim.steps(), |p| is_checkpoint_of(p, &run_id)) {
            if self.unpruned.insert(old.clone()) {
                use std::io::Write as _;
                let _ = writeln!(
                    std::io::stderr(),
                    "sph2d: warning: could not remove the old checkpoint {}: {error}",
                    old.display()
                );
            }
        }
        Ok(())
    }

    /// Records how the run ended in run.json, with its summary.
    pub(in crate::runner) fn finish(
        &mut self,
        status: RunStatus,
        error: Option<String>,
        summary: Option<RunSummary>,
        gif: Option<&Path>,
    ) -> Result<(), RunError> {
        self.info.summary = summary;
        if let (Some(GifTarget::Open(g)), Some(path)) = (self.gif.take(), gif)
            && let Err(source) = g.finish()
        {
            let e = RunError::Write {
                path: path.to_owned(),
                source,
            };
            self.record_failure(crate::report::chain(&e))?;
            return Err(e);
        }
        self.info.status = status;
        self.info.error = error;
        self.write_info()?;
        crate::io::run_recorded().store(self.dir.is_some(), std::sync::atomic::Ordering::SeqCst);
        Ok(())
    }

    /// Records in run.json that the run failed after its steps: an output written at its end
    /// could not be.
    pub(in crate::runner) fn record_failure(&mut self, error: String) -> Result<(), RunError> {
        self.info.status = RunStatus::Failed;
        self.info.error = Some(error);
        self.write_info()
    }
}
