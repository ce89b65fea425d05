//! What the documents claim is backed: README's measured figures are found in `docs/bench/`,
//! every local file README or the guide links exists, and REPORT names only files, images and
//! tests that exist.

use std::path::{Path, PathBuf};

/// The numbers written in `text` (decimal point, optional thousands commas), as they read.
fn numbers(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    for c in text.chars().chain(std::iter::once(' ')) {
        if c.is_ascii_digit() || (!current.is_empty() && (c == '.' || c == ',')) {
            current.push(c);
        } else if !current.is_empty() {
            out.push(current.trim_end_matches(['.', ',']).replace(',', ""));
            current.clear();
        }
    }
    out
}

/// README's prose outside code blocks.
fn prose(text: &str) -> String {
    text.split("```").step_by(2).collect::<Vec<_>>().join(" ")
}

/// The measured figures of `paragraph`: numbers with decimals followed by seconds or a ratio
/// sign, not simulated times ("t = 0.25 s").
fn figures(paragraph: &str) -> Vec<String> {
    let words: Vec<&str> = paragraph.split_whitespace().collect();
    let decimal = |w: &str| {
        let w = w.trim_start_matches('(');
        (w.contains('.')
            && w.replace([',', '.'], "")
                .chars()
                .all(|c| c.is_ascii_digit()))
        .then(|| w.replace(',', ""))
    };
    let bare = |w: &str| {
        w.trim_end_matches(|c: char| ",;:.)".contains(c))
            .to_string()
    };
    let mut quoted = Vec::new();
    for (i, word) in words.iter().enumerate() {
        let after_equals = i > 0 && words[i - 1] == "=";
        let ratio = bare(word).strip_suffix('×').and_then(decimal);
        let seconds = words.get(i + 1).is_some_and(|next| bare(next) == "s");
        let figure = match (ratio, seconds) {
            (Some(r), _) => Some(r),
            (None, true) => decimal(word),
            _ => None,
        };
        if let (Some(figure), false) = (figure, after_equals) {
            quoted.push(figure);
        }
    }
    quoted
}

#[test]
fn every_timing_and_ratio_readme_quotes_is_in_the_bench_file_it_names() {
    assert!(quoted_figures_are_in_their_bench_files("README.md") >= 4);
}

#[test]
fn every_timing_and_ratio_the_report_quotes_is_in_the_bench_file_it_names() {
    assert!(quoted_figures_are_in_their_bench_files("REPORT.md") >= 40);
}

/// Checks that every paragraph of `document` quoting a timing or a ratio names the
/// `docs/bench/` files it comes from and that each figure is in one of them, as written or
/// rounded; returns how many figures it checked.
fn quoted_figures_are_in_their_bench_files(document: &str) -> usize {
    let readme = prose(&std::fs::read_to_string(document).unwrap());
    let mut checked = 0;
    for paragraph in readme.split("\n\n") {
        let quoted = figures(paragraph);
        if quoted.is_empty() {
            continue;
        }
        // The paragraph names the files its figures come from.
        let files = bench_files(paragraph);
        assert!(
            !files.is_empty(),
            "{document} quotes {quoted:?} without naming a docs/bench file: {paragraph}"
        );
        let mut numbers_there = Vec::new();
        for file in &files {
            let text = std::fs::read_to_string(file).unwrap_or_else(|_| panic!("{file}"));
            numbers_there.extend(numbers(&text).iter().filter_map(|n| n.parse::<f64>().ok()));
        }
        for figure in &quoted {
            let decimals = figure.split('.').nth(1).map_or(0, str::len) as i32;
            let value: f64 = figure.parse().unwrap();
            let scale = 10f64.powi(decimals);
            assert!(
                numbers_there
                    .iter()
                    .any(|b| ((b * scale).round() - value * scale).abs() < 0.5),
                "{document}'s {figure} is not in {files:?}"
            );
            checked += 1;
        }
    }
    checked
}

/// The `docs/bench/` files `text` names, as paths from the repository's root.
fn bench_files(text: &str) -> Vec<String> {
    text.split("docs/bench/")
        .skip(1)
        .map(|rest| {
            rest.chars()
                .take_while(|c| c.is_alphanumeric() || "-_.".contains(*c))
                .collect::<String>()
        })
        .filter(|name| !name.is_empty()) // the folder itself
        .map(|name| format!("docs/bench/{}", name.trim_end_matches('.')))
        .collect()
}

