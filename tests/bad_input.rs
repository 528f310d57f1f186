//! A corpus of malformed case files (tests/bad_cases/, each headed `# expect: TEXT`): every one
//! exits 2 with a message containing TEXT (the field it names), panics nowhere and writes nothing.

use std::process::Command;

#[test]
fn every_malformed_case_is_refused_with_its_field_named() {
    let mut n = 0;
    let mut files: Vec<_> = std::fs::read_dir("tests/bad_cases")
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    for path in files.into_iter().filter(|p| p.extension().is_some_and(|x| x == "toml")) {
        let text = std::fs::read_to_string(&path).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: no `# expect:` line", path.display()));
        let out_dir = std::env::temp_dir().join(format!("deltafish-bad-corpus-{}-{n}", std::process::id()));
        for cmd in [vec!["run", "--headless"], vec!["check"], vec!["explain"]] {
            let mut args: Vec<String> = cmd.iter().map(|s| s.to_string()).collect();
            args.push(path.to_string_lossy().into_owned());
            if cmd[0] != "explain" {
                args.push("--out".into());
                args.push(out_dir.to_string_lossy().into_owned());
            }
            let out = Command::new(env!("CARGO_BIN_EXE_deltafish"))
                .args(&args)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{} ({}): exit {:?}, stderr: {err}",
                path.display(),
                cmd[0],
                out.status.code()
            );
            assert!(
                err.contains(expect),
                "{} ({}): `{expect}` not in: {err}",
                path.display(),
                cmd[0]
            );
            assert!(!err.contains("panicked"), "{}: {err}", path.display());
            assert!(!out_dir.exists(), "{} wrote {}", path.display(), out_dir.display());
        }
        n += 1;
    }
    assert!(n >= 20, "only {n} malformed cases");
}
