//! The wall particles' own pass: Adami, Hu & Adams 2012, "A generalized wall boundary condition
//! for smoothed particle hydrodynamics", J. Comput. Phys. 231, §2.3.
//!
//! Each wall particle `w` takes one pressure, a kernel-weighted average over its fluid
//! neighbours `f` with the hydrostatic (and wall-acceleration) term, eq. (27):
//! `p_w = (Σ_f p_f W_wf + (g − a_w)·Σ_f ρ_f r_wf W_wf) / Σ_f W_wf`, zero with no fluid neighbour
//! (and clamped at zero, as the fluid's equation of state clamps), its density from the equation
//! of state, eq. (28), and for no slip the velocity `2 v_w − ṽ_w`, `ṽ_w` the same average of the
//! fluid's velocity, eqs. (22)–(23). The walls here are fixed: `v_w = a_w = 0`. The fluid then
//! meets the wall particles as neighbours carrying those values ([`super::forces`]).
//!
//! The pass runs after the fluid's density pass published its pressures; its values live in
//! [`WallColumns`] beside the fluid's, indexed as the boundary's sorted particles. A wall
//! particle's sum runs over its fluid candidates in the grid's fixed order, so its values are
//! the same bits whoever computes them: the shared snapshot computes every wall particle, a
//! domain those in its own columns and takes its halo's from its neighbours.

use super::pairs::{self, Pairs, splat};
use super::{Snapshot, World};
use crate::kernel::Kernel;
use crate::lanes::{Column, sum_lanes};
use wide::f32x8;

crate::choice::choice! {
    /// How the walls' pressure is found (`--wall-pressure`, `[physics] wall_pressure`).
    #[derive(Default)]
    pub enum WallPressure {
        /// For each fluid–wall pair, the fluid particle's own pressure with the hydrostatic term,
        /// `p_b = p_i + ρ_i g·(r_b − r_i)`, and its density: the seed's.
        #[default]
        PerPair = "per-pair",
        /// Adami, Hu & Adams 2012 eq. (27): one pressure per wall particle from its fluid
        /// neighbours, computed by a pass over the walls (WCSPH).
        Adami = "adami",
    }
}

/// What a wall pass gives each wall particle, as the fluid's neighbour sums read it.
#[derive(Clone, Debug, Default)]
pub struct WallColumns {
    /// `p_w/ρ_w²`, in Pa·m⁶/kg².
    pub pressure_over_density_sq: Column,
    /// `1/ρ_w`, in m³/kg.
    pub specific_volume_m3_kg: Column,
    /// The no-slip velocity `2 v_w − ṽ_w`, in m/s.
    pub vx_m_s: Column,
    pub vy_m_s: Column,
}

/// One wall particle's values, in the order [`WallColumns::values`] lists them.
pub const WALL_VALUES: usize = 4;

impl WallColumns {
    /// Makes room for `n` wall particles, keeping what is there.
    pub fn ensure(&mut self, n: usize) {
        for column in self.columns_mut() {
            if column.len() != n {
                column.resize(n);
            }
        }
    }

    fn columns_mut(&mut self) -> [&mut Column; WALL_VALUES] {
        [
            &mut self.pressure_over_density_sq,
            &mut self.specific_volume_m3_kg,
            &mut self.vx_m_s,
            &mut self.vy_m_s,
        ]
    }

    /// Wall particle `w`'s values.
    pub fn values(&self, w: usize) -> [f32; WALL_VALUES] {
        [
            self.pressure_over_density_sq.get(w),
            self.specific_volume_m3_kg.get(w),
            self.vx_m_s.get(w),
            self.vy_m_s.get(w),
        ]
    }

    pub fn set(&mut self, w: usize, values: [f32; WALL_VALUES]) {
        for (column, v) in self.columns_mut().into_iter().zip(values) {
            column.set(w, v);
        }
    }
}

/// Writes the wall particles `walls` (indices of the boundary's sorted particles) into
/// `snapshot.walls`, from the fluid's pressures, densities and velocities in its columns.
pub fn wall_pass(walls: impl IntoIterator<Item = usize>, snapshot: &mut Snapshot, world: &World) {
    let count = world.boundary.positions_m.len();
    let mut out = std::mem::take(&mut snapshot.walls);
    out.ensure(count);
    crate::with_kernel!(&world.kernel, |kernel| {
        for w in walls {
            out.set(w, wall_values(kernel, w, snapshot, world));
        }
    });
    snapshot.walls = out;
}

/// Wall particle `w`'s values by eqs. (22), (27) and (28).
#[inline]
fn wall_values<K: Kernel>(
    kernel: &K,
    w: usize,
    snapshot: &Snapshot,
    world: &World,
) -> [f32; WALL_VALUES] {
    let fluid = &snapshot.columns;
    let position = world.boundary.positions_m[w];
    let at = splat(position);
    // Σ W, Σ p W, Σ ρ r_wf W, Σ v W (the kernel's norm cancels in every ratio).
    let [mut weight, mut pressure] = [f32x8::ZERO; 2];
    let [mut column_x, mut column_y] = [f32x8::ZERO; 2];
    let [mut vx, mut vy] = [f32x8::ZERO; 2];
    pairs::fluid(snapshot, position, |first, x, y| {
        let pair = Pairs::new(kernel, at, x, y);
        let shape = pair.masked(kernel.shape_r2_lanes(pair.r2));
        let volume = fluid.specific_volume_m3_kg.load(first);
        let density = f32x8::ONE / volume;
        let p = fluid.pressure_over_density_sq.load(first) * density * density;
        weight += shape;
        pressure += pair.masked(p * shape);
        // r_wf = r_w − r_f, the pair's offset.
        column_x += pair.masked(density * shape) * pair.dx;
        column_y += pair.masked(density * shape) * pair.dy;
        vx += pair.masked(fluid.vx_m_s.load(first) * shape);
        vy += pair.masked(fluid.vy_m_s.load(first) * shape);
    });
    let weight = sum_lanes(weight);
    let rho0 = world.rest_density_kg_m3();
    if weight <= 0.0 {
        return [0.0, 1.0 / rho0, 0.0, 0.0];
    }
    let g = world.gravity_m_s2;
    let hydrostatic = g.x * sum_lanes(column_x) + g.y * sum_lanes(column_y);
    let p_w = ((sum_lanes(pressure) + hydrostatic) / weight).max(0.0);
    let rho_w = world.eos.density_kg_m3(p_w);
    [
        p_w / (rho_w * rho_w),
        1.0 / rho_w,
        -sum_lanes(vx) / weight,
        -sum_lanes(vy) / weight,
    ]
}
