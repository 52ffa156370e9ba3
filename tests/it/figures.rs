//! Every raw-results file under `docs/figures/` and `docs/ab_*/` says what made it: it
//! carries its own `command`, `date` and `machine`, or `docs/figures/index.json` lists it
//! with them. And every figure file a page of the docs names exists.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde_json::Value;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn files_under(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files_under(&p, ext, out);
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
}

fn rel(p: &Path) -> String {
    p.strip_prefix(root()).unwrap().to_string_lossy().into_owned()
}

#[test]
fn every_figure_file_names_the_command_the_machine_and_the_date_that_made_it() {
    let index: Value = serde_json::from_str(&std::fs::read_to_string(root().join("docs/figures/index.json")).unwrap()).unwrap();
    let mut listed = BTreeSet::new();
    for f in index["figures"].as_array().unwrap() {
        for k in ["name", "command", "date", "quoted_in"] {
            assert!(f[k].as_str().is_some_and(|s| !s.is_empty()), "index entry without {k}: {f}");
        }
        for file in f["files"].as_array().unwrap() {
            let file = file.as_str().unwrap();
            assert!(root().join(file).is_file(), "index.json lists {file}, which is not there");
            listed.insert(file.to_owned());
        }
    }
    let mut files = Vec::new();
    files_under(&root().join("docs/figures"), "json", &mut files);
    for d in std::fs::read_dir(root().join("docs")).unwrap() {
        let d = d.unwrap().path();
        if d.is_dir() && d.file_name().is_some_and(|n| n.to_string_lossy().starts_with("ab_")) {
            files_under(&d, "json", &mut files);
        }
    }
    let mut unexplained = Vec::new();
    for p in &files {
        let name = rel(p);
        if name == "docs/figures/index.json" || listed.contains(&name) {
            continue;
        }
        let v: Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap_or(Value::Null);
        let describes_itself = ["command", "date", "machine"].iter().all(|k| !v[k].is_null());
        if !describes_itself {
            unexplained.push(name);
        }
    }
    assert!(files.len() > 40, "{} figure files found", files.len());
    assert_eq!(unexplained, Vec::<String>::new(), "figure files with no command, date and machine, and not in index.json");
}

#[test]
fn every_figure_file_the_docs_name_exists() {
    let mut pages = vec![root().join("README.md"), root().join("ARCHITECTURE.md")];
    files_under(&root().join("docs"), "md", &mut pages);
    let mut missing = Vec::new();
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for (i, _) in text.match_indices("docs/figures/") {
            let tail = &text[i..];
            let end = tail.find(|c: char| c.is_whitespace() || "`)]'\",;".contains(c)).unwrap_or(tail.len());
            let path = tail[..end].trim_end_matches(['.', ':']);
            let is_file = Path::new(path)
                .extension()
                .is_some_and(|e| ["json", "png", "md", "sh", "log", "csv"].contains(&&*e.to_string_lossy()));
            if is_file && !path.contains('{') && !path.contains('*') && !root().join(path).exists() {
                missing.push(format!("{}: {path}", rel(page)));
            }
        }
    }
    assert_eq!(missing, Vec::<String>::new(), "figure files the docs name that are not in the repository");
}
