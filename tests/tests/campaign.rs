//! `cosim campaign` end to end (lockstep, real three-process flights): the merged results
//! are the same bytes in 1, 4 and 7 shards merged in any order; the merged histograms are
//! the shards' summed bucket by bucket; a flight re-flown alone reproduces its row, and a
//! flight of the campaign equals a lone `cosim run` of its scenario; a bad spec is refused
//! naming the key, with nothing written.
//!
//! The shard test's campaign has 8 flights, the fewest that give every shard of 4 and of 7
//! a flight and some shard of each two (shards take flights `i % n == k - 1`: of 7, shard 1
//! flies flights 0 and 7), so that merging interleaves rows from within and across shards.
//! It is flown three times (unsharded, 4 shards, 7 shards), `--jobs 2`, with the suite's
//! CPU gate ([`tests::cpu`]) held shared.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use base64::Engine as _;
use hdrhistogram::Histogram;
use hdrhistogram::serialization::Deserializer;
use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
use tests::bins::cosim;
use tests::campaign::{campaign_args, cosim_ok as ok};
use tests::scratch::{CampaignScratch, p};

/// Flights of [`SPEC`] (see the module doc for why 8).
const FLIGHTS: usize = 8;

/// The flight re-flown alone: the second flight of shard 1 of 7 and of shard 4 of 4.
const REFLOWN: usize = 7;

/// A small, fast campaign: linear only, a few dispersed keys.
const SPEC: &str = r#"
[campaign]
seed = 99
flights = 8
modes = ["linear"]
clock = "lockstep"

[base.perturbation]
kT = 0.95

[dispersions]
"perturbation.kT" = { dist = "normal", mean = 0.95, sd = 0.02, lo = 0.9, hi = 1.0 }
"initial.gamma_deg" = { dist = "uniform", lo = 9.45, hi = 9.50 }
"perturbation.alpha_fault.kc" = { dist = "uniform", lo = 0.9, hi = 1.0, also = ["perturbation.beta_fault.kc"] }
"#;

/// The files that must be the same bytes whatever the sharding (relative paths).
fn result_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    for name in ["campaign.json", "campaign.csv", "rows.csv"] {
        files.insert(name.to_string(), fs::read(dir.join(name)).unwrap());
    }
    for e in fs::read_dir(dir.join("plots")).unwrap().flatten() {
        let name = format!("plots/{}", e.file_name().to_string_lossy());
        files.insert(name, fs::read(e.path()).unwrap());
    }
    files
}

/// Every histogram of an interval log, by tag: (value, count) per bucket.
fn buckets(path: &Path) -> BTreeMap<String, BTreeMap<u64, u64>> {
    let bytes = fs::read(path).unwrap();
    let mut out = BTreeMap::new();
    for entry in IntervalLogIterator::new(&bytes) {
        let LogEntry::Interval(ilh) = entry.unwrap() else {
            continue;
        };
        let tag = ilh.tag().unwrap().as_str().to_string();
        let raw = base64::engine::general_purpose::STANDARD
            .decode(ilh.encoded_histogram())
            .unwrap();
        let h: Histogram<u64> = Deserializer::new().deserialize(&mut &raw[..]).unwrap();
        let b: BTreeMap<u64, u64> = h
            .iter_recorded()
            .map(|v| {
                (
                    h.lowest_equivalent(v.value_iterated_to()),
                    v.count_at_value(),
                )
            })
            .collect();
        out.insert(tag, b);
    }
    out
}

/// The histograms of the shard folders' `hist.hlog`s summed bucket by bucket, by tag.
fn summed_buckets(shards: &[String]) -> BTreeMap<String, BTreeMap<u64, u64>> {
    let mut sum: BTreeMap<String, BTreeMap<u64, u64>> = BTreeMap::new();
    for s in shards {
        for (tag, b) in buckets(&Path::new(s).join("hist.hlog")) {
            let acc = sum.entry(tag).or_default();
            for (v, n) in b {
                *acc.entry(v).or_default() += n;
            }
        }
    }
    sum
}

/// The same check on campaigns flown elsewhere (the real-time campaign of EXPERIMENTS.md):
/// `CAMPAIGN_MERGED=DIR CAMPAIGN_SHARDS="DIR1 DIR2 ..." cargo test --release -p tests --test
/// campaign -- --ignored merged_histograms_of_given_shards --nocapture`.
#[test]
#[ignore = "needs CAMPAIGN_MERGED and CAMPAIGN_SHARDS"]
fn merged_histograms_of_given_shards_are_their_sums() {
    let merged = std::env::var("CAMPAIGN_MERGED").expect("CAMPAIGN_MERGED");
    let shards: Vec<String> = std::env::var("CAMPAIGN_SHARDS")
        .expect("CAMPAIGN_SHARDS")
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let m = buckets(&Path::new(&merged).join("hist.hlog"));
    let sum = summed_buckets(&shards);
    for (tag, b) in &m {
        println!(
            "{tag}: {} values in {} buckets",
            b.values().sum::<u64>(),
            b.len()
        );
    }
    assert!(!m.is_empty(), "no histograms in {merged}");
    assert_eq!(m, sum, "the merged histograms are not the shards' sums");
}

