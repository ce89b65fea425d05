//! Solid walls as boundary particles: a frame of fixed particles on the same lattice as the fluid,
//! several layers deep, so that a fluid particle at a wall sees a full kernel support and its
//! summation density is right (the dummy particles of Adami, Hu & Adams 2012, §2.3). The wall
//! pressure each boundary particle exerts is extrapolated in the force phase.

use crate::grid::Grid;
use crate::lanes::Column;
use glam::Vec2;

crate::choice::choice! {
    /// Where the wall contact guard ([`Boundary::contact`]) puts a particle whose step would take
    /// it past a wall's surface (`--wall-contact`, `[physics] wall_contact`).
    #[derive(Default)]
    pub enum WallContact {
        /// On the surface, the first wall layer half a spacing away: the seed's. Two particles put
        /// there can end closer than any lattice has them (a film pair 62 µm apart came from it).
        #[default]
        Surface = "surface",
        /// Where it was across that wall before the step, inside the tank as every particle starts:
        /// the guard never places a particle nearer a wall than the flow brought it.
        Hold = "hold",
    }
}

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Boundary {
    /// Sorted by `grid`'s cells.
    pub positions_m: Vec<Vec2>,
    /// `positions_m` as columns, for the neighbour sums.
    pub columns: Coordinates,
    pub grid: Grid,
    /// The tank's inner width and height; its inner bottom-left corner is the origin.
    pub tank_m: Vec2,
    /// False for open space (no walls, nothing to contain).
    pub walls: bool,
}

/// The x and y columns of a set of points.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Coordinates {
    pub x_m: Column,
    pub y_m: Column,
}

impl Coordinates {
    fn of(points: &[Vec2]) -> Self {
        Self {
            x_m: Column::new(points.iter().map(|p| p.x)),
            y_m: Column::new(points.iter().map(|p| p.y)),
        }
    }
}

/// How many wall particles a wall of `length_m` holds along it, and their spacing there: the
/// nearest to `spacing_m` that divides the length.
pub fn along_wall(length_m: f32, spacing_m: f32) -> (usize, f32) {
    let n = ((length_m / spacing_m).round() as usize).max(1);
    (n, length_m / n as f32)
}

impl Boundary {
    /// The walls of a closed tank `tank_m` wide and high, `layers` particles deep, with particles
    /// `spacing_m` apart (along a wall, the spacing is adjusted to divide the wall's length).
    pub fn tank(tank_m: Vec2, spacing_m: f32, layers: usize, grid: Grid) -> Self {
        let along = |length: f32| -> Vec<f32> {
            let (n, step) = along_wall(length, spacing_m);
            (0..n).map(|i| (i as f32 + 0.5) * step).collect()
        };
        let outside = |k: usize| (k as f32 + 0.5) * spacing_m;
        // Columns across the whole frame: the left corner, the tank's width, the right corner.
        let mut xs: Vec<f32> = (0..layers).rev().map(|k| -outside(k)).collect();
        xs.extend(along(tank_m.x));
        xs.extend((0..layers).map(|k| tank_m.x + outside(k)));
        let mut points = Vec::new();
        for k in 0..layers {
            for &x in &xs {
                points.push(Vec2::new(x, -outside(k)));
                points.push(Vec2::new(x, tank_m.y + outside(k)));
            }
        }
        for y in along(tank_m.y) {
            for k in 0..layers {
                points.push(Vec2::new(-outside(k), y));
                points.push(Vec2::new(tank_m.x + outside(k), y));
            }
        }
        let mut grid = grid;
        let mut positions_m = Vec::with_capacity(points.len());
        grid.sort(&[&points], |p| *p, |_| 0, |_, _| {}, &mut positions_m);
        Self {
            columns: Coordinates::of(&positions_m),
            positions_m,
            grid,
            tank_m,
            walls: true,
        }
    }

    /// No walls at all: for tests in open space (the grid still bounds the search cells).
    pub fn open(grid: Grid) -> Self {
        let mut grid = grid;
        grid.sort(&[], |p: &Vec2| *p, |_| 0, |_, _| {}, &mut Vec::new());
        Self {
            positions_m: Vec::new(),
            columns: Coordinates::of(&[]),
            grid,
            tank_m: Vec2::ZERO,
            walls: false,
        }
    }

