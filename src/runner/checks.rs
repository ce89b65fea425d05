//! What no run writes: the values a checkpoint's particles are refused for, checked when a run
//! writes a checkpoint and when a resume reads one.

use crate::particle::Particle;
use crate::scenario::Setup;

/// The fastest a particle read from a file may move: ten times the speed of a free fall from
/// the top of the tank, which water released at rest in the tank cannot reach (its kinetic
/// energy comes from its fall).
const SPEED_FACTOR: f32 = 10.0;

/// Why a particle read from `path` is refused: a value no run writes.
pub(super) fn check_particles(particles: &[Particle], setup: &Setup) -> Result<(), (u32, String)> {
    let tank = setup.geometry.tank_m;
    let g = setup.world.gravity_m_s2.length();
    let max_speed = SPEED_FACTOR * (2.0 * g * tank.y).sqrt();
    // A tank on each side: where no particle that left the tank can have got to.
    let (low, high) = (-tank, 2.0 * tank);
    // Twice the rest density, and the equation of state's pressure there (127 B): far past
    // the 10% compression a run reports as unphysical, for either solver's pressures.
    let rho0 = setup.world.rest_density_kg_m3();
    let max_density = 2.0 * rho0;
    let max_pressure = setup.world.eos.pressure_pa(max_density);
    for p in particles {
        let finite = p.values().iter().all(|v| v.is_finite());
        let why = if !finite {
            Some("a value that is not a finite number".to_string())
        } else if p.density_kg_m3 <= 0.0 {
            Some(format!("density {} kg/m³, not positive", p.density_kg_m3))
        } else if p.density_kg_m3 > max_density {
            Some(format!(
                "density {:.4e} kg/m³, more than twice the rest density",
                p.density_kg_m3
            ))
        } else if p.divergence_pressure_pa < 0.0 {
            Some(format!(
                "divergence pressure {} Pa, negative",
                p.divergence_pressure_pa
            ))
        } else if p.pressure_pa < 0.0 {
            Some(format!("pressure {} Pa, negative", p.pressure_pa))
        } else if let Some((what, pa)) = [
            ("pressure", p.pressure_pa),
            ("divergence pressure", p.divergence_pressure_pa),
        ]
        .into_iter()
        .find(|&(_, pa)| pa > max_pressure)
        {
            Some(format!(
                "{what} {pa:.4e} Pa, more than the equation of state gives at twice the rest density ({max_pressure:.4e} Pa)"
            ))
        } else if p.position_m.cmplt(low).any() || p.position_m.cmpgt(high).any() {
            Some(format!("position {} m, far outside the tank", p.position_m))
        } else if p.velocity_m_s.as_dvec2().length() > max_speed as f64 {
            Some(format!(
                "speed {:.3e} m/s, more than {SPEED_FACTOR} times a free fall from the top of the tank ({max_speed:.3} m/s)",
                p.velocity_m_s.as_dvec2().length()
            ))
        } else {
            None
        };
        if let Some(why) = why {
            return Err((p.id, why));
        }
    }
    Ok(())
}
