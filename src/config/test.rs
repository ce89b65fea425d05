use super::*;
use proptest::prelude::*;

#[test]
fn the_template_parses_and_sets_what_it_says() {
    for kind in ScenarioKind::ALL {
        let s = parse(&template(kind), "t.toml").unwrap();
        assert_eq!(s.scenario, Some(kind));
        assert_eq!(s.particles, Some(10000));
        // Every physics key is set by the file but DFSPH's own settings, which it leaves
        // commented out (under its kind, wcsph, they would do nothing), and the two that follow
        // another key: the support its kernel's, α its viscosity model's.
        let others = Physics {
            solver: kind.physics().solver,
            ..Physics::default()
        };
        assert_eq!(s.physics.apply(others), kind.physics());
        assert_eq!(
            (s.physics.support_factor, s.physics.viscosity_alpha),
            (None, None)
        );
        assert_eq!(
            s.physics.solver.kind,
            Some(crate::solver::SolverKind::Wcsph)
        );
        assert_eq!(s.physics.solver.density_warm_start, None);
        assert_eq!(s.geometry(kind.geometry()).unwrap(), kind.geometry());
    }
}

#[test]
fn a_template_whose_kernel_or_viscosity_is_changed_takes_that_ones_support_and_alpha() {
    // A user edits one line of the template: the spline with Wendland's support blew up
    // DFSPH's dam break (KernelKind::default_support_factor), so the file must not pin it.
    let text = template(ScenarioKind::DamBreak)
        .replace("kernel = \"wendland-c2\"", "kernel = \"cubic-spline\"")
        .replace("viscosity = \"artificial\"", "viscosity = \"laplacian\"");
    let physics = parse(&text, "t.toml")
        .unwrap()
        .physics
        .apply(ScenarioKind::DamBreak.physics());
    assert_eq!(physics.kernel, crate::kernel::KernelKind::CubicSpline);
    assert_eq!(
        physics.support_factor,
        crate::kernel::KernelKind::CubicSpline.default_support_factor()
    );
    assert_eq!(
        physics.viscosity,
        crate::solver::viscosity::ViscosityModel::Laplacian
    );
    assert_eq!(
        physics.viscosity_alpha,
        crate::solver::viscosity::ViscosityModel::Laplacian.default_alpha()
    );
}

#[test]
fn sensors_from_a_config_replace_the_presets_and_one_off_its_wall_names_its_line() {
    // Checked against the scenario the run picks: 0.5 m up the wall fits lobovsky's 0.6 m tank,
    // not the dam break's 0.438 m.
    let high = "[[sensors]]\nname = \"H\"\nwall = \"right\"\nat_m = 0.5\nface_m = 0.01\n";
    let s = parse(high, "h.toml").unwrap();
    assert!(s.geometry(ScenarioKind::Lobovsky.geometry()).is_ok());
    assert!(s.geometry(ScenarioKind::DamBreak.geometry()).is_err());
    let one = "[[sensors]]\nname = \"P\"\nwall = \"floor\"\nat_m = 0.3\nface_m = 0.01\n";
    let s = parse(one, "s.toml").unwrap();
    let g = s.geometry(ScenarioKind::Lobovsky.geometry()).unwrap();
    assert_eq!(g.sensors.len(), 1);
    assert_eq!(
        (g.sensors[0].name.as_str(), g.sensors[0].wall),
        ("P", crate::sensor::Wall::Floor)
    );
    let none = parse("sensors = []\n", "s.toml").unwrap();
    assert!(
        none.geometry(ScenarioKind::Lobovsky.geometry())
            .unwrap()
            .sensors
            .is_empty()
    );
    // 0.7 m up a 0.6 m wall, on the second table's line.
    let off = "[[sensors]]\nname = \"A\"\nwall = \"right\"\nat_m = 0.1\nface_m = 0.01\n\n[[sensors]]\nname = \"B\"\nwall = \"right\"\nat_m = 0.7\nface_m = 0.01\n";
    let e = parse(off, "s.toml")
        .unwrap()
        .geometry(ScenarioKind::Lobovsky.geometry());
    let e = e.unwrap_err();
    assert!(
        e.to_string().starts_with("s.toml:1: sensors: sensor \"B\""),
        "{e}"
    );
}

