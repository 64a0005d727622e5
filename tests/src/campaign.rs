//! What the campaign tests share: the flags of one `cosim campaign` command, a command that
//! must succeed, and the sample counts of a campaign's latency histograms.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Output;

use cosim::campaign::hist::HistSet;

use crate::scratch::p;

/// `campaign <spec> --out <out> --jobs <jobs> --run-id <run_id>`, then `extra`: one campaign
/// command's arguments.
pub fn campaign_args<'a>(
    spec: &'a str,
    out: &'a Path,
    jobs: &'a str,
    run_id: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![
        "campaign",
        spec,
        "--out",
        p(out),
        "--jobs",
        jobs,
        "--run-id",
        run_id,
    ];
    args.extend_from_slice(extra);
    args
}

/// Runs `cosim` with `args` and asserts that it succeeded (its stderr in the message); its
/// output.
pub fn cosim_ok(args: &[&str]) -> Output {
    let o = crate::bins::cosim(args);
    assert!(
        o.status.success(),
        "cosim {args:?}: {:?}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// The number of values of every histogram of the interval log `path`, by tag: in lockstep
/// the number of samples is the flights' (their values are measured latencies).
pub fn hist_counts(path: &Path) -> BTreeMap<String, u64> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut set = HistSet::default();
    set.add_log(&bytes, "", &path.display().to_string())
        .unwrap_or_else(|e| panic!("{e}"));
    set.iter().map(|(t, h)| (t.to_string(), h.len())).collect()
}

/// The kept flight folders under `out/flights`, sorted (none: empty).
pub fn kept_flights(out: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(out.join("flights"))
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}
