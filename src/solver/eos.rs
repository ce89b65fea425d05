/// The Tait equation of state of weakly compressible SPH: Monaghan 1994, "Simulating free surface
/// flows with SPH", J. Comput. Phys. 110, §3, after Batchelor 1967:
/// `p = B ((ρ/ρ0)^γ − 1)` with `γ = 7` and `B = ρ0 c0² / γ`.
///
/// With `c0` ten times the fastest expected flow, density varies by about 1%
/// (Monaghan 1994 §3: the relative variation goes as `(v/c0)²`).
///
/// Negative pressures are clamped to zero. Summation density is deficient at a free surface
/// (the kernel is cut off there), which would otherwise make surface particles attract
/// (tensile instability); the clamp is the usual remedy in WCSPH for free-surface flows
/// (Becker & Teschner 2007, "Weakly compressible SPH for free surface flows", §3;
/// Ihmsen et al. 2014, "SPH fluids in computer graphics", §3.1).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tait {
    pub rest_density_kg_m3: f32,
    pub sound_speed_m_s: f32,
    /// `B = ρ0 c0² / 7`.
    pub stiffness_pa: f32,
}

impl Tait {
    pub fn new(rest_density_kg_m3: f32, sound_speed_m_s: f32) -> Self {
        Self {
            rest_density_kg_m3,
            sound_speed_m_s,
            stiffness_pa: rest_density_kg_m3 * sound_speed_m_s * sound_speed_m_s / 7.0,
        }
    }

    /// Pressure in Pa for a density in kg/m³.
    #[inline(always)]
    pub fn pressure_pa(&self, density_kg_m3: f32) -> f32 {
        let ratio = density_kg_m3 / self.rest_density_kg_m3;
        (self.stiffness_pa * (ratio.powi(7) - 1.0)).max(0.0)
    }

    /// The density in kg/m³ of a pressure in Pa, the equation's inverse
    /// `ρ = ρ0 (p/B + 1)^(1/γ)` (at or below zero pressure, ρ0).
    #[inline(always)]
    pub fn density_kg_m3(&self, pressure_pa: f32) -> f32 {
        self.rest_density_kg_m3 * (pressure_pa.max(0.0) / self.stiffness_pa + 1.0).powf(1.0 / 7.0)
    }
}

#[cfg(test)]
mod test {
    use super::Tait;

    #[test]
    fn rest_density_has_zero_pressure_and_compression_follows_the_sound_speed() {
        let eos = Tait::new(1000.0, 20.0);
        assert_eq!(eos.pressure_pa(1000.0), 0.0);
        assert_eq!(eos.pressure_pa(990.0), 0.0, "tension is clamped");
        // dp/dρ at ρ0 is c0²: a small compression gives p ≈ c0² Δρ.
        let p = eos.pressure_pa(1000.1);
        assert!((p / (400.0 * 0.1) - 1.0).abs() < 1e-2, "{p}");
    }

    #[test]
    fn the_density_of_a_pressure_inverts_the_equation() {
        let eos = Tait::new(1000.0, 20.0);
        assert_eq!(eos.density_kg_m3(0.0), 1000.0);
        assert_eq!(
            eos.density_kg_m3(-5.0),
            1000.0,
            "tension is the rest density"
        );
        for rho in [1000.5f32, 1010.0, 1100.0] {
            let back = eos.density_kg_m3(eos.pressure_pa(rho));
            assert!((back / rho - 1.0).abs() < 1e-5, "{rho} -> {back}");
        }
    }
}
