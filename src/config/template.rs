//! The commented config file `sph2d config --scenario NAME` prints: every key with the preset's
//! value, its range and what it does.

use crate::scenario::ScenarioKind;

/// A complete, commented config for `kind`, to start from (`sph2d config --scenario NAME`).
/// One text with the preset's values in it, so one function as long as the file it prints.
pub fn template(kind: ScenarioKind) -> String {
    let g = kind.geometry();
    let p = kind.physics();
    let blocks: Vec<String> = g
        .blocks
        .iter()
        .map(|b| {
            format!(
                "  {{ min_m = [{}, {}], max_m = [{}, {}] }},",
                b.min_m.x, b.min_m.y, b.max_m.x, b.max_m.y
            )
        })
        .collect();
    format!(
        r#"# sph2d run configuration ({name}). Every key is optional: a missing key keeps the
# preset's value, and options on the command line override this file.

[scenario]
name = "{name}"            # dam-break | hydrostatic | drop | lobovsky
particles = 10000          # approximate fluid particle count, >= 1
# spacing_m = 0.002        # or the particle spacing in metres, > 0 (instead of particles)
until_s = {until}              # simulated time in s, > 0
# steps = 1000             # or a number of steps (instead of until_s)
# dt_s = 1e-5              # a fixed time step in s, in (0, 1]; default: adaptive

[geometry]
tank_width_m = {tw}       # inner width, in (0, 1000]
tank_height_m = {th}      # inner height, in (0, 1000]
blocks = [                 # water at rest, each inside the tank; the spacing divides the first's
                           # shorter side, the sound speed follows a fall from the highest top
{blocks}
]

[physics]
rest_density_kg_m3 = {rho}   # rho0, in [1, 1e5]
gravity_m_s2 = {g}           # in [0.01, 1000]; the sound speed scales with its square root
sound_speed_factor = {c}      # c0 / expected flow speed, in [1, 1000]; >= 10 keeps density within 1%
viscosity = "{viscosity}"      # laplacian (nu = alpha h c0 / 8 on every pair) | artificial (Monaghan's, approaching fluid pairs; water's nu at no-slip walls)
# viscosity_alpha = {a}      # alpha, in [0, 10]; unset, the model's own: {alphas}
kernel = "{kernel}"          # muller (poly6 density, spiky gradient, viscosity Laplacian) | wendland-c2 | cubic-spline (one kernel for every operator)
# support_factor = {h}       # kernel support / spacing, in [1.5, 6]; unset, the kernel's own: {supports}
cfl_factor = {cfl}           # CFL number, in (0, 1]
walls = "{walls}"          # no-slip | free-slip | mirror: how the viscosity acts against the walls
wall_pressure = "{wall_pressure}"   # per-pair (each pair mirrors the fluid particle's pressure) | adami (a pass over the walls, Adami et al. 2012 eq. (27); wcsph)
wall_contact = "{wall_contact}"     # where a particle past a wall goes: hold (where it was across the wall) | surface (on the wall's surface: the seed's)
density_diffusion = "{diffusion}"     # wcsph: none (summation density) | molteni | fourtakas | antuono (continuity + diffusion)
diffusion_delta = {delta}        # the diffusion's delta, in [0, 0.3] (larger can blow up)

[solver]
kind = "wcsph"               # wcsph (weakly compressible) | dfsph (divergence-free, implicit; remove
                           # [physics]' wall_pressure and diffusion for its own)
# density_tolerance = 0.0005    # dfsph: mean predicted compression allowed, fraction of rho0, in (0, 0.1]
# density_max_error = 0.005     # dfsph: largest predicted compression allowed, in (0, 1], or "off" (the mean alone)
# divergence_tolerance = 0.001  # dfsph: dt * mean compression rate allowed, fraction of rho0, in (0, 1]
# cfl_factor = 0.4              # dfsph: dt = cfl_factor * spacing / max speed, in (0, 1]
# density_warm_start = {warm}     # dfsph: share of the last step's pressure the density solve starts from, in [0, 1]
# step_control = "iterations"  # dfsph: iterations (the step also steered by the density solve's iterations) | cfl (the CFL condition alone, at most 5 ms)

[backend]
kind = "channels-domains"  # seq | rayon | actix | actix-sync | channels | channels-domains | actix-domains | mpi
workers = 2                # in [1, 1024]
# batches = 2              # batches per phase, in [1, 65536]; default: one per worker
snapshot = "arc"           # arc | copy
# domains = 2              # domain actors of the domain backends; default: one per worker, at most one per column
# stall_after_s = 30       # the domain backends fail a run whose domain is silent this long, > 0

[output]
# out = "out"                    # run.json and series.csv
# save_state = "final.state"     # the exact final state
# trace = "trace.json"           # a Chrome trace
# frames = "frames"              # PNG frames ...
# every_s = 0.01                 # ... every this much simulated time, > 0
# color = "speed"                # speed | pressure | density
# gif = "run.gif"                # an animated GIF of the frames
# vtk = "vtk"                    # ParaView files, with a .pvd collection
# csv_particles = "particles"    # per-particle CSV files
# checkpoint_every_s = 0.1       # checkpoints into OUT/checkpoints, > 0
# sample_hz = 20000             # the rate of OUT/sensors_sampled.csv (sensors' readings at fixed times), > 0

# Pressure sensors: each reads the mean load on its face (the fluid's pressure forces on the
# wall particles behind it; a dry part as 0) every step into OUT/sensors.csv; at most 8
# (sensors = [] for none).
{sensors}"#,
        name = kind.name(),
        until = g.default_until_s,
        tw = g.tank_m.x,
        th = g.tank_m.y,
        blocks = blocks.join("\n"),
        rho = p.rest_density_kg_m3,
        g = p.gravity_m_s2,
        c = p.sound_speed_factor,
        a = p.viscosity_alpha,
        viscosity = p.viscosity.name(),
        wall_pressure = p.wall_pressure.name(),
        wall_contact = p.wall_contact.name(),
        h = p.support_factor,
        supports = crate::kernel::KernelKind::ALL
            .map(|k| format!("{k} {:.2}", k.default_support_factor()))
            .join(", "),
        alphas = <crate::solver::viscosity::ViscosityModel as clap::ValueEnum>::value_variants()
            .iter()
            .map(|m| format!("{m} {}", m.default_alpha()))
            .collect::<Vec<_>>()
            .join(", "),
        kernel = p.kernel.name(),
        cfl = p.cfl_factor,
        walls = p.walls.name(),
        diffusion = p.density_diffusion.name(),
        delta = p.diffusion_delta,
        warm = p.solver.density_warm_start,
        sensors = sensors_template(&g.sensors),
    )
}

