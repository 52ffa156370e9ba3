//! Every `pia` command the README shows is one the binary takes: its subcommand exists
//! and each flag it passes is one that subcommand documents. The two that need no data
//! (`pia step`, `pia params`) are run; the others are run by their own tests
//! (`learn_cli`, `simulate_cli`, `ab_cli`, `live_e2e`).

use std::process::Command;

fn pia(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pia")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

/// The README's command lines that start with `pia `, comments removed.
fn readme_commands() -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let mut inside = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.starts_with("```") {
            inside = line.starts_with("```sh") && !inside;
            continue;
        }
        let code = line.split(" #").next().unwrap_or("").trim();
        if inside && code.starts_with("pia ") {
            out.push(code.split_whitespace().skip(1).map(str::to_owned).collect());
        }
    }
    out
}

#[test]
fn every_pia_command_in_the_readme_names_a_subcommand_and_flags_it_takes() {
    let commands = readme_commands();
    assert!(commands.len() >= 15, "{} commands found", commands.len());
    for args in &commands {
        let mut path: Vec<&str> = vec![&args[0]];
        let first = pia(&[&args[0], "--help"]);
        assert!(first.status.success(), "pia {} --help: {}", args[0], String::from_utf8_lossy(&first.stderr));
        if String::from_utf8_lossy(&first.stdout).lines().any(|l| l.starts_with("Usage:") && l.contains("<COMMAND>")) {
            path.push(&args[1]);
        }
        let help = pia(&[path.as_slice(), &["--help"]].concat());
        let help_text = String::from_utf8_lossy(&help.stdout);
        assert!(help.status.success(), "pia {path:?} --help: {}", String::from_utf8_lossy(&help.stderr));
        for flag in args.iter().filter(|a| a.starts_with("--")) {
            assert!(
                help_text.contains(&format!("{flag} ")) || help_text.contains(&format!("{flag}\n")),
                "pia {path:?} has no {flag}: {args:?}"
            );
        }
    }
}

#[test]
fn the_readme_s_first_commands_run_as_shown() {
    for args in readme_commands().iter().filter(|a| a[0] == "step" || a[0] == "params") {
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = pia(&argv);
        assert!(out.status.success(), "pia {argv:?}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(!out.stdout.is_empty(), "pia {argv:?} printed nothing");
    }
}