/// Flies the campaign in `n` shards under `dir/s<n>-<k>`; the shard folders.
fn fly_shards(scratch: &mut CampaignScratch, spec: &str, n: u32) -> Vec<String> {
    (1..=n)
        .map(|k| {
            let out = scratch.dir.join(format!("s{n}-{k}"));
            let base = scratch.base(&format!("s{n}-{k}"));
            let shard = format!("{k}/{n}");
            ok(&campaign_args(spec, &out, "2", &base, &["--shard", &shard]));
            p(&out).to_string()
        })
        .collect()
}

fn merge(dirs: &[&str], out: &Path) {
    let mut args = vec!["campaign", "merge"];
    args.extend(dirs);
    args.extend(["--out", p(out)]);
    ok(&args);
}

#[test]
fn shards_merge_to_the_same_bytes_and_a_flight_reflies_to_its_row() {
    let _slot = tests::cpu::lockstep_slot();
    let mut scratch = CampaignScratch::new("campaign", "shards");
    let spec = scratch.file("spec.toml", SPEC);

    // Unsharded: the shard files and the merged results in one folder.
    let whole = scratch.dir.join("whole");
    let base = scratch.base("w");
    ok(&campaign_args(&spec, &whole, "2", &base, &[]));
    let expected = result_files(&whole);
    let rows = String::from_utf8(expected["rows.csv"].clone()).unwrap();
    assert_eq!(
        rows.lines().count(),
        FLIGHTS + 1,
        "a header and a row per flight"
    );
    assert!(expected.keys().any(|k| k.starts_with("plots/scatter-")));

    let s4 = fly_shards(&mut scratch, &spec, 4);
    let s7 = fly_shards(&mut scratch, &spec, 7);
    let s4r: Vec<&str> = s4.iter().map(String::as_str).collect();
    let m4 = scratch.dir.join("m4");
    merge(&s4r, &m4);
    let reversed: Vec<&str> = s4r.iter().rev().copied().collect();
    let m4r = scratch.dir.join("m4r");
    merge(&reversed, &m4r);
    let mut shuffled: Vec<&str> = s7.iter().map(String::as_str).collect();
    shuffled.swap(0, 5);
    shuffled.swap(2, 6);
    let m7 = scratch.dir.join("m7");
    merge(&shuffled, &m7);
    for (name, m) in [
        ("4 shards", &m4),
        ("4 shards reversed", &m4r),
        ("7 shards", &m7),
    ] {
        let got = result_files(m);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            expected.keys().collect::<Vec<_>>()
        );
        for (file, bytes) in &expected {
            assert!(
                got[file] == *bytes,
                "{name}: {file} differs from the unsharded run's"
            );
        }
    }
    // The same shards merged in another order: the same histogram log, byte for byte.
    assert_eq!(
        fs::read(m4.join("hist.hlog")).unwrap(),
        fs::read(m4r.join("hist.hlog")).unwrap()
    );
    // The merged histogram counts are the shards' summed bucket by bucket.
    let merged = buckets(&m4.join("hist.hlog"));
    assert!(merged.contains_key("linear.compute"), "{:?}", merged.keys());
    assert!(merged["linear.compute"].values().sum::<u64>() > 0);
    assert_eq!(merged, summed_buckets(&s4));

    // A flight re-flown alone: the same row, and its run folder kept.
    let alone = scratch.dir.join("alone");
    let base = scratch.base("f");
    ok(&[
        "campaign",
        "flight",
        &spec,
        "--index",
        &REFLOWN.to_string(),
        "--out",
        p(&alone),
        "--run-id",
        &base,
    ]);
    let alone_rows = fs::read_to_string(alone.join("rows.csv")).unwrap();
    let row = rows
        .lines()
        .find(|l| l.starts_with(&format!("{REFLOWN},")))
        .unwrap();
    assert_eq!(alone_rows.lines().nth(1), Some(row));
    let shard: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(whole.join("campaign.json")).unwrap()).unwrap();
    assert_eq!(shard["seed"], 99);
    assert_eq!(shard["spec"].as_str(), Some(SPEC));
    assert!(!shard["git_commit"].as_str().unwrap().is_empty());

    // A flight of the campaign equals a lone `cosim run` of its scenario.
    let flown = alone.join(format!("flights/{REFLOWN:06}-linear"));
    let lone = scratch.dir.join("lone");
    let id = format!("{}-0-0", scratch.base("lone"));
    ok(&[
        "run",
        "--scenario",
        p(&flown.join("scenario.toml")),
        "--mode",
        "linear",
        "--clock",
        "lockstep",
        "--quiet",
        "--no-plots",
        "--run-id",
        &id,
        "--out",
        p(&lone),
    ]);
    // (commands.csv and ticks.csv also hold measured compute times: not compared.)
    for file in ["trajectory.csv", "scenario.toml"] {
        assert!(
            fs::read(flown.join(file)).unwrap() == fs::read(lone.join(file)).unwrap(),
            "{file} of the campaign's flight differs from the lone cosim run's"
        );
    }
}

