//! Which files an invocation reads and writes, so that two of them naming the same file are
//! refused before anything is opened.
//!
//! Every input and output *claims* names in a folder: a file (`--save-state`, `run.json` of
//! `--out`), a folder (`--frames`), or a pattern of files (`frame_*.png` in the frames folder).
//! Paths are compared canonically: absolute, with `..` and symbolic links resolved as far as the
//! path exists.

use std::path::{Component, Path, PathBuf};

/// What a claim takes of its folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Name {
    File(String),
    /// A folder: it may hold other outputs, but no file may take its name.
    Folder(String),
    /// Every name `prefix*suffix`.
    Pattern {
        prefix: &'static str,
        suffix: &'static str,
    },
}

/// One input's or output's claim on a canonical folder.
#[derive(Clone, Debug)]
pub struct Claim {
    pub folder: PathBuf,
    pub name: Name,
    /// The option it comes from, for the message (`--save-state`, `the series of --out`).
    pub role: String,
    /// The path as the user gave it.
    pub path: PathBuf,
    /// Inputs never collide with each other, only with outputs' files and folders: a pattern
    /// an output writes may take in an input (a resume continues from a checkpoint in the
    /// folder whose checkpoints it goes on writing), since inputs are read whole first.
    pub input: bool,
}

/// Two claims on one file.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error(
    "{first} ({first_path}) and {second} ({second_path}) name the same file; give them different paths"
)]
pub struct Collision {
    pub first: String,
    pub first_path: String,
    pub second: String,
    pub second_path: String,
}

/// `path` made absolute (against the current folder) with `.` and `..` taken out and the
/// longest existing prefix canonicalised (so symbolic links are followed where they exist).
pub fn canonical(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    let mut components = absolute.components().peekable();
    let mut existing = PathBuf::new();
    while let Some(next) = components.peek().map(|c| existing.join(c)) {
        if !next.exists() {
            break;
        }
        existing = next;
        components.next();
    }
    // What does not exist cannot be a link: the rest is resolved by its text.
    let mut out = existing.canonicalize().unwrap_or(existing);
    for c in components {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    out
}

impl Claim {
    fn split(path: &Path) -> (PathBuf, String) {
        let path = canonical(path);
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let folder = path.parent().map(Path::to_path_buf).unwrap_or(path.clone());
        (folder, name)
    }

    /// An output file.
    pub fn file(role: impl Into<String>, path: &Path) -> Self {
        let (folder, name) = Self::split(path);
        Self {
            folder,
            name: Name::File(name),
            role: role.into(),
            path: path.to_owned(),
            input: false,
        }
    }

    /// A file this invocation reads.
    pub fn input(role: impl Into<String>, path: &Path) -> Self {
        Self {
            input: true,
            ..Self::file(role, path)
        }
    }

    /// An output folder.
    pub fn folder(role: impl Into<String>, path: &Path) -> Self {
        let (folder, name) = Self::split(path);
        Self {
            folder,
            name: Name::Folder(name),
            role: role.into(),
            path: path.to_owned(),
            input: false,
        }
    }

    /// The files `prefix*suffix` an output writes into the folder `dir`.
    pub fn pattern(
        role: impl Into<String>,
        dir: &Path,
        prefix: &'static str,
        suffix: &'static str,
    ) -> Self {
        Self {
            folder: canonical(dir),
            name: Name::Pattern { prefix, suffix },
            role: role.into(),
            path: dir.join(format!("{prefix}*{suffix}")),
            input: false,
        }
    }

    fn overlaps(&self, other: &Claim) -> bool {
        if self.folder != other.folder || (self.input && other.input) {
            return false;
        }
        use Name::*;
        match (&self.name, &other.name) {
            (Folder(_), Folder(_)) => false,
            (File(a) | Folder(a), File(b) | Folder(b)) => a == b,
            (File(_) | Folder(_), Pattern { .. }) | (Pattern { .. }, File(_) | Folder(_))
                if self.input || other.input =>
            {
                false
            }
            (File(a) | Folder(a), Pattern { prefix, suffix })
            | (Pattern { prefix, suffix }, File(a) | Folder(a)) => {
                matches_pattern(a, prefix, suffix)
            }
            (
                Pattern {
                    prefix: p1,
                    suffix: s1,
                },
                Pattern {
                    prefix: p2,
                    suffix: s2,
                },
            ) => {
                (p1.starts_with(p2) || p2.starts_with(p1)) && (s1.ends_with(s2) || s2.ends_with(s1))
            }
        }
    }
}

/// Whether the file name `name` is one of the names `prefix*suffix`.
pub fn matches_pattern(name: &str, prefix: &str, suffix: &str) -> bool {
    name.len() >= prefix.len() + suffix.len() && name.starts_with(prefix) && name.ends_with(suffix)
}

/// Refuses the first pair of claims on one file.
pub fn check(claims: &[Claim]) -> Result<(), Collision> {
    for (i, a) in claims.iter().enumerate() {
        if let Some(b) = claims[i + 1..].iter().find(|b| a.overlaps(b)) {
            return Err(Collision {
                first: a.role.clone(),
                first_path: a.path.display().to_string(),
                second: b.role.clone(),
                second_path: b.path.display().to_string(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn canonical_paths_resolve_dot_dot_and_links() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real");
        std::fs::create_dir(&real).unwrap();
        std::os::unix::fs::symlink(&real, dir.path().join("link")).unwrap();
        let a = canonical(&dir.path().join("link/new/../f.state"));
        let b = canonical(&real.join("f.state"));
        assert_eq!(a, b);
    }

    #[test]
    fn a_file_collides_with_a_file_a_folder_or_a_pattern_of_the_same_name() {
        let d = Path::new("/tmp/sph2d-claims");
        let file = |p: &str| Claim::file(p, &d.join(p));
        assert!(check(&[file("a"), file("a")]).is_err());
        assert!(check(&[file("a"), file("b")]).is_ok());
        assert!(check(&[file("a"), Claim::folder("dir", &d.join("a"))]).is_err());
        let frames = Claim::pattern("frames", d, "frame_", ".png");
        assert!(check(&[frames.clone(), file("frame_00000001.png")]).is_err());
        assert!(check(&[frames.clone(), file("frame.gif")]).is_ok());
        let vtk = Claim::pattern("vtk", d, "particles_", ".vtp");
        let csv = Claim::pattern("csv", d, "particles_", ".csv");
        assert!(check(&[vtk.clone(), csv]).is_ok(), "different suffixes");
        assert!(check(&[vtk.clone(), vtk]).is_err());
        assert!(
            check(&[
                Claim::folder("x", &d.join("o")),
                Claim::folder("y", &d.join("o"))
            ])
            .is_ok(),
            "two outputs may share a folder"
        );
        assert!(
            check(&[
                Claim::input("in", &d.join("a")),
                Claim::input("in2", &d.join("a"))
            ])
            .is_ok()
        );
    }
}
