//! The front door: the README fits a newcomer's screen budget, and every link of the README,
//! the changelog and `docs/` resolves to a file inside the repository (none outside it, none
//! to a data folder a clone does not have).

use std::path::{Path, PathBuf};

use stack_tests::root;

/// The Markdown files a user reads.
fn pages() -> Vec<PathBuf> {
    let mut out = vec![
        root().join("README.md"),
        root().join("CHANGELOG.md"),
        root().join("tests/data/README.md"),
    ];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("docs/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    out.extend(docs);
    out
}

/// The targets of the Markdown links `[text](target)` of a page.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("](") {
        rest = &rest[at + 2..];
        if let Some(end) = rest.find(')') {
            out.push(rest[..end].to_string());
            rest = &rest[end..];
        }
    }
    out
}

#[test]
fn the_readme_has_at_most_300_lines() {
    let text = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let lines = text.lines().count();
    assert!(lines <= 300, "README.md has {lines} lines");
    for needed in [
        "cargo build --workspace --locked",
        "cargo test --workspace --locked",
    ] {
        assert!(text.contains(needed), "the README gives `{needed}`");
    }
}

#[test]
fn every_link_resolves_inside_the_repository() {
    let top = root().canonicalize().expect("root");
    let mut checked = 0;
    let mut bad = Vec::new();
    for page in pages() {
        let text = std::fs::read_to_string(&page).expect("read");
        let dir = page.parent().unwrap_or(Path::new("."));
        for link in links(&text) {
            if link.starts_with('#') || link.contains(' ') {
                continue;
            }
            checked += 1;
            let file = link.split('#').next().unwrap_or_default();
            let target = dir.join(file);
            let inside = target
                .canonicalize()
                .map(|t| t.starts_with(&top))
                .unwrap_or(false);
            if link.contains("://") || !inside {
                bad.push(format!("{}: ({link})", page.display()));
            }
        }
    }
    assert!(checked > 30, "only {checked} links: is the parser right?");
    assert!(
        bad.is_empty(),
        "links that do not resolve inside the repository:\n{}",
        bad.join("\n")
    );
}

/// `docs/regenerate.py`, the one command behind docs/results.md: a generated block is rewritten
/// with its command's output, the prose around it is kept, and a block whose data is missing
/// is left as it is.
#[test]
fn the_results_page_regenerates_its_tables_in_place() {
    use stack_tests::{bin, scratch};
    let dir = scratch("regenerate");
    let page = dir.join("page.md");
    std::fs::write(
        &page,
        "# A page\n\nProse before.\n\n<!-- generated: compare --suite launch/scenarios/local-minima --algorithms apf,contour -->\n| stale |\n<!-- end generated -->\n\nProse between.\n\n<!-- generated: barn -->\n| kept |\n<!-- end generated -->\n",
    )
    .expect("write");
    let out = std::process::Command::new("python3")
        .current_dir(root())
        .env("APF_DATA", dir.join("no-data-here"))
        .args(["docs/regenerate.py", "--planner"])
        .arg(bin("planner"))
        .arg(&page)
        .output()
        .expect("python3");
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&page).expect("read");
    assert!(text.starts_with("# A page\n\nProse before.\n\n<!-- generated: compare"));
    assert!(text.contains("\nProse between.\n"), "{text}");
    assert!(!text.contains("| stale |"), "{text}");
    // The local-minimum table: 7 scenes x 2 algorithms under one header.
    let rows = text.lines().filter(|l| l.starts_with("| u-trap |")).count();
    assert_eq!(rows, 2, "{text}");
    assert!(text.contains("| u-trap | apf | local_minimum |"), "{text}");
    assert!(
        text.contains("| kept |"),
        "no BARN data: the block is left: {text}"
    );
    assert!(said.contains("left `barn` as it is"), "{said}");
}
