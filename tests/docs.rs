//! The documents hold together: every relative link in README.md and docs/ points at a file
//! that exists (and at a heading it has), every equation the code cites as the model's is
//! numbered in docs/model.md, and docs/case-files.md names every field of the case schema.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn markdown_files() -> Vec<PathBuf> {
    let mut out = vec![PathBuf::from("README.md"), PathBuf::from("CHANGELOG.md")];
    let mut dirs = vec![PathBuf::from("docs")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out
}

/// GitHub's anchor of a heading: lower case, spaces to '-', punctuation dropped.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .collect()
}

fn anchors(md: &str) -> BTreeSet<String> {
    let mut in_code = false;
    let mut set = BTreeSet::new();
    for line in md.lines() {
        if line.starts_with("```") {
            in_code = !in_code;
        }
        if !in_code && line.starts_with('#') {
            set.insert(slug(line.trim_start_matches('#')));
        }
    }
    set
}

/// The targets of the inline links `[text](target)` and images `![alt](target)` outside code.
fn links(md: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_code = false;
    for line in md.lines() {
        if line.starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code {
            continue;
        }
        let mut rest = line;
        while let Some(k) = rest.find("](") {
            let after = &rest[k + 2..];
            let Some(end) = after.find(')') else { break };
            out.push(after[..end].to_string());
            rest = &after[end..];
        }
    }
    out
}

#[test]
fn every_relative_link_resolves_to_a_file_and_heading() {
    let mut bad = Vec::new();
    let files = markdown_files();
    assert!(files.len() >= 8, "{files:?}");
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for target in links(&text) {
            if target.starts_with("http://") || target.starts_with("https://") || target.starts_with("mailto:") {
                continue;
            }
            let (path, anchor) = match target.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (target.as_str(), None),
            };
            let dest = if path.is_empty() {
                f.clone()
            } else {
                f.parent().unwrap().join(path)
            };
            if !dest.exists() {
                bad.push(format!("{}: {target} (no such file)", f.display()));
                continue;
            }
            if let Some(a) = anchor {
                let md = if dest.is_dir() {
                    dest.join("README.md")
                } else {
                    dest.clone()
                };
                let have = anchors(&std::fs::read_to_string(&md).unwrap_or_default());
                if !have.contains(a) {
                    bad.push(format!(
                        "{}: {target} (no heading #{a} in {})",
                        f.display(),
                        md.display()
                    ));
                }
            }
        }
    }
    assert!(bad.is_empty(), "broken links:\n{}", bad.join("\n"));
}

/// Equation numbers N defined in docs/model.md: a line ending in "(N)".
fn defined_equations() -> BTreeSet<u32> {
    let md = std::fs::read_to_string("docs/model.md").unwrap();
    md.lines()
        .filter_map(|l| {
            let l = l.trim_end();
            let open = l.rfind('(')?;
            l.strip_suffix(')')?[open + 1..].parse().ok()
        })
        .collect()
}

/// Does the text before a citation name another paper after the last mention of model.md?
/// A year (19xx, 20xx) or a volume:page reference marks a paper's own numbering.
fn cites_a_paper(prefix: &str) -> bool {
    let from = prefix.rfind("model.md").map_or(0, |k| k + 8);
    let tail = &prefix[from..];
    let b = tail.as_bytes();
    let year = (0..b.len().saturating_sub(3)).any(|k| {
        (b[k..].starts_with(b"19") || b[k..].starts_with(b"20"))
            && b[k + 2].is_ascii_digit()
            && b[k + 3].is_ascii_digit()
            && (k == 0 || !b[k - 1].is_ascii_digit())
            && (k + 4 == b.len() || !b[k + 4].is_ascii_digit())
    });
    let volume_page =
        (1..b.len().saturating_sub(1)).any(|k| b[k] == b':' && b[k - 1].is_ascii_digit() && b[k + 1].is_ascii_digit());
    year || volume_page
}

/// The equation numbers of a citation's list: "10", "9–12", "2, 3, 8", "20–21 and 23".
fn numbers(list: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for part in list.split([',', ' ']).filter(|p| !p.is_empty() && *p != "and") {
        let mut ends = part.split(['–', '-']).map(|n| n.parse::<u32>());
        match (ends.next(), ends.next()) {
            (Some(Ok(a)), Some(Ok(b))) => out.extend(a..=b),
            (Some(Ok(a)), None) => out.push(a),
            _ => break,
        }
    }
    out
}

