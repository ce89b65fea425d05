use super::*;
use proptest::prelude::*;

#[test]
fn the_template_parses_and_sets_what_it_says() {
    for kind in [
        ScenarioKind::DamBreak,
        ScenarioKind::Hydrostatic,
        ScenarioKind::Drop,
    ] {
        let s = parse(&template(kind), "t.toml").unwrap();
        assert_eq!(s.scenario, Some(kind));
        assert_eq!(s.particles, Some(10000));
        assert_eq!(s.physics.apply(Physics::default()), kind.physics());
        assert_eq!(s.geometry(kind.geometry()).unwrap(), kind.geometry());
    }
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
    ];
    for (text, line, needle) in cases {
        let e = parse(text, "my.toml").unwrap_err();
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
