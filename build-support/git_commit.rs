// The git-commit stamp of the `cosim` and `monitor` build scripts (`include!`d by both):
// `git rev-parse --short HEAD`, or `unknown` when git or the repository is missing (a source
// tarball).

use std::process::Command;

/// `git <args>`'s trimmed output, `None` when git or the repository is missing.
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    let s = String::from_utf8(out.stdout).ok()?.trim().to_owned();
    (out.status.success() && !s.is_empty()).then_some(s)
}

/// Sets the compile-time variable `var` to the short git commit of the build (`unknown`
/// without git or a repository) and makes cargo rerun the build script when HEAD moves.
fn stamp_git_commit(var: &str) {
    let commit = git(&["rev-parse", "--short", "HEAD"]).unwrap_or_else(|| "unknown".to_owned());
    println!("cargo:rustc-env={var}={commit}");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=../build-support/git_commit.rs");
    // A new commit moves HEAD or the branch it names (in the common dir for a worktree).
    let (Some(dir), Some(common)) = (
        git(&["rev-parse", "--absolute-git-dir"]),
        git(&["rev-parse", "--git-common-dir"]),
    ) else {
        return;
    };
    println!("cargo:rerun-if-changed={dir}/HEAD");
    if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
        println!("cargo:rerun-if-changed={common}/{branch}");
    }
}
