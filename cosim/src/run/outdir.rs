//! The output folder of a launcher command: refused when it already holds files (the results
//! of two runs are never mixed), unless `--overwrite` asks to empty it first.

use std::path::{Path, PathBuf};

use shared_types::cli::ensure_writable_dir;

use crate::batch::{RUN_ID_FILE, STDERR_FILE, STDOUT_FILE};

/// Files a batch command (`table`, `compare`) writes into a flight's folder before it starts
/// the flight's `cosim run` there: they are the same run's, not another's.
const BATCH_FILES: [&str; 3] = [RUN_ID_FILE, STDOUT_FILE, STDERR_FILE];

/// An output folder that cannot be used: one line for the user (exit status 2).
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    /// It holds files and `--overwrite` was not given.
    #[error(
        "--out: {} is not empty (it holds {shown}{more}); pick an empty or new folder, or pass --overwrite to empty it first",
        dir.display()
    )]
    NotEmpty {
        /// The folder.
        dir: PathBuf,
        /// The first few names in it, comma-separated.
        shown: String,
        /// ` and N more` when there are more, else empty.
        more: String,
    },
    /// `--overwrite` could not empty it.
    #[error("--overwrite: cannot remove {}: {source}", path.display())]
    Remove {
        /// What could not be removed.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// It cannot be listed.
    #[error("--out: cannot read {}: {source}", dir.display())]
    Read {
        /// The folder.
        dir: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// It cannot be created or written to.
    #[error(transparent)]
    NotWritable(#[from] shared_types::cli::UsageError),
}

/// Makes `dir` a usable, empty output folder: created if missing; a non-empty one is refused
/// with a message naming what is there, or emptied first when `overwrite` is set. Errors
/// are one line for the user (exit status 2); nothing is removed on a refusal.
pub fn prepare(dir: &Path, overwrite: bool) -> Result<(), OutDirError> {
    let entries = existing_entries(dir)?;
    if !entries.is_empty() {
        if !overwrite {
            let shown: Vec<&str> = entries.iter().take(4).map(String::as_str).collect();
            let more = entries.len().saturating_sub(shown.len());
            return Err(OutDirError::NotEmpty {
                dir: dir.to_path_buf(),
                shown: shown.join(", "),
                more: if more > 0 {
                    format!(" and {more} more")
                } else {
                    String::new()
                },
            });
        }
        for name in &entries {
            let path = dir.join(name);
            let removed = match std::fs::symlink_metadata(&path) {
                Ok(m) if m.is_dir() => std::fs::remove_dir_all(&path),
                Ok(_) => std::fs::remove_file(&path),
                Err(e) => Err(e),
            };
            removed.map_err(|source| OutDirError::Remove { path, source })?;
        }
    }
    Ok(ensure_writable_dir(dir)?)
}

/// The names in `dir` other than a batch command's own files, sorted; none if it is missing.
fn existing_entries(dir: &Path) -> Result<Vec<String>, OutDirError> {
    let read = match std::fs::read_dir(dir) {
        Ok(r) => r,
        // Missing, or not a folder: `ensure_writable_dir` then says what is wrong.
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            return Ok(Vec::new());
        }
        Err(source) => {
            return Err(OutDirError::Read {
                dir: dir.to_path_buf(),
                source,
            });
        }
    };
    let mut names = Vec::new();
    for entry in read {
        let entry = entry.map_err(|source| OutDirError::Read {
            dir: dir.to_path_buf(),
            source,
        })?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if !BATCH_FILES.contains(&name.as_str()) {
            names.push(name);
        }
    }
    names.sort();
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_empty_folder_is_refused_unless_overwrite_empties_it() {
        let d = crate::test_dirs::fresh("cosim-outdir");
        // Missing: created.
        prepare(&d, false).unwrap();
        assert!(d.is_dir());
        // Empty, or only a batch command's own files: accepted as is.
        std::fs::write(d.join(RUN_ID_FILE), "x\n").unwrap();
        prepare(&d, false).unwrap();
        std::fs::write(d.join("plant.json"), "{}").unwrap();
        std::fs::create_dir(d.join("plots")).unwrap();
        std::fs::write(d.join("plots/a.svg"), "").unwrap();
        let e = prepare(&d, false).unwrap_err().to_string();
        assert!(
            e.starts_with("--out: ") && e.contains("plant.json, plots"),
            "{e}"
        );
        assert!(e.contains("--overwrite"), "{e}");
        assert!(d.join("plant.json").exists(), "a refusal removes nothing");
        prepare(&d, true).unwrap();
        assert!(!d.join("plant.json").exists() && !d.join("plots").exists());
        assert!(d.join(RUN_ID_FILE).exists(), "the batch's own file is kept");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
