//! Help, shell completions and man pages: generated from the clap definitions, with real content.

use crate::common::*;

/// Every subcommand, as `lanetrack --help` lists them.
fn subcommands() -> Vec<String> {
    let out = lanetrack().arg("--help").assert().success();
    let help = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    let list: Vec<String> = help
        .split("Commands:")
        .nth(1)
        .expect("a Commands section")
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        // Wrapped descriptions continue on lines indented further.
        .filter(|l| !l[2..].starts_with(' '))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect();
    for expected in ["run", "calibrate", "calibrate-warp", "completions", "man"] {
        assert!(list.iter().any(|c| c == expected), "{expected} in {list:?}");
    }
    list
}

#[test]
fn every_help_has_a_description_and_examples() {
    let top = lanetrack().arg("--help").assert().success();
    let top = String::from_utf8_lossy(&top.get_output().stdout).into_owned();
    assert!(top.contains("Examples:\n  lanetrack run"), "{top}");
    for cmd in subcommands() {
        let out = lanetrack().args([&cmd, "--help"]).assert().success();
        let help = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
        let first = help.lines().next().unwrap_or_default();
        assert!(
            first.len() > 20,
            "{cmd}: one-line description, got {first:?}"
        );
        let examples = help
            .split("Example")
            .nth(1)
            .unwrap_or_else(|| panic!("{cmd} --help has no examples:\n{help}"));
        assert!(
            examples.contains(&format!("lanetrack {cmd}")),
            "{cmd}: its examples use it:\n{help}"
        );
    }
}

#[test]
fn bash_completion_knows_every_subcommand_and_run_flags() {
    let out = lanetrack().args(["completions", "bash"]).assert().success();
    let script = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(
        script.contains("complete -F _lanetrack"),
        "registers itself"
    );
    for cmd in subcommands() {
        assert!(script.contains(&cmd), "bash completion mentions {cmd}");
    }
    for flag in ["--report", "--batch-summary", "--jobs", "--camera"] {
        assert!(script.contains(flag), "bash completion offers {flag}");
    }
    // Other shells work too; an unknown one is a usage error.
    for shell in ["zsh", "fish"] {
        let out = lanetrack().args(["completions", shell]).assert().success();
        assert!(String::from_utf8_lossy(&out.get_output().stdout).contains("calibrate-warp"));
    }
    lanetrack().args(["completions", "tcsh"]).assert().code(2);
}

#[test]
fn man_pages_for_the_command_and_each_subcommand() {
    let dir = tempfile::tempdir().unwrap();
    let mandir = dir.path().join("man1");
    lanetrack()
        .args(["man", "-o"])
        .arg(&mandir)
        .assert()
        .success();
    let top = std::fs::read_to_string(mandir.join("lanetrack.1")).unwrap();
    for section in [
        ".TH lanetrack 1",
        ".SH NAME",
        ".SH SYNOPSIS",
        ".SH DESCRIPTION",
        ".SH SUBCOMMANDS",
    ] {
        assert!(top.contains(section), "lanetrack.1 has {section}");
    }
    for cmd in subcommands() {
        let page = std::fs::read_to_string(mandir.join(format!("lanetrack-{cmd}.1")))
            .unwrap_or_else(|e| panic!("lanetrack-{cmd}.1: {e}"));
        assert!(
            page.contains(&format!(".TH lanetrack-{cmd} 1")),
            "{cmd}: title"
        );
        assert!(top.contains(&format!("lanetrack\\-{}(1)", cmd.replace('-', "\\-"))));
        assert!(page.contains(".SH OPTIONS"), "{cmd}: options");
    }
    let run = std::fs::read_to_string(mandir.join("lanetrack-run.1")).unwrap();
    assert!(
        run.contains("\\-\\-batch\\-summary"),
        "run page lists --batch-summary"
    );
    assert!(
        run.contains("batch.json"),
        "run page has the long description"
    );
    // Without -o the main page goes to stdout, the same as the file.
    let out = lanetrack().arg("man").assert().success();
    assert_eq!(String::from_utf8_lossy(&out.get_output().stdout), top);
    // Rendered when a formatter is installed (it is not needed to build or install).
    if let Ok(r) = std::process::Command::new("nroff")
        .args(["-man"])
        .arg(mandir.join("lanetrack-run.1"))
        .output()
    {
        let text = String::from_utf8_lossy(&r.stdout);
        assert!(r.status.success());
        assert!(text.contains("Examples:"), "rendered run page:\n{text}");
    } else {
        eprintln!("nroff not installed: man pages checked as roff only");
    }
}
