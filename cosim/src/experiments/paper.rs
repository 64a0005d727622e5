//! The paper's own figures: `data/paper-tables.json` (an exact copy of the shared file),
//! embedded at compile time and parsed with serde_json, so no figure is re-typed in code.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The data file, as shipped in `data/`.
pub const PAPER_TABLES_JSON: &str = include_str!("../../../data/paper-tables.json");

/// One row of Tables 4-7: the case and the paper's |final errors|. A cell is a number, a
/// string printed that way in the paper (`"<1"`), or `None` (illegible in the OCR, or a
/// column the table does not have).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperRow {
    /// Thrust scale of the case (Tables 4, 6, 7).
    #[serde(rename = "kT", default, skip_serializing_if = "Option::is_none")]
    pub k_t: Option<f64>,
    /// Control effectiveness of the case (Tables 5, 6, 7).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kc: Option<f64>,
    /// |dh_f| .. |dgamma_f|.
    #[serde(flatten)]
    pub state: StateCells,
    /// |dm_f|, kg (Table 5 has no mass column).
    #[serde(default)]
    pub dm_kg: Option<Value>,
}

/// The five state cells of a row (h, lon, lat, V, gamma), as the file gives them: the
/// absolute final errors in Tables 4-7, the signed errors of an iterate in Table 8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateCells {
    /// dh, m.
    #[serde(default)]
    pub dh_m: Option<Value>,
    /// dlon, deg.
    #[serde(default)]
    pub dlon_deg: Option<Value>,
    /// dlat, deg.
    #[serde(default)]
    pub dlat_deg: Option<Value>,
    /// dV, m/s.
    #[serde(rename = "dV_mps", default)]
    pub dv_mps: Option<Value>,
    /// dgamma, deg.
    #[serde(default)]
    pub dgamma_deg: Option<Value>,
}

impl StateCells {
    /// The five cells in the paper's column order (h, lon, lat, V, gamma).
    pub fn cells(&self) -> [&Option<Value>; 5] {
        [
            &self.dh_m,
            &self.dlon_deg,
            &self.dlat_deg,
            &self.dv_mps,
            &self.dgamma_deg,
        ]
    }
}

impl PaperRow {
    /// The six cells in the paper's column order (h, lon, lat, V, gamma, m).
    pub fn cells(&self) -> [&Option<Value>; 6] {
        let [h, lon, lat, v, gamma] = self.state.cells();
        [h, lon, lat, v, gamma, &self.dm_kg]
    }
}

/// A table with an unguided and a guided half (Tables 4 and 5).
#[derive(Debug, Clone, Deserialize)]
pub struct Halves {
    /// Open-loop rows.
    pub unguided: Vec<PaperRow>,
    /// PMPC rows.
    pub guided: Vec<PaperRow>,
}

/// One row of Table 8 (signed errors of the zero-guess iteration), cells as the file gives
/// them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperConvergenceRow {
    /// `initial guess`, `1st correction`, ...
    pub profile: String,
    /// dh .. dgamma.
    #[serde(flatten)]
    pub state: StateCells,
}

/// The tables of `paper-tables.json` that `cosim table` compares with.
#[derive(Debug, Clone, Deserialize)]
pub struct PaperTables {
    /// Table 4: thrust perturbation kT.
    pub table4_thrust: Halves,
    /// Table 5: control effectiveness kc.
    pub table5_control_effectiveness: Halves,
    /// Table 6: combined (kc, kT), guided.
    pub table6_combined_guided: Vec<PaperRow>,
    /// Table 7: combined (kc, kT), unguided.
    pub table7_combined_unguided: Vec<PaperRow>,
    /// Table 8: convergence from a zero initial guess.
    pub table8_zero_initial_guess: Vec<PaperConvergenceRow>,
}

/// The paper's tables cannot be read or lack a case's factor.
#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    /// The embedded file does not parse.
    #[error("data/paper-tables.json (embedded) cannot be read: {0}")]
    Parse(#[from] serde_json::Error),
    /// A row of a table has no factor (the table named).
    #[error("data/paper-tables.json: a {0} row has no factor")]
    NoFactor(&'static str),
    /// A case has no row in one half of its table.
    #[error("data/paper-tables.json: Table {table} has no {half} row for {case}")]
    NoRow {
        /// The table number.
        table: u8,
        /// `unguided` or `guided`.
        half: &'static str,
        /// The case id.
        case: String,
    },
}

/// Parses the embedded data file.
pub fn load() -> Result<PaperTables, PaperError> {
    Ok(serde_json::from_str(PAPER_TABLES_JSON)?)
}

/// A paper cell as printed: the number as the file gives it, the string as is, `—` for
/// none.
pub fn cell(v: &Option<Value>) -> String {
    match v {
        None | Some(Value::Null) => "—".to_string(),
        Some(Value::String(s)) => s.clone(),
        Some(other) => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_data_file_is_the_shared_one_and_parses() {
        let t = load().unwrap();
        assert_eq!(t.table4_thrust.unguided.len(), 6);
        assert_eq!(t.table4_thrust.guided.len(), 6);
        assert_eq!(t.table5_control_effectiveness.guided.len(), 6);
        assert_eq!(t.table6_combined_guided.len(), 15);
        assert_eq!(t.table7_combined_unguided.len(), 15);
        assert_eq!(t.table8_zero_initial_guess.len(), 3);
        assert_eq!(
            cell(&t.table8_zero_initial_guess[0].state.dlat_deg),
            "-5.0489e-7",
            "serde_json's shortest form"
        );
        let first = &t.table4_thrust.unguided[0];
        assert_eq!(first.k_t, Some(0.85));
        assert_eq!(cell(&first.state.dh_m), "862.2");
        assert_eq!(cell(&first.state.dlat_deg), "—");
        assert_eq!(cell(&t.table4_thrust.guided[0].dm_kg), "<1");
        assert_eq!(cell(&t.table5_control_effectiveness.guided[0].dm_kg), "—");
        // Tables 6 and 7 list the same cases in the same order.
        for (a, b) in t
            .table6_combined_guided
            .iter()
            .zip(&t.table7_combined_unguided)
        {
            assert_eq!((a.kc, a.k_t), (b.kc, b.k_t));
        }
    }
}