/// The `[[sensors]]` tables of `sensors`, or one commented out as an example.
fn sensors_template(sensors: &[crate::sensor::SensorSpec]) -> String {
    let example = [crate::sensor::SensorSpec {
        name: "S1".into(),
        wall: crate::sensor::Wall::Right,
        at_m: 0.01,
        face_m: 0.005,
        probe_points: crate::sensor::DEFAULT_PROBE_POINTS,
    }];
    let (list, prefix) = match sensors {
        [] => (&example[..], "# "),
        some => (some, ""),
    };
    let mut text = String::new();
    for (i, s) in list.iter().enumerate() {
        let comment = |c: &str| {
            if i == 0 {
                format!("  # {c}")
            } else {
                String::new()
            }
        };
        text += &format!(
            "{prefix}[[sensors]]\n{prefix}name = \"{}\"{}\n{prefix}wall = \"{}\"{}\n{prefix}at_m = {}{}\n{prefix}face_m = {}{}\n{prefix}probe_points = {}{}\n",
            s.name,
            comment("letters, digits, _ or -"),
            s.wall.name(),
            comment("left | right | floor | roof"),
            s.at_m,
            comment(
                "the face's centre along the wall: up from the floor, or right from the left wall, in m"
            ),
            s.face_m,
            comment("the face's size along the wall, in m, > 0"),
            s.probe_points,
            comment(&format!(
                "the points of its probe across the face (0: none, at most {})",
                crate::sensor::MAX_PROBE_POINTS
            )),
        );
    }
    text
}
