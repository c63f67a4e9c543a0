//! Issue 8: the bad-input corpus of `tests/bad_inputs/` through the real binary. Every case
//! must exit with code 2, print a message that names the problem, and never panic.

use std::path::PathBuf;

mod common;
use common::{root, skidlab};

fn check_case(label: &str, args: &[&str], expect: &str, failures: &mut Vec<String>) {
    let (code, text) = skidlab(args);
    if code != 2 || !text.contains(expect) || text.contains("panicked") {
        failures.push(format!(
            "{label}: `skidlab {}` exit {code}, expected 2 with `{expect}`:\n{text}",
            args.join(" ")
        ));
    }
}

/// A corpus file's path relative to the workspace root, and its file name.
fn rel_and_name(p: &std::path::Path) -> (String, String) {
    let rel = p
        .strip_prefix(root())
        .unwrap_or(p)
        .to_string_lossy()
        .to_string();
    let name = p
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    (rel, name)
}

fn corpus(dir: &str, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
        .expect("corpus folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    v.sort();
    v
}

#[test]
fn every_bad_input_exits_2_with_a_message_naming_the_problem() {
    let mut failures = Vec::new();
    let mut n = 0;
    // Scenarios: first line `# expect: TEXT`; both `check` and `run` must refuse them, and the
    // message must name the file.
    for p in corpus("tests/bad_inputs/scenarios", "toml") {
        let text = std::fs::read_to_string(&p).expect("read");
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .expect("expect line")
            .to_string();
        let (rel, name) = rel_and_name(&p);
        check_case(&rel, &["check", &rel], &expect, &mut failures);
        check_case(
            &rel,
            &["run", &rel, "--duration", "1"],
            &expect,
            &mut failures,
        );
        check_case(&rel, &["check", &rel], &name, &mut failures);
        n += 1;
    }
    // URDFs: `params` must refuse them and name the file.
    for p in corpus("tests/bad_inputs/urdf", "urdf") {
        let (rel, name) = rel_and_name(&p);
        check_case(&rel, &["params", &rel], &name, &mut failures);
        check_case(&rel, &["params", &rel, "--json"], &name, &mut failures);
        n += 1;
    }
    // Command lines.
    let cli = std::fs::read_to_string(root().join("tests/bad_inputs/cli.txt")).expect("cli corpus");
    for line in cli
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
    {
        let (args, expect) = line.split_once(" => ").expect("ARGS => TEXT");
        let args: Vec<&str> = args.split_whitespace().collect();
        check_case(line, &args, expect.trim(), &mut failures);
        n += 1;
    }
    assert!(n >= 50, "corpus has only {n} cases");
    assert!(
        failures.is_empty(),
        "{} of {n} cases failed:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
    eprintln!("{n} bad-input cases refused with exit 2");
}
