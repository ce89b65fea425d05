use super::StepScratch;
use super::pairs::{self, Pairs, splat};
use super::{
    DensityModel, DiffusionCorrection, Mine, ParticleFault, Phase, Snapshot, StepContext, World,
};
use crate::kernel::Kernel;
use crate::lanes::sum_lanes;
use crate::particle::Particle;
use glam::Vec2;
use wide::f32x8;

/// The smallest determinant of the renormalisation matrix that is inverted: the matrix is the
/// identity in a full kernel and about half of it at a flat free surface; below this the particle
/// has a few neighbours, or neighbours along one line, and its inverse would amplify noise.
const RENORMALISATION_DET_MIN: f32 = 0.01;

/// `η²/h²`, the least `|r_ij|²/h²` the density diffusion divides by ([`density_rate`]).
const DIFFUSION_ETA_SQ_PER_H_SQ: f32 = 0.04;

/// Phase (a): density by summation, or advanced by the continuity equation over the step,
/// then pressure from the Tait equation of state.
pub(super) fn density_pressure<K: Kernel>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    pairs::each(
        out,
        mine,
        &snapshot.scratch,
        Phase::DensityPressure,
        |me, index, scratch| {
            let mut density = match world.density_model {
                DensityModel::Summation => {
                    summed_density_kg_m3((me.position_m, index), snapshot, kernel, world)
                }
                DensityModel::Diffusive {
                    diffusion_m2_s,
                    correction,
                } => {
                    let rate = match correction {
                        DiffusionCorrection::Fixed(gradient) => density_rate::<K, false>(
                            (me, index),
                            snapshot,
                            kernel,
                            world,
                            diffusion_m2_s,
                            gradient,
                        ),
                        DiffusionCorrection::Renormalised => {
                            let own = scratch.density_gradient_kg_m4();
                            density_rate::<K, true>(
                                (me, index),
                                snapshot,
                                kernel,
                                world,
                                diffusion_m2_s,
                                own,
                            )
                        }
                    };
                    me.density_kg_m3 + ctx.dt_s * rate
                }
            };
            if let Some(fault) = &world.fault {
                fault.apply(Phase::DensityPressure, ctx, me.id, &mut density);
            }
            Particle {
                density_kg_m3: density,
                pressure_pa: world.eos.pressure_pa(density),
                ..*me
            }
        },
    )
}

/// Density by summation at `p`, Monaghan 1992 (Müller et al. 2003 eq. (3), the seed
/// report's eq. (2)), `ρ_i = Σ_j m_j W(r_i − r_j)` with the run's kernel (Müller's poly6 for
/// the seed's set) over fluid and boundary neighbours (the boundary
/// particles are a lattice of the same mass, so a particle at a wall sees a full kernel).
/// Candidates are taken eight at a time ([`crate::lanes`]), in the grid's fixed order.
#[inline(always)]
pub(super) fn summed_density_kg_m3<K: Kernel>(
    (p, index): (Vec2, usize),
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
) -> f32 {
    let mass_norm = world.particle_mass_kg * kernel.norm();
    let (px, py) = splat(p);
    let mut sum = f32x8::ZERO;
    let mut add = |_, x: f32x8, y: f32x8| {
        let (dx, dy) = (px - x, py - y);
        sum += kernel.shape_r2_lanes(dx * dx + dy * dy);
    };
    let notes = pairs::fluid_recording(snapshot, kernel, p, &mut add);
    pairs::walls_recording((world, snapshot), kernel, (index, p), notes, &mut add);
    mass_norm * sum_lanes(sum)
}