#[test]
fn every_model_equation_the_code_cites_is_numbered_in_docs_model_md() {
    let defined = defined_equations();
    assert!(
        (1..=26).all(|n| defined.contains(&n)),
        "docs/model.md numbers {defined:?}"
    );
    let mut cited = 0;
    let mut bad = Vec::new();
    for f in rust_files(Path::new("src")) {
        let text = std::fs::read_to_string(&f).unwrap();
        for (ln, line) in text.lines().enumerate() {
            let mut at = 0;
            while let Some(k) = line[at..].find("eq") {
                let start = at + k;
                at = start + 2;
                let rest = &line[start..];
                let Some(list) = rest.strip_prefix("eqs. ").or_else(|| rest.strip_prefix("eq. ")) else {
                    continue;
                };
                let list: String = list
                    .chars()
                    .take_while(|c| c.is_ascii_digit() || matches!(c, ',' | ' ' | '–' | '-' | 'a' | 'n' | 'd'))
                    .collect();
                let ns = numbers(list.trim_end_matches([' ', ',']));
                if ns.is_empty() || cites_a_paper(&line[..start]) {
                    continue;
                }
                for n in ns {
                    cited += 1;
                    if !defined.contains(&n) {
                        bad.push(format!("{}:{}: eq. {n}", f.display(), ln + 1));
                    }
                }
            }
        }
    }
    assert!(cited > 50, "only {cited} citations found: the scan is broken");
    assert!(
        bad.is_empty(),
        "cited but not numbered in docs/model.md:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_citation_scan_tells_the_models_numbers_from_a_papers() {
    assert!(!cites_a_paper("(model.md "));
    assert!(cites_a_paper("(model.md eqs. 9–12; Sun et al. 2017, CMAME 315:25, "));
    assert!(cites_a_paper("//! CMAME 315:25, "));
    assert!(!cites_a_paper("the sum form of "));
    assert_eq!(numbers("9–12"), vec![9, 10, 11, 12]);
    assert_eq!(numbers("2, 3, 8"), vec![2, 3, 8]);
    assert_eq!(numbers("20–21 and 23"), vec![20, 21, 23]);
}

/// The case schema's tables and their fields, read from src/case.rs: `pub struct XCfg` (or
/// `Case`, `Discretisation`) blocks and their `pub name:` lines.
fn schema_fields() -> Vec<(String, String)> {
    let table = |s: &str| -> Option<&'static str> {
        Some(match s {
            "Case" => "",
            "DomainCfg" => "domain",
            "FluidCfg" => "fluid",
            "Discretisation" => "discretisation",
            "SchemeCfg" => "scheme",
            "TimeCfg" => "time",
            "InitialCfg" => "initial",
            "OutputCfg" => "output",
            "WallCfg" => "walls[]",
            "DiagnosticsCfg" => "diagnostics",
            "ProbeCfg" => "diagnostics.probes[]",
            "CheckCfg" => "check[]",
            "BodyCfg" => "bodies[]",
            "UndulationCfg" => "bodies[].undulation",
            _ => return None,
        })
    };
    let src = std::fs::read_to_string("src/case.rs").unwrap();
    let mut out = Vec::new();
    let mut current: Option<&str> = None;
    for line in src.lines() {
        if let Some(rest) = line.strip_prefix("pub struct ") {
            current = table(rest.split([' ', '{']).next().unwrap());
        } else if line.starts_with('}') {
            current = None;
        } else if let (Some(t), Some(rest)) = (current, line.strip_prefix("    pub ")) {
            if let Some((name, _)) = rest.split_once(':') {
                out.push((t.to_string(), name.to_string()));
            }
        }
    }
    out
}

#[test]
fn case_files_md_documents_every_field_of_the_schema() {
    let doc = std::fs::read_to_string("docs/case-files.md").unwrap();
    let fields = schema_fields();
    assert!(fields.len() > 80, "only {} fields read from src/case.rs", fields.len());
    let missing: Vec<String> = fields
        .iter()
        // The top level's tables are headings of their own.
        .filter(|(t, f)| {
            !(t.is_empty() && (doc.contains(&format!("## `[{f}]`")) || doc.contains(&format!("## `[[{f}]]`"))))
        })
        .map(|(t, f)| if t.is_empty() { f.clone() } else { format!("{t}.{f}") })
        .filter(|key| !doc.contains(&format!("`{key}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/case-files.md lacks (regenerate it: python3 scripts/case_docs.py):\n{}",
        missing.join("\n")
    );
}
