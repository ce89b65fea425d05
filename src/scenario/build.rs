//! From a scenario's geometry, resolution and physics to its world and particles: each derived
//! quantity once, every refusal before the grid and the particles are allocated.

use super::{
    Block, CELLS_PER_PARTICLE, DensityDiffusion, Geometry, Physics, Resolution, SPARSE_GRID_CELLS,
    ScenarioKind, Setup, SetupError, memory,
};
use crate::boundary::Boundary;
use crate::grid::Grid;
use crate::kernel::Kernels;
use crate::particle::Particle;
use crate::sensor::Sensor;
use crate::solver::viscosity::ViscosityModel;
use crate::solver::{DensityModel, DiffusionCorrection, Tait, World, timestep::TimeStepRule};
use glam::{DVec2, Vec2};

/// [`super::build_with`], refused before anything is allocated if a backend that costs `backend`
/// could not hold it.
pub fn build_checked(
    kind: ScenarioKind,
    geometry: Geometry,
    resolution: Resolution,
    physics: Physics,
    backend: memory::BackendCost,
) -> Result<Setup, SetupError> {
    let spacing_m = lattice_spacing(&geometry, resolution)?;
    let fluid_count = fluid_particles(&geometry, spacing_m)?;
    let support_m = physics.support_factor * spacing_m;
    let kernel = KernelConstants::new(&physics, support_m, spacing_m)?;
    let layers = (physics.support_factor.ceil() as usize).max(1);
    let boundary_count = Boundary::count(geometry.tank_m, spacing_m, layers) as u64;
    // The grid covers the tank and its walls, with one cell to spare on each side.
    let margin = Vec2::splat(layers as f32 * spacing_m + support_m);
    let cells = check_grid(
        &geometry,
        &physics,
        margin,
        support_m,
        fluid_count + boundary_count,
    )?;
    let estimate = memory::Estimate {
        fluid_particles: fluid_count,
        boundary_particles: boundary_count,
        cells: cells.x * cells.y,
        // What `Program::for_world` will run: DFSPH's constants, Antuono's gradient.
        step_scratch: physics.solver.kind == crate::solver::SolverKind::Dfsph
            || physics.density_diffusion == super::DensityDiffusion::Antuono,
    };
    // The grid and the particles are allocated next: refuse before.
    estimate.check(backend)?;
    let grid = Grid::new(-margin, geometry.tank_m + margin, support_m);
    let boundary = Boundary::tank(geometry.tank_m, spacing_m, layers, grid);
    let particles = lay_out(&geometry.blocks, spacing_m, &physics, fluid_count);
    let world = std::sync::Arc::new(world(&geometry, &physics, spacing_m, kernel, boundary));
    Ok(Setup {
        kind,
        geometry,
        physics,
        world,
        particles,
        memory: estimate,
    })
}

/// The spacing nearest the one `resolution` asks for that divides the base length: 0.5 to 1.5
/// times it (0.75 to 1.25 from two divisions on), so the count stays near the one asked for.
fn lattice_spacing(geometry: &Geometry, resolution: Resolution) -> Result<f32, SetupError> {
    let fluid_area: f32 = geometry.blocks.iter().map(Block::area_m2).sum();
    let target_spacing = match resolution {
        Resolution::Particles(0) => {
            return Err(SetupError::Resolution(
                "--particles must be at least 1".into(),
            ));
        }
        Resolution::Particles(n) => (fluid_area as f64 / n as f64).sqrt() as f32,
        Resolution::Spacing(s) if !(s > 0.0 && s.is_finite()) => {
            return Err(SetupError::Resolution(format!(
                "--spacing must be a positive number of metres, got {s}"
            )));
        }
        Resolution::Spacing(s) => s,
    };
    let divisions = (geometry.base_length_m / target_spacing).round();
    // No division: the base, the first block's side, is under half the spacing asked for.
    Ok(if divisions >= 1.0 {
        geometry.base_length_m / divisions
    } else {
        target_spacing
    })
}

/// How many fluid particles the blocks hold at `spacing_m`; every block the user wrote holds
/// water, or the run does not start.
fn fluid_particles(geometry: &Geometry, spacing_m: f32) -> Result<u64, SetupError> {
    let mut fluid_count = 0u64;
    for (i, b) in geometry.blocks.iter().enumerate() {
        let e = ((b.max_m - b.min_m) / spacing_m).round();
        if e.min_element() < 1.0 {
            return Err(SetupError::Resolution(format!(
                "no fluid particle fits block {} ({:?}..{:?} m): it is narrower or lower than half the particle spacing ({spacing_m} m); make it larger or the spacing smaller",
                i + 1,
                b.min_m.to_array(),
                b.max_m.to_array()
            )));
        }
        fluid_count += e.x as u64 * e.y as u64;
    }
    Ok(fluid_count)
}

