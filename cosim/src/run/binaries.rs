//! The three process binaries `cosim run` launches, found next to the `cosim` executable.

use std::path::PathBuf;

/// The executable `name` next to this one, or a message saying how to build it.
pub fn sibling(name: &str) -> Result<PathBuf, String> {
    let exe =
        std::env::current_exe().map_err(|e| format!("cannot locate the cosim executable: {e}"))?;
    let dir = exe
        .parent()
        .ok_or_else(|| format!("{} has no parent folder", exe.display()))?;
    let path = dir.join(name);
    if path.is_file() {
        Ok(path)
    } else {
        let release = if dir.file_name().is_some_and(|n| n == "release") {
            " --release"
        } else {
            ""
        };
        Err(format!(
            "the {name} binary is missing: expected {}; build it with `cargo build{release} -p {name}` (or `cargo build{release} -p plant -p guidance -p monitor`)",
            path.display()
        ))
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
    pub fn find() -> Result<Binaries, Vec<String>> {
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
