//! Checks that the processes' logs hold no iceoryx2 log output (the processes silence it):
//! no warning or debug line of iceoryx2's console logger, no `Debug` dump of an iceoryx2
//! object, no "No config file was loaded".
//!
//! iceoryx2 0.10's console logger (`iceoryx2_bb_loggers::console`) writes
//! `<counter> [<L>] <origin>` and, on the next line, `| <message>`, with `L` one of
//! `T D I W E F`; on a terminal the level is wrapped in colour codes (`\x1b[0;33m[W]`). The
//! origin of a log line is the `Debug` form of the object that logs, e.g. a
//! `BuilderWithServiceType { service_config: StaticConfig { ... } }` of 5-6 KB.

use std::path::{Path, PathBuf};

/// Longest line a process log may hold; iceoryx2's `Debug` dumps are several KB long.
pub const MAX_LINE: usize = 1000;

/// Substrings that only iceoryx2's logger or an iceoryx2 `Debug` dump writes.
pub const NOISE: &[&str] = &[
    "No config file",
    "iceoryx2::",
    "Node {",
    "Config {",
    "StaticConfig {",
    "BuilderWithServiceType {",
    "StaticString<",
    "UniqueSystemId {",
    "NodeDetails {",
    "Detected dead node",
];

/// What is wrong with one line, if anything.
pub fn noise_in(line: &str) -> Option<String> {
    if line.len() > MAX_LINE {
        return Some(format!("a line of {} bytes (> {MAX_LINE})", line.len()));
    }
    if let Some(p) = NOISE.iter().find(|p| line.contains(*p)) {
        return Some(format!("{p:?}"));
    }
    // `<counter> [L] ...` (plain) or a colour-coded `[L]` anywhere.
    let rest = line.trim_start_matches(|c: char| c.is_ascii_digit());
    for l in ["[T]", "[D]", "[I]", "[W]", "[E]", "[F]"] {
        let plain =
            rest.len() < line.len() && rest.strip_prefix(' ').is_some_and(|r| r.starts_with(l));
        if plain || line.contains(&format!("m{l}")) {
            return Some(format!("an iceoryx2 log prefix {l}"));
        }
    }
    None
}

/// Every process log below `dir` (recursively): files named `*.log`, `*.stderr` or
/// `*.stdout`.
pub fn log_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                todo.push(p);
            } else if p
                .extension()
                .is_some_and(|x| x == "log" || x == "stderr" || x == "stdout")
            {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The problems found in the logs below `dir`: `file:line: what: the line (cut)`.
pub fn noise_below(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    for f in log_files(dir) {
        let bytes = std::fs::read(&f).unwrap_or_default();
        let text = String::from_utf8_lossy(&bytes);
        for (i, line) in text.lines().enumerate() {
            if let Some(what) = noise_in(line) {
                let cut: String = line.chars().take(160).collect();
                found.push(format!("{}:{}: {what}: {cut}", f.display(), i + 1));
            }
        }
    }
    found
}

/// Panics, naming the file and line, if a log below `dir` holds iceoryx2 log noise; returns
/// how many log files were checked (so that a caller can assert it found some).
pub fn assert_no_iceoryx2_noise(dir: &Path) -> usize {
    let found = noise_below(dir);
    assert!(
        found.is_empty(),
        "iceoryx2 log output in the process logs below {}:\n{}",
        dir.display(),
        found.join("\n")
    );
    log_files(dir).len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seen_noise_is_caught_and_the_processes_own_lines_are_not() {
        // The start of the 5.6 KB line the plant printed when a guidance died (iceoryx2 at
        // its default level, before the fix), then its message line.
        let dump = "0 [W] BuilderWithServiceType { service_config: StaticConfig { iceoryx2_version: PackageVersion { major: 0, minor: 10, patch: 0 }, service_hash: ServiceHash(RestrictedFileName { value: StaticString<64> { len: 40 } }) } }";
        assert!(noise_in(dump).is_some());
        assert!(
            noise_in(
                "| Detected dead node 1000 in service 1cb4. Trying to cleanup stale resources."
            )
            .is_some()
        );
        assert!(noise_in("12 [W] Config::global_config()").is_some());
        assert!(
            noise_in("| No config file was loaded, a config with default values will be used.")
                .is_some()
        );
        assert!(noise_in("\x1b[0;90m3 \x1b[0;33m[W] \x1b[0;37morigin").is_some());
        assert!(noise_in(&"x".repeat(MAX_LINE + 1)).is_some());
        for ok in [
            "plant: 4600 ticks, cut-off at 45.995 s, 0 deadline misses, 0 rejected messages",
            "plant: the guidance process is gone (no live iceoryx2 node named \"guidance\") at tick 12; flying on with the last profile",
            "monitor: warning: 2 receive error(s) from iceoryx2",
            "  dh            -0.428054 m",
            "guidance: --run-id: run r1 already has a live guidance (pid 7); stop it or pick another run id",
        ] {
            assert_eq!(noise_in(ok), None, "{ok}");
        }
    }

    #[test]
    fn a_noisy_file_is_named_with_its_line() {
        let dir = std::env::temp_dir().join(format!("pmpc-logs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::write(dir.join("plant.log"), "plant: fine\n").unwrap();
        std::fs::write(dir.join("sub/.g-1.stderr"), "ok\n0 [W] Node { x }\n").unwrap();
        std::fs::write(dir.join("trajectory.csv"), "0 [W] Node {\n").unwrap();
        let found = noise_below(&dir);
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(found[0].contains(".g-1.stderr:2:"), "{found:?}");
    }
}
