//! The workspace's binaries for the tests that spawn them.
//!
//! `cargo test` builds a package's binaries only for that package's own integration tests,
//! and this package holds none of them: on a clean clone `target/<profile>/plant` does not
//! exist when the tests start, and on a working copy it may be stale. So the first test of a
//! test executable that asks for a binary runs `cargo build` for all of them, once, with this
//! executable's profile and target folder; cargo has released its build lock by the time the
//! tests run, and the build is a no-op when everything is fresh.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The packages of every binary the integration tests spawn; `bench` (latbench, spawned by no
/// test) is built with them so that `target/<profile>/` holds all the workspace's binaries.
const PACKAGES: [&str; 6] = [
    "plant",
    "guidance",
    "monitor",
    "cosim",
    "bench",
    "rust-guidance",
];

/// The folder holding the workspace's binaries: the parent of this test executable's `deps`
/// (`target/<profile>/deps/<test>-<hash>` -> `target/<profile>/`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable's path");
    exe.parent()
        .and_then(Path::parent)
        .expect("the test executable lies in target/<profile>/deps")
        .to_path_buf()
}

/// The path of binary `name`, built (once per test process) from the current sources.
/// Panics with cargo's own error output when the build fails.
pub fn bin(name: &str) -> PathBuf {
    static BUILT: OnceLock<Result<(), String>> = OnceLock::new();
    if let Err(e) = BUILT.get_or_init(build_all) {
        panic!("{e}");
    }
    let p = bin_dir().join(name);
    assert!(
        p.is_file(),
        "{} does not exist after `cargo build` of {PACKAGES:?}",
        p.display()
    );
    p
}

/// `cargo build [--release] -p plant -p guidance -p monitor -p cosim -p bench --bins` into this
/// executable's target folder.
fn build_all() -> Result<(), String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let dir = bin_dir();
    let profile = dir
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("{}: no profile folder name", dir.display()))?
        .to_string();
    let target_dir = dir
        .parent()
        .ok_or_else(|| format!("{}: no target folder", dir.display()))?;
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../Cargo.toml");
    let mut cmd = Command::new(&cargo);
    cmd.arg("build")
        .arg("--manifest-path")
        .arg(&manifest)
        .arg("--target-dir")
        .arg(target_dir)
        .arg("--bins");
    // `release` and `debug` are the folders of the `release` and `dev` profiles; any other
    // folder is a custom profile of the same name.
    match profile.as_str() {
        "debug" => {}
        "release" => {
            cmd.arg("--release");
        }
        other => {
            cmd.arg("--profile").arg(other);
        }
    }
    for p in PACKAGES {
        cmd.arg("-p").arg(p);
    }
    let out = cmd
        .output()
        .map_err(|e| format!("cannot run {}: {e}", Path::new(&cargo).display()))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "building the binaries failed ({:?}): {}",
            cmd,
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

/// Runs the `cosim` binary with `args` (no stdin) to its end, its output captured.
pub fn cosim(args: &[&str]) -> std::process::Output {
    Command::new(bin("cosim"))
        .args(args)
        .stdin(std::process::Stdio::null())
        .output()
        .expect("the cosim binary starts")
}
