//! The three process binaries `cosim run` launches, found next to the `cosim` executable.

use std::path::PathBuf;

/// Why a binary next to `cosim` cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum BinaryError {
    /// The `cosim` executable itself cannot be located.
    #[error("cannot locate the cosim executable: {0}")]
    Exe(#[source] std::io::Error),
    /// The `cosim` executable's path has no folder.
    #[error("{} has no parent folder", .0.display())]
    NoParent(PathBuf),
    /// The binary is not there; the message says how to build it.
    #[error(
        "the {name} binary is missing: expected {}; build it with `cargo build{release} -p {name}` (or `cargo build{release} -p plant -p guidance -p monitor`)",
        path.display()
    )]
    Missing {
        /// The binary's name.
        name: String,
        /// Where it was expected.
        path: PathBuf,
        /// ` --release` when `cosim` is a release build, else empty.
        release: &'static str,
    },
}

/// The executable `name` next to this one, or a message saying how to build it.
pub fn sibling(name: &str) -> Result<PathBuf, BinaryError> {
    let exe = std::env::current_exe().map_err(BinaryError::Exe)?;
    let dir = exe
        .parent()
        .ok_or_else(|| BinaryError::NoParent(exe.clone()))?;
    let path = dir.join(name);
    if path.is_file() {
        Ok(path)
    } else {
        let release = if dir.file_name().is_some_and(|n| n == "release") {
            " --release"
        } else {
            ""
        };
        Err(BinaryError::Missing {
            name: name.to_owned(),
            path,
            release,
        })
    }
}

/// The three executables.
pub struct Binaries {
    /// The monitor.
    pub monitor: PathBuf,
    /// The guidance.
    pub guidance: PathBuf,
    /// The plant.
    pub plant: PathBuf,
}

impl Binaries {
    /// The three executables next to this one, or one message per missing one.
    pub fn find() -> Result<Binaries, Vec<BinaryError>> {
        match (sibling("monitor"), sibling("guidance"), sibling("plant")) {
            (Ok(monitor), Ok(guidance), Ok(plant)) => Ok(Binaries {
                monitor,
                guidance,
                plant,
            }),
            (m, g, p) => Err([m.err(), g.err(), p.err()].into_iter().flatten().collect()),
        }
    }
}