/// The kernel at the run's support, and what the lattice fixes of it.
struct KernelConstants {
    kernel: Kernels,
    particle_mass_kg: f32,
    pressure_gradient_normalisation: f32,
}

impl KernelConstants {
    fn new(physics: &Physics, support_m: f32, spacing_m: f32) -> Result<Self, SetupError> {
        let kernel = physics.kernel.build(support_m);
        let particle_mass_kg =
            physics.rest_density_kg_m3 / lattice_density_sum(&kernel, support_m, spacing_m);
        let pressure_gradient_normalisation = if kernel.lattice_normalised_gradient() {
            1.0 / lattice_gradient_sum(
                &kernel,
                support_m,
                spacing_m,
                particle_mass_kg / physics.rest_density_kg_m3,
            )
        } else {
            1.0
        };
        // A kernel's constants overflow (or underflow to zero and divide) as the spacing
        // shrinks: poly6's 4/(π h⁸) first (below a support of about 17 µm), the spiky and
        // viscosity kernels' 1/h⁵ later, Wendland's and the cubic spline's 1/h⁴ below about
        // 0.3 nm. The density of a particle on the lattice and a pair's gradient one spacing
        // apart must be finite.
        let finite = |x: f32| x.is_finite() && x > 0.0;
        let gradient = kernel.grad_over_r(spacing_m);
        if !(finite(kernel.norm() * particle_mass_kg)
            && gradient.is_finite()
            && gradient != 0.0
            && finite(pressure_gradient_normalisation))
        {
            return Err(SetupError::Resolution(format!(
                "the particle spacing ({spacing_m:e} m) is too fine for 32-bit kernel sums: the {} kernel's constants overflow (Müller's below a support of about 17 µm, the others' below about 0.3 nm); use fewer --particles, a larger --spacing or a larger tank",
                physics.kernel.name()
            )));
        }
        Ok(Self {
            kernel,
            particle_mass_kg,
            pressure_gradient_normalisation,
        })
    }
}

/// The grid's cells in x and y over the tank and `margin`, refused where their indices would not
/// fit in 32 bits or where they would outnumber `particles` (fluid and wall) many times.
fn check_grid(
    geometry: &Geometry,
    physics: &Physics,
    margin: Vec2,
    support_m: f32,
    particles: u64,
) -> Result<DVec2, SetupError> {
    let cells = ((geometry.tank_m + 2.0 * margin) / support_m)
        .ceil()
        .as_dvec2();
    if cells.x * cells.y >= crate::grid::MAX_CELLS as f64 {
        return Err(SetupError::TooManyCells {
            cells: (cells.x * cells.y) as u64,
        });
    }
    let all_particles = particles as f64;
    if cells.x * cells.y > SPARSE_GRID_CELLS.max(CELLS_PER_PARTICLE * all_particles) {
        let water: f64 = geometry
            .blocks
            .iter()
            .map(|b| ((b.max_m - b.min_m).x as f64) * ((b.max_m - b.min_m).y as f64))
            .sum();
        let covered = (geometry.tank_m + 2.0 * margin).as_dvec2();
        return Err(SetupError::SparseGrid {
            cells: (cells.x * cells.y) as u64,
            particles,
            water_percent: 100.0 * water / (geometry.tank_m.x as f64 * geometry.tank_m.y as f64),
            spacing_to_fit_m: (covered.x * covered.y / SPARSE_GRID_CELLS).sqrt()
                / physics.support_factor as f64,
        });
    }
    Ok(cells)
}

/// The blocks' particles at rest on a lattice of `spacing_m`, each at the centre of its cell of
/// the lattice, ids in the order laid out.
fn lay_out(blocks: &[Block], spacing_m: f32, physics: &Physics, count: u64) -> Vec<Particle> {
    let mut particles = Vec::with_capacity(count as usize);
    for block in blocks {
        let e = (block.max_m - block.min_m) / spacing_m;
        let (nx, ny) = (e.x.round() as usize, e.y.round() as usize);
        for j in 0..ny {
            for i in 0..nx {
                let offset = Vec2::new(i as f32 + 0.5, j as f32 + 0.5) * spacing_m;
                particles.push(Particle {
                    position_m: block.min_m + offset,
                    density_kg_m3: physics.rest_density_kg_m3,
                    id: particles.len() as u32,
                    ..Particle::default()
                });
            }
        }
    }
    particles
}

