/// The adaptive time step of weakly compressible SPH, with `h` the smoothing length
/// (half the kernel support):
/// - CFL: `dt ≤ C_cfl h / (c0 + |v|max)` (Monaghan 1992 §10; Morris, Fox & Zhu 1997,
///   J. Comput. Phys. 136, §2.4),
/// - force: `dt ≤ C_f √(h / |a|max)` (Monaghan 1992 §10; Morris et al. 1997 §2.4),
/// - viscous: `dt ≤ C_ν h² / ν` (Morris et al. 1997 §2.4),
///
/// with `C_cfl = C_f = 0.25` and `C_ν = 0.125` by default.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TimeStepRule {
    pub smoothing_length_m: f32,
    pub sound_speed_m_s: f32,
    pub kinematic_viscosity_m2_s: f32,
    pub cfl_factor: f32,
    pub force_factor: f32,
    pub viscous_factor: f32,
}

impl TimeStepRule {
    /// The step for a largest speed `v_max` and a largest acceleration `a_max`.
    pub fn dt_for(&self, v_max_m_s: f32, a_max_m_s2: f32) -> f32 {
        let h = self.smoothing_length_m;
        let cfl = self.cfl_factor * h / (self.sound_speed_m_s + v_max_m_s);
        cfl.min(self.force_and_viscous_limit(a_max_m_s2))
    }

    /// The step of an incompressible solver, which has no sound speed to resolve: CFL on the
    /// spacing, `dt ≤ λ Δx / |v|max` (Bender & Koschier 2017 §5; SPlisHSPlasH's CFL with its
    /// factor on the particle diameter), with the force and viscous limits, at most `max_s`.
    /// No floor: one would break the CFL condition on a fast particle, moving it further than
    /// the solve's neighbourhood in one step.
    pub fn incompressible_dt_for(
        &self,
        spacing_m: f32,
        cfl_factor: f32,
        max_s: f32,
        v_max_m_s: f32,
        a_max_m_s2: f32,
    ) -> f32 {
        let cfl = if v_max_m_s > 0.0 {
            cfl_factor * spacing_m / v_max_m_s
        } else {
            f32::INFINITY
        };
        cfl.min(self.force_and_viscous_limit(a_max_m_s2)).min(max_s)
    }

    fn force_and_viscous_limit(&self, a_max_m_s2: f32) -> f32 {
        let h = self.smoothing_length_m;
        let force = if a_max_m_s2 > 0.0 {
            self.force_factor * (h / a_max_m_s2).sqrt()
        } else {
            f32::INFINITY
        };
        let viscous = if self.kinematic_viscosity_m2_s > 0.0 {
            self.viscous_factor * h * h / self.kinematic_viscosity_m2_s
        } else {
            f32::INFINITY
        };
        force.min(viscous)
    }
}

/// How DFSPH bounds its step beside the CFL, force and viscous limits (`--step-control`,
/// `[solver] step_control`).
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum StepControl {
    /// Those limits only, at most 5 ms: the runs before the option.
    #[default]
    Cfl,
    /// Those limits and a bound the density solve's iterations steer, SPlisHSPlasH's "CFL -
    /// iterations" (`Simulation::updateTimeStepSize`, its `cflMethod` 2): the last step times
    /// 0.9 after a density solve of more than 10 iterations, times 1.1 after one of fewer than
    /// 5. A solve converges on the compression one step adds (Bender & Koschier 2017 §4.2), so
    /// its iterations, not the flow's speed alone, say how long a step it can take: without the
    /// bound a column released from rest takes 5 ms steps its solves cannot meet.
    Iterations,
}

impl StepControl {
    /// Density solves of more iterations than this shorten the next step.
    pub const MANY_ITERATIONS: u32 = 10;
    /// Density solves of fewer iterations than this lengthen it.
    pub const FEW_ITERATIONS: u32 = 5;