/// Asserts that every local file `document` links (images included) exists.
fn assert_local_links_exist(document: &str) {
    let text = std::fs::read_to_string(document).unwrap();
    let folder = Path::new(document).parent().unwrap();
    for link in text.split("](").skip(1) {
        let target = link.split(')').next().unwrap().split('#').next().unwrap();
        if target.is_empty() || target.starts_with("http") {
            continue;
        }
        assert!(
            folder.join(target).exists(),
            "{document} links {target}, which does not exist"
        );
    }
}

#[test]
fn every_local_file_the_readme_and_the_guide_link_exists() {
    for document in ["README.md", "docs/guide.md", "docs/mpi.md"] {
        assert_local_links_exist(document);
    }
}

/// The names in backticks that look like a test's (snake case, five words or more).
fn test_names(text: &str) -> Vec<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .filter(|s| {
            s.split('_').count() >= 5
                && s.chars()
                    .all(|c| c.is_ascii_lowercase() || "_0123456789".contains(c))
        })
        .map(str::to_string)
        .collect()
}

/// Appends the text of every Rust file under `folder` to `into`.
fn rust_sources_under(folder: &Path, into: &mut String) {
    for entry in std::fs::read_dir(folder).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_sources_under(&path, into);
        } else if path.extension().is_some_and(|e| e == "rs") {
            into.push_str(&std::fs::read_to_string(&path).unwrap());
        }
    }
}

#[test]
fn the_report_is_short_and_every_file_image_and_test_it_names_exists() {
    let report = std::fs::read_to_string("REPORT.md").unwrap();
    assert!(
        report.len() <= 40_000,
        "REPORT.md is {} bytes",
        report.len()
    );
    assert_local_links_exist("REPORT.md");
    assert!(report.matches("![").count() >= 8, "REPORT shows its plots");
    // The bench files its figures come from.
    let named = bench_files(&report);
    for file in &named {
        assert!(
            Path::new(file).is_file(),
            "REPORT names {file}, which does not exist"
        );
    }
    assert!(
        named.len() >= 10,
        "REPORT names {} bench files",
        named.len()
    );
    // The tests it cites.
    let mut code = String::new();
    rust_sources_under(Path::new("tests"), &mut code);
    rust_sources_under(Path::new("src"), &mut code);
    let cited = test_names(&report);
    assert!(cited.len() >= 10, "REPORT cites {} tests", cited.len());
    for name in cited {
        assert!(
            code.contains(&format!("fn {name}(")),
            "REPORT cites `{name}`, which is no test"
        );
    }
}

#[test]
fn the_guides_memory_figures_are_the_estimates_own() {
    // It said 216 bytes per fluid particle while the estimate counted 220.
    let guide = std::fs::read_to_string("docs/guide.md").unwrap();
    let flat = guide.split_whitespace().collect::<Vec<_>>().join(" ");
    for (figure, what) in [
        (
            sph2d::scenario::memory::BYTES_PER_CELL,
            "bytes per grid cell",
        ),
        (
            sph2d::scenario::memory::BYTES_PER_FLUID_PARTICLE,
            "bytes per fluid particle",
        ),
    ] {
        let claim = format!("{figure} {what}");
        assert!(flat.contains(&claim), "the guide does not say {claim:?}");
    }
}

/// The repository paths a document cites in backticks (`src/…`, `tests/…`, `docs/…`, …).
fn cited_paths(text: &str) -> Vec<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .filter(|s| {
            ["src/", "tests/", "actors/", "benches/", "docs/", "data/"]
                .iter()
                .any(|root| s.starts_with(root))
                && !s.contains(char::is_whitespace)
                && !s.contains('*')
        })
        .map(str::to_string)
        .collect()
}

#[test]
fn every_path_the_documents_cite_exists() {
    // A file split or moved leaves its old name in the prose: the claim is then about nothing.
    let mut documents = vec![PathBuf::from("README.md"), PathBuf::from("REPORT.md")];
    for entry in std::fs::read_dir("docs").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            documents.push(path);
        }
    }
    let mut checked = 0;
    for document in &documents {
        let text = std::fs::read_to_string(document).unwrap();
        for cited in cited_paths(&text) {
            assert!(
                Path::new(&cited).exists(),
                "{} cites `{cited}`, which does not exist",
                document.display()
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "{checked} paths cited");
}
