use glam::Vec2;

/// One fluid particle: its state and the values the phases derive from it (SI units).
///
/// `Copy` and plain data, so a batch moves as one allocation and a snapshot copies with `memcpy`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Particle {
    pub position_m: Vec2,
    pub velocity_m_s: Vec2,
    /// The acceleration of the last force phase; the next time step is chosen from it.
    pub acceleration_m_s2: Vec2,
    pub density_kg_m3: f32,
    pub pressure_pa: f32,
    /// The divergence-free solver's pressure (DFSPH), kept as the next step's warm start; 0
    /// under weakly compressible SPH.
    pub divergence_pressure_pa: f32,
    /// Stable identity: the grid reorders particles every step, `id` does not change.
    pub id: u32,
}

impl Particle {
    /// The nine floating-point fields, in the order the state files store them: position x, y;
    /// velocity x, y; acceleration x, y; density; pressure; divergence pressure.
    pub fn values(&self) -> [f32; 9] {
        [
            self.position_m.x,
            self.position_m.y,
            self.velocity_m_s.x,
            self.velocity_m_s.y,
            self.acceleration_m_s2.x,
            self.acceleration_m_s2.y,
            self.density_kg_m3,
            self.pressure_pa,
            self.divergence_pressure_pa,
        ]
    }
}