/// The world the phases read: the physics' models with their constants at this spacing.
fn world(
    geometry: &Geometry,
    physics: &Physics,
    spacing_m: f32,
    kernel: KernelConstants,
    boundary: Boundary,
) -> World {
    let support_m = physics.support_factor * spacing_m;
    let sound_speed_m_s =
        physics.sound_speed_factor * geometry.expected_speed_m_s(physics.gravity_m_s2);
    let smoothing_length_m = 0.5 * support_m;
    let (kinematic_viscosity_m2_s, artificial_viscosity_m2_s) = match physics.viscosity {
        ViscosityModel::Laplacian => (
            physics.viscosity_alpha * smoothing_length_m * sound_speed_m_s / 8.0,
            0.0,
        ),
        ViscosityModel::Artificial => (
            crate::solver::viscosity::WATER_KINEMATIC_VISCOSITY_M2_S,
            physics.viscosity_alpha * sound_speed_m_s * smoothing_length_m,
        ),
    };
    let sensors = geometry
        .sensors
        .iter()
        .map(|s| Sensor::place(s, geometry.tank_m, support_m, spacing_m))
        .collect();
    World {
        spacing_m,
        support_m,
        particle_mass_kg: kernel.particle_mass_kg,
        eos: Tait::new(physics.rest_density_kg_m3, sound_speed_m_s),
        gravity_m_s2: Vec2::new(0.0, -physics.gravity_m_s2),
        kinematic_viscosity_m2_s,
        viscosity_model: physics.viscosity,
        artificial_viscosity_m2_s,
        walls: physics.walls,
        wall_pressure: physics.wall_pressure,
        wall_contact: physics.wall_contact,
        density_model: density_model(physics, smoothing_length_m, sound_speed_m_s),
        kernel: kernel.kernel,
        pressure_gradient_normalisation: kernel.pressure_gradient_normalisation,
        boundary,
        time_step: TimeStepRule {
            smoothing_length_m,
            sound_speed_m_s,
            kinematic_viscosity_m2_s,
            cfl_factor: physics.cfl_factor,
            force_factor: 0.25,
            viscous_factor: 0.125,
        },
        solver: physics.solver,
        sensors,
        fault: None,
    }
}

/// The density's model: summation, or the continuity equation with the chosen diffusion term.
fn density_model(physics: &Physics, smoothing_length_m: f32, sound_speed_m_s: f32) -> DensityModel {
    match physics.density_diffusion {
        DensityDiffusion::None => DensityModel::Summation,
        kind => DensityModel::Diffusive {
            diffusion_m2_s: physics.diffusion_delta * smoothing_length_m * sound_speed_m_s,
            correction: match kind {
                DensityDiffusion::Antuono => DiffusionCorrection::Renormalised,
                DensityDiffusion::Fourtakas => DiffusionCorrection::Fixed(
                    physics.rest_density_kg_m3 / (sound_speed_m_s * sound_speed_m_s)
                        * Vec2::new(0.0, -physics.gravity_m_s2),
                ),
                _ => DiffusionCorrection::Fixed(Vec2::ZERO),
            },
        },
    }
}

/// `Σ_j W(r_ij) / m` for a particle inside an infinite square lattice of spacing `Δx`: the mass
/// `ρ0 / Σ W` makes the summation density of the initial lattice exactly `ρ0`, so the water
/// starts at rest pressure instead of with a discretisation error of a few percent.
pub(super) fn lattice_density_sum(kernel: &Kernels, support_m: f32, spacing_m: f32) -> f32 {
    let reach = (support_m / spacing_m).ceil() as i32;
    let mut sum = 0.0f64;
    for i in -reach..=reach {
        for j in -reach..=reach {
            let r = Vec2::new(i as f32, j as f32) * spacing_m;
            sum += kernel.value_r2(r.length_squared()) as f64;
        }
    }
    sum as f32
}

/// `−Σ_j V (x_j − x_i) ∂W/∂x_i` over an infinite square lattice of spacing `Δx` with particle
/// volume `V`: the first-order consistency condition of the SPH gradient, which is 1 for an exact
/// gradient (Bonet & Lok 1999, "Variational and momentum preservation aspects of SPH
/// formulations", CMAME 180, §3). For the spiky kernel at a support of 2.6 Δx it is 0.94: the
/// discrete pressure gradient is 6% weak, and a tank at rest would need 6% too much pressure to
/// hold its weight. Dividing by it (one constant, so the pair forces stay antisymmetric and
/// conserve momentum) makes the gradient exact on the initial lattice.
fn lattice_gradient_sum(kernel: &Kernels, support_m: f32, spacing_m: f32, volume_m2: f32) -> f32 {
    let reach = (support_m / spacing_m).ceil() as i32;
    let mut sum = 0.0f64;
    for i in -reach..=reach {
        for j in -reach..=reach {
            let r = Vec2::new(i as f32, j as f32) * spacing_m;
            let length = r.length();
            if length == 0.0 {
                continue;
            }
            // ∂W/∂x_i at x_i − x_j = −r is −∇W(r).x; the term is −V r.x (−∇W(r).x).
            sum += (volume_m2 * r.x * (kernel.grad_over_r(length) * r.x)) as f64;
        }
    }
    -sum as f32
}
