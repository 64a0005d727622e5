//! Where a campaign flies its flights before their run folders are kept or dropped.
//!
//! Most flights' folders (1.6 MB each, written in full as a lone `cosim run` writes them) are
//! read for their row and histograms and then deleted. On a disk shared with other writers
//! that write-then-delete is the campaign's largest cost (BENCHMARKS.md, "Campaign
//! throughput": 19 flights/s with the folders on the disk against 25 on tmpfs), so the
//! flights are flown in a folder on tmpfs (`/dev/shm`) when there is one, and only the kept
//! folders are copied to `--out`. Without `/dev/shm`, or when every flight is kept, they are
//! flown in place.

use std::path::{Path, PathBuf};

/// The tmpfs folder of one campaign command's flights, removed when dropped.
pub struct FlightScratch {
    root: Option<PathBuf>,
}

impl FlightScratch {
    /// A scratch folder under `/dev/shm` unless every flight is kept (`keep_all`) or there
    /// is no writable `/dev/shm`; then flights are flown in their kept folders.
    pub fn new(keep_all: bool) -> FlightScratch {
        let shm = Path::new("/dev/shm");
        let root = (!keep_all && shm.is_dir())
            .then(|| {
                let nanos = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.subsec_nanos());
                shm.join(format!("cosim-campaign-{}-{nanos}", std::process::id()))
            })
            .filter(|r| std::fs::create_dir(r).is_ok());
        FlightScratch { root }
    }

    /// Where the flight whose kept folder is `kept` is flown.
    pub fn flight_dir(&self, kept: &Path) -> PathBuf {
        match (&self.root, kept.file_name()) {
            (Some(root), Some(name)) => root.join(name),
            _ => kept.to_path_buf(),
        }
    }

    /// After the flight flown in `flown` (from [`FlightScratch::flight_dir`]): copies it to
    /// `kept` when `keep`, and removes the scratch copy. Errors name the folder.
    pub fn settle(&self, flown: &Path, kept: &Path, keep: bool) -> Result<(), KeepError> {
        if flown == kept {
            if !keep {
                let _ = std::fs::remove_dir_all(flown);
            }
            return Ok(());
        }
        let copied = if keep {
            copy_tree(flown, kept).map_err(|source| KeepError {
                kept: kept.to_path_buf(),
                source,
            })
        } else {
            Ok(())
        };
        let _ = std::fs::remove_dir_all(flown);
        copied
    }
}

/// A flight's folder could not be copied to where it is kept.
#[derive(Debug, thiserror::Error)]
#[error("keeping {}: {source}", kept.display())]
pub struct KeepError {
    /// The folder it was copied to.
    pub kept: PathBuf,
    /// Why.
    pub source: std::io::Error,
}

impl Drop for FlightScratch {
    fn drop(&mut self) {
        if let Some(root) = &self.root {
            let _ = std::fs::remove_dir_all(root);
        }
    }
}

/// Copies the folder `from` (files and sub-folders) to `to`, created.
fn copy_tree(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_tree(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), target)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kept_flight_is_copied_whole_and_the_scratch_goes() {
        let base = crate::test_dirs::fresh("scratch-test");
        let kept = base.join("flights").join("000001-linear");
        let s = FlightScratch::new(false);
        let flown = s.flight_dir(&kept);
        std::fs::create_dir_all(flown.join("hist")).unwrap();
        std::fs::write(flown.join("summary.json"), "{}").unwrap();
        std::fs::write(flown.join("hist").join("a.hgrm"), "x").unwrap();
        s.settle(&flown, &kept, true).unwrap();
        assert_eq!(
            std::fs::read_to_string(kept.join("summary.json")).unwrap(),
            "{}"
        );
        assert_eq!(
            std::fs::read_to_string(kept.join("hist/a.hgrm")).unwrap(),
            "x"
        );
        if flown != kept {
            assert!(!flown.exists(), "the scratch copy stays");
        }
        let dropped = base.join("flights").join("000002-linear");
        let flown2 = s.flight_dir(&dropped);
        std::fs::create_dir_all(&flown2).unwrap();
        s.settle(&flown2, &dropped, false).unwrap();
        assert!(!flown2.exists() && !dropped.exists());
        let root = s.root.clone();
        drop(s);
        assert!(root.is_none_or(|r| !r.exists()), "the scratch root stays");
        let _ = std::fs::remove_dir_all(&base);
    }
}