#[test]
fn errors_name_the_file_line_key_and_range() {
    let cases = [
        (
            "[physics]\nrest_density_kg_m3 = -5.0\n",
            2,
            "physics.rest_density_kg_m3",
        ),
        ("[physics]\n\ncfl_factor = 1.5\n", 3, "allowed: (0, 1]"),
        (
            "[solver]\ndensity_warm_start = 1.5\n",
            2,
            "solver.density_warm_start",
        ),
        ("[scenario]\nparticles = 0\n", 2, "scenario.particles"),
        ("[scenario]\nname = \"tsunami\"\n", 2, "tsunami"),
        ("[scenario]\nparticels = 10\n", 2, "particels"),
        ("[physics]\ngravity_m_s2 = \"down\"\n", 2, "string"),
        (
            "[geometry]\nblocks = [ { min_m = [0.0, 0.0], max_m = [9.0, 0.1] } ]\n",
            2,
            "inside the tank",
        ),
        ("[backend]\nworkers = 5000\n", 2, "backend.workers"),
        (
            "[output]\n\nsave_state = \"\"\n",
            3,
            "output.save_state is empty",
        ),
        ("[output]\ntrace = \"\"\n", 2, "output.trace is empty"),
        ("[output]\ngif = \"\"\n", 2, "output.gif is empty"),
        (
            "[physics]\ngravity_m_s2 = 9\ngravity_m_s2 = 8\n",
            3,
            "gravity_m_s2: duplicate key",
        ),
    ];
    for (text, line, needle) in cases {
        // A geometry that names no scenario is checked against the one the run picks.
        let e = parse(text, "my.toml")
            .and_then(|s| s.geometry(ScenarioKind::DamBreak.geometry()))
            .unwrap_err();
        assert_eq!(
            (e.file.as_str(), e.line),
            ("my.toml", line),
            "{text:?}: {e}"
        );
        assert!(e.to_string().contains(needle), "{text:?}: {e}");
    }
}

#[test]
fn an_empty_file_changes_nothing() {
    let s = parse("", "empty.toml").unwrap();
    assert!(s.scenario.is_none() && s.particles.is_none() && s.backend.is_none());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Random text never panics the loader.
    #[test]
    fn random_text_never_panics(text in "\\PC{0,200}") {
        let _ = parse(&text, "fuzz.toml");
    }

    /// Nor does a valid config with bytes cut, swapped or inserted.
    #[test]
    fn a_mangled_config_never_panics(
        cut in 0usize..3000, len in 0usize..40, insert in "[\\[\\]=\"{}.,0-9a-z\\n -]{0,12}",
    ) {
        let good = template(ScenarioKind::DamBreak);
        let start = cut.min(good.len());
        let end = (start + len).min(good.len());
        if good.is_char_boundary(start) && good.is_char_boundary(end) {
            let text = format!("{}{}{}", &good[..start], insert, &good[end..]);
            let _ = parse(&text, "fuzz.toml");
        }
    }
}

#[test]
fn a_wrong_type_names_its_key() {
    let e = parse("[physics]\ngravity_m_s2 = \"9.81\"\n", "g.toml").unwrap_err();
    assert_eq!(e.line, 2, "{e}");
    assert!(
        e.what.starts_with("physics.gravity_m_s2: invalid type"),
        "{e}"
    );
    let e = parse("\n[backend]\nworkers = 1.5\n", "w.toml").unwrap_err();
    assert!(e.what.starts_with("backend.workers: "), "{e}");
}

#[test]
fn two_ways_of_saying_one_thing_are_refused_as_on_the_command_line() {
    let e = parse("[scenario]\nparticles = 100\nspacing_m = 0.01\n", "r.toml").unwrap_err();
    assert_eq!(e.line, 3, "{e}");
    assert!(
        e.what.contains("scenario.particles and scenario.spacing_m"),
        "{e}"
    );
    let e = parse("[scenario]\nsteps = 10\n\nuntil_s = 1.0\n", "t.toml").unwrap_err();
    assert_eq!(e.line, 4, "{e}");
    assert!(
        e.what.contains("scenario.until_s and scenario.steps"),
        "{e}"
    );
}

#[test]
fn a_block_corner_is_two_numbers() {
    for (corner, needle) in [
        ("[0.0, 0.0, 0.1]", "got 3"),
        ("[0.0]", "got 1"),
        ("\"0, 0\"", "invalid type: string"),
    ] {
        let text =
            format!("[geometry]\nblocks = [\n  {{ min_m = {corner}, max_m = [0.1, 0.1] }},\n]\n");
        let e = parse(&text, "b.toml").unwrap_err();
        assert_eq!(e.line, 3, "{corner}: {e}");
        assert!(
            e.what.contains("min_m") && e.what.contains(needle),
            "{corner}: {e}"
        );
    }
}

