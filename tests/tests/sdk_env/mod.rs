//! The Python environment of the SDK tests: a virtual environment under `target/`, created
//! once (and reused) with the iceoryx2 binding of the crate's version and numpy, nothing
//! installed globally; the SDK itself is used from the source tree (`PYTHONPATH`).

// Shared by the test modules, each of which uses a part of it.
#![allow(dead_code)]

use std::fs::File;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The repository's root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ lies in the repository")
        .to_path_buf()
}

/// The iceoryx2 crate's version in `Cargo.lock`: the binding must be the same.
pub fn iceoryx2_version() -> String {
    let lock = std::fs::read_to_string(repo().join("Cargo.lock")).expect("reading Cargo.lock");
    let mut lines = lock.lines();
    while let Some(l) = lines.next() {
        if l == "name = \"iceoryx2\"" {
            let v = lines.next().unwrap_or_default();
            if let Some(v) = v
                .strip_prefix("version = \"")
                .and_then(|v| v.strip_suffix('"'))
            {
                return v.to_string();
            }
        }
    }
    panic!("no iceoryx2 package in Cargo.lock")
}

/// `target/pmpc-sdk-venv/bin/python`, the environment created on first use (a file lock
/// keeps test executables that run at once from creating it twice).
pub fn python() -> PathBuf {
    static READY: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    match READY.get_or_init(create) {
        Ok(p) => p.clone(),
        Err(e) => panic!("{e}"),
    }
}

fn create() -> Result<PathBuf, String> {
    let target = tests::bins::bin_dir()
        .parent()
        .ok_or("the binaries' folder has no parent")?
        .to_path_buf();
    let venv = target.join("pmpc-sdk-venv");
    let python = venv.join("bin/python");
    let version = iceoryx2_version();
    let marker = venv.join(format!("ready-iceoryx2-{version}"));
    let lock = File::create(target.join("pmpc-sdk-venv.lock")).map_err(|e| e.to_string())?;
    // SAFETY: flock on an open descriptor; released when `lock` is closed.
    unsafe {
        libc::flock(lock.as_raw_fd(), libc::LOCK_EX);
    }
    if marker.is_file() {
        return Ok(python);
    }
    let _ = std::fs::remove_dir_all(&venv);
    run(
        Command::new("python3").args(["-m", "venv"]).arg(&venv),
        "python3 -m venv",
    )?;
    run(
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .arg(format!("iceoryx2=={version}"))
            .arg("numpy"),
        "pip install iceoryx2 numpy",
    )?;
    std::fs::write(&marker, "").map_err(|e| e.to_string())?;
    Ok(python)
}

fn run(cmd: &mut Command, what: &str) -> Result<(), String> {
    let out = cmd
        .output()
        .map_err(|e| format!("{what}: cannot start: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{what}: {}\n{}{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

/// `PYTHONPATH` value that makes `pmpc_guidance` importable from the source tree.
pub fn sdk_path() -> PathBuf {
    repo().join("sdk/python")
}
