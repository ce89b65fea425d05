//! Options that would change nothing for the run they are given to are refused, not taken in
//! silence: one rule for every command, so that a new option only names when it applies.

use super::CliError;

/// One option as given on the command line, and whether the run it was given to uses it.
pub struct Use {
    /// The option as the user wrote it (`--density-tolerance`).
    pub option: &'static str,
    pub given: bool,
    pub applies: bool,
    /// Where it applies, as the refusal says (`DFSPH (--solver dfsph)`).
    pub applies_to: &'static str,
    /// What to use instead, if anything.
    pub instead: &'static str,
}

impl Use {
    pub fn new(option: &'static str, given: bool, applies: bool, applies_to: &'static str) -> Self {
        Self {
            option,
            given,
            applies,
            applies_to,
            instead: "",
        }
    }

    pub fn instead(self, instead: &'static str) -> Self {
        Self { instead, ..self }
    }
}

/// The first option given that would change nothing, as a one-line refusal: it applies to
/// where it applies, not to `here` (the backend, the solver, the run).
pub fn refuse(options: &[Use], here: &str) -> Result<(), CliError> {
    match options.iter().find(|u| u.given && !u.applies) {
        None => Ok(()),
        Some(u) => Err(CliError::Invalid(format!(
            "{} applies to {}, not to {here}, where it would change nothing: {}",
            u.option,
            u.applies_to,
            if u.instead.is_empty() {
                "leave it out"
            } else {
                u.instead
            }
        ))),
    }
}