#[test]
fn a_preset_block_that_no_longer_fits_a_resized_tank_is_refused_with_its_line() {
    // The dam break's column is 0.292 m high: a tank 0.2 m high cannot hold it, whether the
    // file names the scenario or the command line does.
    let named = "[scenario]\nname = \"dam-break\"\n[geometry]\ntank_height_m = 0.2\n";
    assert_eq!(parse(named, "tank.toml").unwrap_err().line, 4);
    let e = parse("[geometry]\n\ntank_height_m = 0.2\n", "tank.toml")
        .unwrap()
        .geometry(ScenarioKind::DamBreak.geometry())
        .unwrap_err();
    assert_eq!((e.file.as_str(), e.line), ("tank.toml", 3), "{e}");
    assert!(
        e.what.contains("geometry.tank_height_m") && e.what.contains("inside the tank"),
        "{e}"
    );
}

#[test]
fn a_value_is_checked_as_the_f32_the_solver_holds() {
    let e = parse("[scenario]\ndt_s = 1e-300\n", "dt.toml").unwrap_err();
    assert_eq!(e.line, 2, "{e}");
    assert!(
        e.what.contains("scenario.dt_s") && e.what.contains("32-bit"),
        "{e}"
    );
    let e = parse("[geometry]\ntank_width_m = 1e-50\n", "w.toml").unwrap_err();
    assert!(e.what.contains("geometry.tank_width_m"), "{e}");
}

#[test]
fn output_paths_keep_their_lines() {
    let s = parse(
        "[output]\nout = \"o\"\n\nsave_state = \"f.state\"\n",
        "o.toml",
    )
    .unwrap();
    let state = s.output.save_state.unwrap();
    assert_eq!((state.key, state.line), ("output.save_state", 4));
    assert_eq!(s.output.out.unwrap().line, 2);
}

#[test]
fn the_template_lists_every_backend_and_solver() {
    use clap::ValueEnum;
    let text = template(ScenarioKind::DamBreak);
    let kind_in = |section: &str| {
        text.lines()
            .skip_while(|l| *l != section)
            .find(|l| l.starts_with("kind = "))
            .unwrap()
            .to_string()
    };
    let line = kind_in("[backend]");
    for kind in BackendKind::value_variants() {
        assert!(
            line.contains(kind.name()),
            "{} missing from {line:?}",
            kind.name()
        );
    }
    let line = kind_in("[solver]");
    for kind in crate::solver::SolverKind::ALL {
        assert!(line.contains(kind.name()), "{kind} missing from {line:?}");
    }
}

/// The setup error of `text`'s geometry on the dam break at `spacing_m`.
fn refused_geometry(text: &str, spacing_m: f32) -> crate::scenario::SetupError {
    let s = parse(text, "blocks.toml").unwrap();
    let geometry = s.geometry(ScenarioKind::DamBreak.geometry()).unwrap();
    let built = crate::scenario::build_with(
        ScenarioKind::DamBreak,
        geometry,
        crate::scenario::Resolution::Spacing(spacing_m),
        Physics::default(),
    );
    match built {
        Err(e) => e,
        Ok(_) => panic!("{text} was built at a spacing of {spacing_m} m"),
    }
}

#[test]
fn a_block_too_small_for_one_particle_is_refused() {
    let text = "[geometry]\nblocks = [ { min_m = [0.0, 0.0], max_m = [0.0005, 0.1] } ]\n";
    let e = refused_geometry(text, 0.005);
    assert!(e.to_string().contains("no fluid particle fits"), "{e}");
}

/// A film thinner than half the spacing beside a column held no particle, silently: the run
/// started without the water the file gave.
#[test]
fn a_block_that_would_hold_no_particle_beside_others_is_refused_by_its_number() {
    let text = "[geometry]\nblocks = [ { min_m = [0.0, 0.0], max_m = [0.146, 0.292] }, { min_m = [0.2, 0.0], max_m = [0.5, 0.001] } ]\n";
    let e = refused_geometry(text, 0.005);
    assert!(e.to_string().contains("fits block 2"), "{e}");
}