/// `Dρ_i/Dt` in kg/(m³ s) by the continuity equation, `Σ_j m (v_i − v_j)·∇W_ij` over fluid and wall
/// neighbours (the walls at rest; the gradient divided by its lattice normalisation, as the
/// pressure's, so a uniform compression is exact on the lattice), plus Molteni & Colagrossi's
/// diffusion `2 D Σ_j (ρ_j − ρ_i − G·r_ji)(r_ji·∇_i W_ij)/|r_ij|² V_j` with `D = δ h c0`, between
/// fluid particles. `G` is `gradient` (the hydrostatic one, Fourtakas's; zero for Molteni's), or
/// where `PAIR_GRADIENT` (Antuono's) the mean of `gradient`, the particle's own renormalised
/// gradient, and the neighbour's in the snapshot's columns. The neighbours' velocities and
/// densities are the step's start, in the grid's order.
///
/// `|r_ij|²` is at least `η² = 0.04 h²` ([`DIFFUSION_ETA_SQ_PER_H_SQ`]): Müller's spiky gradient
/// does not vanish at `r = 0`, so `(r_ji·∇W)/|r|²` grows as `1/r`, and two particles that the
/// seed's wall guard laid on a wall's line a few micrometres apart in a thin film would exchange
/// density without bound in one step. Morris, Fox & Zhu 1997 (J. Comput. Phys. 136, eq. (8)) bound
/// their Laplacian's `1/r²` the same way with `0.01 h²`; `0.04 h²` is the least that keeps an
/// isolated pair at the CFL step from reversing its difference (`src/solver/test.rs`). Pairs
/// farther than `η = 0.2 h` keep their bits.
#[inline(always)]
fn density_rate<K: Kernel, const PAIR_GRADIENT: bool>(
    (me, index): (&Particle, usize),
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    diffusion_m2_s: f32,
    gradient: Vec2,
) -> f32 {
    let fluid = &snapshot.columns;
    let (p, v, rho) = (me.position_m, me.velocity_m_s, me.density_kg_m3);
    let at = splat(p);
    let (vx, vy) = splat(v);
    let rho_lanes = f32x8::splat(rho);
    let (gx, gy) = splat(gradient);
    let half = f32x8::splat(0.5);
    let h = world.smoothing_length_m();
    let eta_sq = f32x8::splat(DIFFUSION_ETA_SQ_PER_H_SQ * h * h);
    let over_eta_sq = f32x8::splat(1.0 / (DIFFUSION_ETA_SQ_PER_H_SQ * h * h));
    let [mut divergence, mut diffusion] = [f32x8::ZERO; 2];
    let notes = pairs::fluid_recording(snapshot, kernel, p, |first, x, y| {
        let pair = Pairs::new(kernel, at, x, y);
        // (dW/dr)/r, the diffusion's (r_ji·∇W)/|r|², is (dW/dr)·r/η² inside η.
        let diffusion_weight = pair
            .r2
            .simd_lt(eta_sq)
            .select(pair.grad_over_r * pair.r2 * over_eta_sq, pair.grad_over_r);
        let (wx, wy) = (pair.grad_over_r * pair.dx, pair.grad_over_r * pair.dy);
        let dvx = pair.masked(vx - fluid.vx_m_s.load(first));
        let dvy = pair.masked(vy - fluid.vy_m_s.load(first));
        divergence += dvx * wx + dvy * wy;
        // r_ji·∇_i W_ij / |r_ij|² is −∇W/r; V_j = m/ρ_j (the mass outside the sum).
        let rho_j = fluid.density_kg_m3.load(first);
        let (hx, hy) = if PAIR_GRADIENT {
            (
                half * (gx + fluid.density_gradient_x_kg_m4.load(first)),
                half * (gy + fluid.density_gradient_y_kg_m4.load(first)),
            )
        } else {
            (gx, gy)
        };
        // r_ji = −(dx, dy).
        let difference = rho_j - rho_lanes + (hx * pair.dx + hy * pair.dy);
        diffusion -= pair.masked(difference * diffusion_weight / rho_j);
    });
    let [mut bx, mut by] = [f32x8::ZERO; 2];
    pairs::walls_recording((world, snapshot), kernel, (index, p), notes, |_, x, y| {
        let pair = Pairs::new(kernel, at, x, y);
        bx += pair.grad_over_r * pair.dx;
        by += pair.grad_over_r * pair.dy;
    });
    let walls = v.dot(Vec2::new(sum_lanes(bx), sum_lanes(by)));
    let m = world.particle_mass_kg;
    m * world.pressure_gradient_normalisation * (sum_lanes(divergence) + walls)
        + 2.0 * diffusion_m2_s * m * sum_lanes(diffusion)
}

/// The renormalised density gradient of Antuono et al. 2010 that their diffusion reads,
/// `⟨∇ρ⟩_i = L_i Σ_j (ρ_j − ρ_i) ∇_i W_ij V_j` with `L_i = (Σ_j r_ji ⊗ ∇_i W_ij V_j)⁻¹`, over
/// fluid neighbours (as the diffusion). The renormalisation makes it exact on any linear field,
/// at a free surface too, for any kernel gradient and any volumes, as long as both sums take
/// the same: so here the density kernel's gradient (no square root) and the rest volume
/// `V = m/ρ0` (no division), where Antuono's `m/ρ_j` would change the result by the density's
/// few per cent and cost a division per pair. Zero where the matrix is nearly singular
/// ([`RENORMALISATION_DET_MIN`]): the pairs there diffuse as Molteni's do.
pub(super) fn density_gradient<K: Kernel>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
) -> Result<(), ParticleFault> {
    pairs::each(
        out,
        mine,
        &snapshot.scratch,
        Phase::DensityGradient,
        |me, _, scratch| {
            let gradient = renormalised_density_gradient(me, snapshot, kernel, world);
            *scratch = StepScratch::density_gradient(gradient);
            *me
        },
    )
}

#[inline(always)]
fn renormalised_density_gradient<K: Kernel>(
    me: &Particle,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
) -> Vec2 {
    let fluid = &snapshot.columns;
    let p = me.position_m;
    let (px, py) = splat(p);
    let rho_lanes = f32x8::splat(me.density_kg_m3);
    // Over the constant `−6 norm V`, which both sums share: the matrix, symmetric
    // (`r_ji ⊗ ∇_i W_ij` is `−(h² − r²)² r_ij ⊗ r_ij` times it), and the density sum. The
    // particle itself has `r_ij = 0` and adds nothing.
    let [mut xx, mut xy, mut yy, mut sx, mut sy] = [f32x8::ZERO; 5];
    pairs::fluid(snapshot, p, |first, x, y| {
        let (dx, dy) = (px - x, py - y);
        let w = kernel.renormalisation_gradient_shape_lanes(dx * dx + dy * dy);
        let (wx, wy) = (w * dx, w * dy);
        xx -= dx * wx;
        xy -= dx * wy;
        yy -= dy * wy;
        // Lanes out of reach have w = 0; their density (padding) stays finite.
        let difference = fluid.density_kg_m3.load(first) - rho_lanes;
        sx += difference * wx;
        sy += difference * wy;
    });
    let scale = kernel.renormalisation_gradient_scale() * world.particle_mass_kg
        / world.rest_density_kg_m3();
    let [xx, xy, yy] = [xx, xy, yy].map(|v| scale * sum_lanes(v));
    let (sx, sy) = (scale * sum_lanes(sx), scale * sum_lanes(sy));
    let det = xx * yy - xy * xy;
    if det > RENORMALISATION_DET_MIN {
        Vec2::new(yy * sx - xy * sy, xx * sy - xy * sx) / det
    } else {
        Vec2::ZERO
    }
}
