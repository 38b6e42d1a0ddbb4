//! Command-line surface of the `softpca` binary, without the reference data.
//!
//! This file also makes `cargo test --workspace` build the `softpca` binary (cargo builds a
//! package's binaries when one of its integration tests is selected), which the workspace-level
//! `tests/it` binary drives end to end on the real data.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

const SUBCOMMANDS: [&str; 11] = [
    "materials",
    "tabulate",
    "info",
    "lookup",
    "render",
    "attributes",
    "train",
    "inspect",
    "edit",
    "demo",
    "bench",
];

fn softpca() -> Command {
    Command::new(env!("CARGO_BIN_EXE_softpca"))
}

#[test]
fn help_lists_every_subcommand_and_each_has_its_own_help() {
    let out = softpca().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for name in SUBCOMMANDS {
        assert!(
            text.lines().any(|l| l.trim_start().starts_with(name)),
            "`softpca --help` does not list `{name}`:\n{text}"
        );
        let sub = softpca().args([name, "--help"]).output().unwrap();
        assert!(sub.status.success(), "`softpca {name} --help` failed");
        let sub_text = String::from_utf8(sub.stdout).unwrap();
        assert!(
            sub_text.contains("Usage: softpca") && sub_text.contains(name),
            "`softpca {name} --help` has no usage line:\n{sub_text}"
        );
    }
}

#[test]
fn version_matches_the_package() {
    let out = softpca().arg("--version").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text.trim(),
        format!("softpca {}", env!("CARGO_PKG_VERSION"))
    );
}

#[test]
fn unknown_subcommand_and_missing_file_fail_with_a_message_not_a_panic() {
    let out = softpca().arg("no-such-command").output().unwrap();
    assert_eq!(out.status.code(), Some(2), "clap usage errors exit 2");
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-command"));

    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.binary");
    let out = softpca()
        .args(["info", missing.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("missing.binary"),
        "error names the file: {err}"
    );
    assert!(!err.contains("panicked"), "no panic: {err}");
}