/// `--launch-each` (a fresh launch of the three processes per flight, as `cosim run`) and the
/// default persistent workers fly a campaign to the same rows and statistics; the campaign
/// flies a PMPC mode and PEG (3 draws each), and PEG has its rows, its statistics and its
/// points in the plots.
#[test]
fn workers_and_a_launch_per_flight_give_the_same_results() {
    let _slot = tests::cpu::lockstep_slot();
    let mut scratch = CampaignScratch::new("campaign", "launch");
    let small = SPEC
        .replace("flights = 8", "flights = 3")
        .replace(r#"modes = ["linear"]"#, r#"modes = ["linear", "peg"]"#);
    let spec = scratch.file("small.toml", &small);
    let mut results = Vec::new();
    for (tag, extra) in [("workers", None), ("each", Some("--launch-each"))] {
        let out = scratch.dir.join(tag);
        let base = scratch.base(tag);
        let extra: Vec<&str> = extra.into_iter().collect();
        ok(&campaign_args(&spec, &out, "2", &base, &extra));
        results.push((
            fs::read_to_string(out.join("rows.csv")).unwrap(),
            fs::read_to_string(out.join("campaign.json")).unwrap(),
        ));
        let scatter = fs::read_to_string(out.join("plots/scatter-V-gamma.svg")).unwrap();
        assert!(
            scatter.contains("peg"),
            "{tag}: no peg panel in scatter-V-gamma.svg"
        );
    }
    assert_eq!(
        results[0].0.lines().count(),
        7,
        "header + 3 draws x 2 modes"
    );
    let peg_rows: Vec<&str> = results[0]
        .0
        .lines()
        .filter(|l| l.split(',').nth(1) == Some("peg"))
        .collect();
    assert_eq!(peg_rows.len(), 3, "{}", results[0].0);
    let json: serde_json::Value = serde_json::from_str(&results[0].1).unwrap();
    let peg = &json["per_mode"]["peg"];
    assert_eq!(peg["flights"], 3, "{json}");
    // Every PEG flight has a terminal state to judge (it may miss the gate: PEG aims at no
    // latitude or heading), and no deadline miss in lockstep.
    assert_eq!(peg["verdicts"]["failed"], 0, "{peg}");
    assert_eq!(peg["deadline_misses"], 0, "{peg}");
    assert_eq!(results[0].0, results[1].0, "rows.csv");
    assert_eq!(results[0].1, results[1].1, "campaign.json");
}

#[test]
fn a_bad_spec_is_refused_naming_the_key_and_nothing_is_written() {
    let scratch = CampaignScratch::new("campaign", "bad");
    let cases = [
        (SPEC.replace("sd = 0.02", "sd = -1"), "sd"),
        (
            SPEC.replace("flights = 8", "flights = 0"),
            "campaign.flights",
        ),
        (
            SPEC.replace("lo = 9.45, hi = 9.50", "lo = 80, hi = 95"),
            "initial.gamma_deg",
        ),
        (
            SPEC.replace("initial.gamma_deg", "initial.nope"),
            "initial.nope",
        ),
    ];
    for (k, (text, key)) in cases.iter().enumerate() {
        let spec = scratch.dir.join(format!("bad{k}.toml"));
        fs::write(&spec, text).unwrap();
        let out = scratch.dir.join(format!("out{k}"));
        let o = cosim(&["campaign", p(&spec), "--out", p(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(err.contains(key), "{key} not named: {err}");
        assert!(!out.exists(), "{key}: {} was created", out.display());
    }
    let o = cosim(&["campaign", "x.toml", "--out", "y", "--shard", "5/4"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--shard"));
}