    /// The bound on a run's first step: none for [`StepControl::Cfl`]; for
    /// [`StepControl::Iterations`], the step in which free fall moves a particle by the density
    /// solve's tolerance of a spacing, `√(η Δx / |g|)`, so that the solve meets the first
    /// compression at once and the bound grows from there (none without gravity).
    pub fn first_bound_s(self, tolerance: f32, spacing_m: f32, gravity_m_s2: f32) -> f32 {
        match self {
            StepControl::Cfl => f32::INFINITY,
            StepControl::Iterations if gravity_m_s2 > 0.0 => {
                (tolerance * spacing_m / gravity_m_s2).sqrt()
            }
            StepControl::Iterations => f32::INFINITY,
        }
    }

    /// The bound on the step after one of `dt_s` whose density solve took `iterations`.
    pub fn next_bound_s(self, dt_s: f32, iterations: u32) -> f32 {
        match self {
            StepControl::Cfl => f32::INFINITY,
            StepControl::Iterations if iterations > Self::MANY_ITERATIONS => 0.9 * dt_s,
            StepControl::Iterations if iterations < Self::FEW_ITERATIONS => 1.1 * dt_s,
            StepControl::Iterations => dt_s,
        }
    }
}

#[cfg(test)]
mod test {
    use super::{StepControl, TimeStepRule};

    /// h = 1 cm, c0 = 10 m/s, water's viscosity, the default factors.
    fn rule() -> TimeStepRule {
        TimeStepRule {
            smoothing_length_m: 0.01,
            sound_speed_m_s: 10.0,
            kinematic_viscosity_m2_s: 1e-6,
            cfl_factor: 0.25,
            force_factor: 0.25,
            viscous_factor: 0.125,
        }
    }

    #[test]
    fn the_tightest_condition_wins() {
        let rule = rule();
        assert_eq!(rule.dt_for(0.0, 0.0), 0.25 * 0.01 / 10.0);
        assert_eq!(rule.dt_for(10.0, 0.0), 0.25 * 0.01 / 20.0);
        // A huge acceleration makes the force condition the limit.
        let dt = rule.dt_for(0.0, 1e6);
        assert!((dt - 0.25 * (0.01f32 / 1e6).sqrt()).abs() < 1e-9);
        let viscous = TimeStepRule {
            kinematic_viscosity_m2_s: 1.0,
            ..rule
        };
        assert_eq!(viscous.dt_for(0.0, 0.0), 0.125 * 0.01 * 0.01);
    }

    #[test]
    fn the_incompressible_step_keeps_the_cfl_condition_however_fast_the_flow() {
        let rule = rule();
        let (spacing, lambda, max) = (0.004f32, 0.4, 5e-3);
        // At rest, the longest step; at 100 m/s, 16 µs: no floor overrides the CFL step (a
        // floor of 0.1 ms let a particle this fast cross 2.5 spacings a step).
        assert_eq!(
            rule.incompressible_dt_for(spacing, lambda, max, 0.0, 0.0),
            max
        );
        let dt = rule.incompressible_dt_for(spacing, lambda, max, 100.0, 0.0);
        assert_eq!(dt, lambda * spacing / 100.0);
        assert!(dt * 100.0 <= lambda * spacing);
    }

    #[test]
    fn the_iteration_bound_follows_the_density_solve_and_starts_from_the_tolerance() {
        let c = StepControl::Iterations;
        // η = 0.05% of a 3 mm spacing under 9.81 m/s²: 0.39 ms.
        let first = c.first_bound_s(5e-4, 3e-3, 9.81);
        assert!((first - 3.91e-4).abs() < 1e-6, "{first}");
        assert_eq!(c.next_bound_s(1e-3, 2), 1.1 * 1e-3);
        assert_eq!(c.next_bound_s(1e-3, 5), 1e-3);
        assert_eq!(c.next_bound_s(1e-3, 10), 1e-3);
        assert_eq!(c.next_bound_s(1e-3, 11), 0.9 * 1e-3);
        assert_eq!(c.first_bound_s(5e-4, 3e-3, 0.0), f32::INFINITY);
        // The runs before the option are bounded by the CFL step alone.
        assert_eq!(
            StepControl::Cfl.first_bound_s(5e-4, 3e-3, 9.81),
            f32::INFINITY
        );
        assert_eq!(StepControl::Cfl.next_bound_s(1e-3, 100), f32::INFINITY);
    }
}