    /// The wall contact guard, applied after each integration step to a particle that was at
    /// `before` and would move to `p` with velocity `v`: if `p` is past a wall's surface, `model`
    /// says where it goes, and it loses the velocity component into the wall (an inelastic
    /// contact). The boundary particles are what keep the fluid in; the guard only catches the
    /// rare particle of a thin film whose pressure stays too low to stop it (free surface
    /// above, wall below). Its use is counted per particle and reported, so a run shows how
    /// often it acted. Returns the corrected position and velocity, and whether anything was
    /// corrected.
    #[inline]
    pub fn contact(
        &self,
        model: WallContact,
        before: Vec2,
        mut p: Vec2,
        mut v: Vec2,
    ) -> (Vec2, Vec2, bool) {
        let inside = self.contains(p);
        if !inside {
            let (low, high) = match model {
                WallContact::Surface => (Vec2::ZERO, self.tank_m),
                WallContact::Hold => (before, before),
            };
            if p.x < 0.0 {
                p.x = low.x;
                v.x = v.x.max(0.0);
            } else if p.x > self.tank_m.x {
                p.x = high.x;
                v.x = v.x.min(0.0);
            }
            if p.y < 0.0 {
                p.y = low.y;
                v.y = v.y.max(0.0);
            } else if p.y > self.tank_m.y {
                p.y = high.y;
                v.y = v.y.min(0.0);
            }
        }
        (p, v, !inside)
    }

    /// Whether `p` is inside the tank (walls included).
    pub fn contains(&self, p: Vec2) -> bool {
        !self.walls || p.x >= 0.0 && p.y >= 0.0 && p.x <= self.tank_m.x && p.y <= self.tank_m.y
    }

    /// How many boundary particles there are in a frame like [`Boundary::tank`]'s.
    pub fn count(tank_m: Vec2, spacing_m: f32, layers: usize) -> usize {
        let n = |length: f32| along_wall(length, spacing_m).0;
        2 * layers * (n(tank_m.x) + 2 * layers) + 2 * layers * n(tank_m.y)
    }
}

#[cfg(test)]
mod test {
    use super::*;
    use proptest::prelude::*;

    fn tank() -> Boundary {
        let tank_m = Vec2::new(1.0, 0.5);
        let grid = Grid::new(Vec2::splat(-0.1), tank_m + 0.1, 0.05);
        Boundary::tank(tank_m, 0.02, 3, grid)
    }

    proptest! {
        /// From inside the tank, a step past a wall ends strictly inside under `hold` (the
        /// coordinate across that wall is the one before the step), on the surface under
        /// `surface`, and neither keeps a velocity into the wall.
        #[test]
        fn the_guard_holds_a_particle_inside_and_stops_it_at_the_wall(
            bx in 1e-6f32..0.999_999, by in 1e-6f32..0.499_999,
            dx in -2.0f32..2.0, dy in -2.0f32..2.0,
            vx in -5.0f32..5.0, vy in -5.0f32..5.0,
        ) {
            let walls = tank();
            let before = Vec2::new(bx, by);
            let after = before + Vec2::new(dx, dy);
            let v = Vec2::new(vx, vy);
            let crossed = !walls.contains(after);
            for model in [WallContact::Hold, WallContact::Surface] {
                let (p, w, contact) = walls.contact(model, before, after, v);
                prop_assert_eq!(contact, crossed);
                prop_assert!(walls.contains(p));
                for axis in 0..2 {
                    let (low, high) = (0.0, walls.tank_m[axis]);
                    if after[axis] < low || after[axis] > high {
                        let into_wall = if after[axis] < low { -w[axis] } else { w[axis] };
                        prop_assert!(into_wall <= 0.0);
                        match model {
                            WallContact::Hold => prop_assert_eq!(p[axis], before[axis]),
                            WallContact::Surface => {
                                prop_assert!(p[axis] == low || p[axis] == high)
                            }
                        }
                    } else {
                        prop_assert_eq!((p[axis], w[axis]), (after[axis], v[axis]));
                    }
                }
                if model == WallContact::Hold {
                    prop_assert!(p.cmpgt(Vec2::ZERO).all() && p.cmplt(walls.tank_m).all());
                }
            }
        }
    }
}
