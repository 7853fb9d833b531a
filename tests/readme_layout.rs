//! The documentation stays true to the tree: the layout tables of `docs/architecture.md` list
//! every file under `crates/dicurve/src/` (the library), `src/` (the command line) and
//! `python/src/` (the Python package's binding), and only
//! files that exist; the README stays short (at most 300
//! lines) with its two commands first, its minimal `capture.toml` parses, every `docs/` page is
//! linked from it, and every relative link of the README and the pages reaches a file and, with
//! a `#fragment`, a heading of that file.

use std::collections::BTreeSet;
use std::path::Path;

fn rust_files(dir: &Path, root: &Path, out: &mut BTreeSet<String>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, root, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            let rel = p
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            out.insert(rel);
        }
    }
}

/// The `.rs` files named in the first column of the markdown table rows of `text`.
fn listed_files(text: &str) -> BTreeSet<String> {
    text.lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .filter(|f| f.ends_with(".rs"))
        .map(str::to_string)
        .collect()
}

#[test]
fn the_readme_layout_lists_every_source_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let page = std::fs::read_to_string(root.join("docs/architecture.md")).unwrap();
    // the library's table, then the command line's
    let split = page
        .find("The command line, `src/`")
        .expect("docs/architecture.md has the command line's table");
    // then the Python package's
    let py = page
        .find("The Python package, `python/src/`")
        .expect("docs/architecture.md has the Python package's table");
    assert!(
        split < py,
        "the command line's table comes before the Python package's"
    );
    for (text, dir, least) in [
        (&page[..split], root.join("crates/dicurve/src"), 50),
        (&page[split..py], root.join("src"), 5),
        (&page[py..], root.join("python/src"), 5),
    ] {
        let listed = listed_files(text);
        let mut tree = BTreeSet::new();
        rust_files(&dir, &dir, &mut tree);
        assert!(
            tree.len() > least,
            "only {} files under {}",
            tree.len(),
            dir.display()
        );
        let missing: Vec<_> = tree.difference(&listed).collect();
        let stale: Vec<_> = listed.difference(&tree).collect();
        assert!(
            missing.is_empty() && stale.is_empty(),
            "{}: not listed {missing:?}; listed but absent {stale:?}",
            dir.display()
        );
    }
}

/// GitHub's anchor of a heading: lower case, backticks and punctuation other than `-` and `_`
/// dropped, spaces to `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a Markdown file's headings (outside code fences).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut fence = false;
    let mut out = BTreeSet::new();
    for l in text.lines() {
        if l.starts_with("```") {
            fence = !fence;
        } else if !fence && l.starts_with('#') {
            out.insert(slug(l.trim_start_matches('#')));
        }
    }
    out
}

/// The relative link targets `](target)` of a Markdown text (outside code fences).
fn links(text: &str) -> Vec<String> {
    let mut fence = false;
    let mut out = Vec::new();
    for l in text.lines() {
        if l.starts_with("```") {
            fence = !fence;
            continue;
        }
        if fence {
            continue;
        }
        let mut rest = l;
        while let Some(k) = rest.find("](") {
            rest = &rest[k + 2..];
            let Some(end) = rest.find(')') else { break };
            let t = &rest[..end];
            if !t.contains("://") && !t.starts_with("mailto:") {
                out.push(t.to_string());
            }
            rest = &rest[end..];
        }
    }
    out
}

#[test]
fn the_readme_is_short_and_every_link_of_it_and_the_docs_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(lines <= 300, "README has {lines} lines");
    // the two commands come first
    let first = readme.find("```sh\n").expect("a sh block") + 6;
    let block = &readme[first..first + readme[first..].find("```").unwrap()];
    assert_eq!(block, "cargo run --release -- demo\ncargo test --release\n");
    // the minimal capture.toml of "Your first capture" parses
    let t = readme
        .find("```toml\n")
        .expect("a toml block in the README")
        + 8;
    let toml = &readme[t..t + readme[t..].find("```").unwrap()];
    let m = dicurve::process::capture::parse_manifest(toml).unwrap();
    assert_eq!(m.scale_px_per_mm, Some(55.0));
    // every page is linked from the README
    let readme_links = links(&readme);
    let mut pages = Vec::new();
    for e in std::fs::read_dir(root.join("docs")).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if name.ends_with(".md") {
            assert!(
                readme_links
                    .iter()
                    .any(|l| l.split('#').next() == Some(&format!("docs/{name}"))),
                "docs/{name} is not linked from the README"
            );
            pages.push(root.join("docs").join(name));
        }
    }
    assert!(pages.len() >= 10, "only {} docs pages", pages.len());
    // every relative link reaches its file and heading
    let mut broken = Vec::new();
    let mut checked = 0;
    for file in std::iter::once(root.join("README.md")).chain(pages) {
        let text = std::fs::read_to_string(&file).unwrap();
        for l in links(&text) {
            let (path, frag) = l.split_once('#').unwrap_or((&l, ""));
            let target = if path.is_empty() {
                file.clone()
            } else {
                file.parent().unwrap().join(path)
            };
            checked += 1;
            if !target.exists() {
                broken.push(format!("{}: {l} (no such file)", file.display()));
            } else if !frag.is_empty()
                && !anchors(&std::fs::read_to_string(&target).unwrap_or_default()).contains(frag)
            {
                broken.push(format!("{}: {l} (no such heading)", file.display()));
            }
        }
    }
    assert!(checked > 20, "only {checked} links");
    assert!(broken.is_empty(), "{broken:#?}");
}
