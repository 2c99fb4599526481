//! Build script: puts the git commit the binary is built from (and whether the tree had
//! uncommitted changes) into `HILBRIDGE_COMMIT`, which `hilbridge --version` prints.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let output = Command::new("git").args(args).output().ok()?;
    output.status.success().then(|| String::from_utf8_lossy(&output.stdout).trim().to_owned())
}

fn main() {
    let commit = git(&["rev-parse", "--short=12", "HEAD"]);
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    let described = match commit {
        Some(commit) if dirty => format!("{commit}-dirty"),
        Some(commit) => commit,
        None => "commit unknown: not built from a git checkout".to_owned(),
    };
    println!("cargo:rustc-env=HILBRIDGE_COMMIT={described}");
    for watched in [".git/HEAD", ".git/index", ".git/refs", "src", "Cargo.toml"] {
        println!("cargo:rerun-if-changed={watched}");
    }
}
