//! One line for an error and its causes, each message once: the error's own, then each
//! `source()` in turn. Errors here keep their cause as their source and leave it out of their
//! own message, so a reporter that walks the chain does not print it twice.

use std::error::Error;

/// `error: cause: cause of the cause …`.
pub fn chain(error: &(dyn Error + 'static)) -> String {
    let mut line = error.to_string();
    let mut cause = error.source();
    while let Some(c) = cause {
        line.push_str(": ");
        line.push_str(&c.to_string());
        cause = c.source();
    }
    line
}

/// `1 file`, `2 files`: a count with its noun in the number it takes.
pub fn count(n: u64, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

#[cfg(test)]
mod test {
    #[test]
    fn a_count_takes_its_nouns_number() {
        assert_eq!(super::count(1, "file", "files"), "1 file");
        assert_eq!(super::count(0, "file", "files"), "0 files");
        assert_eq!(super::count(3, "time", "times"), "3 times");
    }

    #[derive(Debug, thiserror::Error)]
    #[error("cannot write out.csv")]
    struct Outer(#[source] std::io::Error);

    #[test]
    fn each_cause_is_said_once_after_the_error() {
        let e = Outer(std::io::Error::other("the disk is full"));
        assert_eq!(super::chain(&e), "cannot write out.csv: the disk is full");
    }
}
