//! Whether the floor flew the campaign's flights. `rows.csv` writes each number with `{}`,
//! the shortest text that reads back to the same double, so "equal to the digits written" is
//! equality of the doubles: each row's seven terminal errors, its cut-off time, its
//! corrections and its fallbacks. In lockstep the plant waits for every command, so the
//! processes fly the ticks the floor flies: no deadline can make them differ.

use cosim::campaign::row::{COUNTS, ERRORS, Row};

use super::fly::FloorRow;

/// A floor row and the campaign's row of the same flight and mode that differ.
#[derive(Debug, Clone, PartialEq)]
pub struct Disagreement {
    /// Flight index.
    pub index: u64,
    /// Mode name.
    pub mode: String,
    /// The first field that differs (`rows.csv`'s column name), or `row` for a row that is
    /// in one of the two only.
    pub field: &'static str,
    /// The floor's value, as `rows.csv` would write it (empty when it has no such row).
    pub floor: String,
    /// The campaign's value as written (empty when it has no such row or value).
    pub campaign: String,
}

/// The rows of `floor` and `campaign` that differ, in the floor's order; rows in one of the
/// two only are listed too. Empty when the two flew the same flights.
pub fn compare(floor: &[FloorRow], campaign: &[Row]) -> Vec<Disagreement> {
    let mut out = Vec::new();
    for f in floor {
        let mode = f.mode.name();
        let Some(c) = campaign
            .iter()
            .find(|c| c.index == f.index && c.mode == mode)
        else {
            out.push(Disagreement {
                index: f.index,
                mode: mode.to_string(),
                field: "row",
                floor: "flown".into(),
                campaign: String::new(),
            });
            continue;
        };
        if let Some(d) = first_difference(f, c) {
            out.push(d);
        }
    }
    for c in campaign {
        if !floor
            .iter()
            .any(|f| f.index == c.index && f.mode.name() == c.mode)
        {
            out.push(Disagreement {
                index: c.index,
                mode: c.mode.clone(),
                field: "row",
                floor: String::new(),
                campaign: "flown".into(),
            });
        }
    }
    out
}

/// The first field in which `f` and `c` differ.
fn first_difference(f: &FloorRow, c: &Row) -> Option<Disagreement> {
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
    let differ = |field: &'static str, floor: String, campaign: String| {
        (floor != campaign).then(|| Disagreement {
            index: f.index,
            mode: c.mode.clone(),
            field,
            floor,
            campaign,
        })
    };
    if let Some(d) = differ("cutoff_s", f.cutoff_s.to_string(), opt(c.cutoff_s)) {
        return Some(d);
    }
    for (k, name) in ERRORS.iter().enumerate() {
        let campaign = opt(c.errors.map(|e| e[k]));
        if let Some(d) = differ(name, f.errors[k].to_string(), campaign) {
            return Some(d);
        }
    }
    let count = |name: &str| {
        COUNTS
            .iter()
            .position(|n| *n == name)
            .map_or(String::new(), |k| c.counts[k].to_string())
    };
    differ(
        "corrections",
        f.corrections.to_string(),
        count("corrections"),
    )
    .or_else(|| differ("fallbacks", f.fallbacks.to_string(), count("fallbacks")))
}
