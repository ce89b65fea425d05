//! The options whose value is one of a closed set (`--kernel`, `--backend`, a sensor's wall):
//! each value has one name, the same on the command line, in a config file, in run.json and in
//! a message, so that what a run writes reads back as what was given.

/// Defines `pub enum $name` with its values' names: clap's and serde's name of each value is
/// its string, which `name()` and `Display` give too. Attributes before the enum and before
/// each value pass through (a `#[derive(Default)]` with a `#[default]` value, doc comments).
macro_rules! choice {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $( $(#[$value_meta:meta])* $value:ident = $text:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(
            Clone,
            Copy,
            Debug,
            PartialEq,
            Eq,
            clap::ValueEnum,
            serde::Serialize,
            serde::Deserialize,
        )]
        pub enum $name {
            $( $(#[$value_meta])* #[serde(rename = $text)] #[value(name = $text)] $value ),+
        }

        impl $name {
            /// The value's name, as the command line, a config file and run.json spell it.
            pub fn name(self) -> &'static str {
                match self {
                    $( Self::$value => $text ),+
                }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}
pub(crate) use choice;

#[cfg(test)]
mod test {
    use clap::ValueEnum;

    /// Every choice's name is the one clap parses and serde writes and reads.
    fn names_agree<T: ValueEnum + serde::Serialize + serde::de::DeserializeOwned + PartialEq>(
        name: impl Fn(&T) -> &'static str,
    ) {
        for value in T::value_variants() {
            let text = name(value);
            assert!(
                T::from_str(text, false).ok().as_ref() == Some(value),
                "{text}"
            );
            let json = serde_json::to_string(value).unwrap();
            assert_eq!(json, format!("\"{text}\""));
            assert!(
                serde_json::from_str::<T>(&json).unwrap() == *value,
                "{text}"
            );
        }
    }

    #[test]
    fn every_choice_has_one_name_on_the_command_line_and_in_files() {
        names_agree(|v: &crate::kernel::KernelKind| v.name());
        names_agree(|v: &crate::solver::viscosity::ViscosityModel| v.name());
        names_agree(|v: &crate::solver::wall_pass::WallPressure| v.name());
        names_agree(|v: &crate::boundary::WallContact| v.name());
        names_agree(|v: &crate::solver::SolverKind| v.name());
        names_agree(|v: &crate::scenario::WallSlip| v.name());
        names_agree(|v: &crate::scenario::ScenarioKind| v.name());
        names_agree(|v: &crate::scenario::DensityDiffusion| v.name());
        names_agree(|v: &crate::backend::BackendKind| v.name());
        names_agree(|v: &crate::backend::SnapshotMode| v.name());
        names_agree(|v: &crate::sensor::Wall| v.name());
    }
}
